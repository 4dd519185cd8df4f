// `nimbus bake --checkpoint DIR` (nimbus/bake/checkpoint.h): a bake killed after a pass, run
// again with the same command, resumes from the last complete pass and writes the bytes of an
// uninterrupted bake; on MPI, a rank killed mid-bake ends the job with a message and keeps the
// earlier output, and the job resumes on another number of ranks.
#include "cli_run.h"
#include "test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <csignal>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

std::string bytesOf(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A command started in the background (its output to `log`), as a user's shell would.
struct Background {
    pid_t pid = -1;
    fs::path log;
};
Background start(const std::string& command, const fs::path& log) {
    Background b{::fork(), log};
    if (b.pid == 0) {
        const std::string line = "exec " + command + " >" + log.string() + " 2>&1";
        ::execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    return b;
}
// Its exit code (−1 when a signal ended it), or nothing while it runs (`block`: waits).
std::optional<int> finished(const Background& b, bool block) {
    int status = 0;
    const pid_t r = ::waitpid(b.pid, &status, block ? 0 : WNOHANG);
    if (r == 0) return std::nullopt;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The passes a checkpoint in `dir` holds (its documented header), or −1 when there is none.
int checkpointPasses(const fs::path& dir) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        if (e.path().extension() != ".nckpt" || e.path().filename().string().find(".tmp-") != std::string::npos) continue;
        const std::string b = bytesOf(e.path());
        auto u = [&](std::size_t at, int bytes) {
            std::uint64_t v = 0;
            for (int k = 0; k < bytes; ++k) v |= std::uint64_t(std::uint8_t(b[at + std::size_t(k)])) << (8 * k);
            return v;
        };
        if (b.size() < 20 || b.compare(0, 8, "NIMBUSCK") != 0) continue; // a later stage's file
        const std::size_t at = 20 + std::size_t(u(12, 8)) + 4 + 8 + 8 + 4 + 1 + 1; // past the key and the counts
        return at + 4 <= b.size() ? int(u(at, 4)) : -1;
    }
    return -1;
}

// Waits until the checkpoint in `dir` holds at least `passes` passes while `b` runs; false if
// `b` ended first or two minutes passed.
bool waitForPasses(const Background& b, const fs::path& dir, int passes) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(2);
    while (std::chrono::steady_clock::now() < deadline) {
        if (checkpointPasses(dir) >= passes) return true;
        siginfo_t info{};
        if (::waitid(P_PID, id_t(b.pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == b.pid) return false; // it ended
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
}

// Files in `dir` whose name starts with `stem` but is not `keep`: an output's temporaries.
std::vector<fs::path> leftovers(const fs::path& dir, const std::string& stem, const fs::path& keep) {
    std::vector<fs::path> out;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().rfind(stem, 0) == 0 && e.path() != keep) out.push_back(e.path());
    return out;
}

class Checkpoint : public ::testing::Test {
protected:
    void SetUp() override { dir = nimbus::test::scratchDir("checkpoint"); }
    std::string outputs(const std::string& name) const {
        const fs::path base = dir / name;
        return " -o " + (base.string() + ".nprobe") + " --vdb " + (base.string() + ".vdb") + " --vtk " + (base.string() + ".vtp") +
               " --report " + (base.string() + ".json");
    }
    void expectSameAsPlain(const std::string& name) const {
        for (const char* ext : {".nprobe", ".vdb", ".vtp"})
            EXPECT_TRUE(bytesOf(dir / (name + ext)) == bytesOf(dir / (std::string("plain") + ext))) << name << ext;
    }
    fs::path dir;
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/two_rooms/two_rooms.json";
    const std::string bin = NIMBUS_BIN;
    // Thirteen passes that each cast rays (the light cache, not the hit replay, fits in
    // 40 MiB): about 0.25 s a pass on one thread, long enough to be killed in; and no finer
    // levels or error points, which run after the passes and are not checkpointed.
    const std::string flags = " --levels 0 --error-points 0 --tolerance 0 --bounces 12 --threads 1";
    const std::string slow = " --max-memory 40M";
};

} // namespace

// Killed with SIGKILL after pass 1, the bake leaves no output and its checkpoint; the same
// command resumes after the last pass the checkpoint holds and writes the uninterrupted
// bake's bytes, here with the hit replay where the killed run kept the light cache (both give
// the same bits).
TEST_F(Checkpoint, AKilledBakeResumesToTheSameBytes) {
    const nimbus::test::CliResult plain = nimbus::test::runCli("bake " + scene + flags + outputs("plain"));
    ASSERT_EQ(plain.exitCode, 0) << plain.out;

    const fs::path ck = dir / "ck";
    const Background b = start(bin + " bake " + scene + flags + slow + outputs("resumed") + " --checkpoint " + ck.string(), dir / "killed.log");
    const bool reached = waitForPasses(b, ck, 2);
    ::kill(b.pid, SIGKILL);
    const std::optional<int> code = finished(b, true);
    ASSERT_TRUE(reached) << "the bake ended before its checkpoint held pass 1:\n" << bytesOf(b.log);
    EXPECT_EQ(code, -1);
    const int held = checkpointPasses(ck);
    ASSERT_GE(held, 2);
    ASSERT_LT(held, 13) << "the bake finished its passes before it was killed";
    EXPECT_FALSE(fs::exists(dir / "resumed.nprobe")) << "no output from a killed bake";

    const nimbus::test::CliResult resumed = nimbus::test::runCli("bake " + scene + flags + outputs("resumed") + " --checkpoint " + ck.string());
    ASSERT_EQ(resumed.exitCode, 0) << resumed.out;
    expectSameAsPlain("resumed");
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "resumed.json"));
    EXPECT_EQ(j["checkpoint"]["resumed_after_pass"].get<int>(), held - 1) << j["checkpoint"].dump();
    EXPECT_EQ(j["passes"].size(), 13u);
    EXPECT_NE(resumed.out.find("resumed after pass " + std::to_string(held - 1)), std::string::npos) << resumed.out;
    EXPECT_EQ(checkpointPasses(ck), 13);
}

// A checkpoint that is corrupted, or another bake's under this bake's name, is refused with a
// message naming the file, and nothing is written.
TEST_F(Checkpoint, ACorruptedOrForeignCheckpointIsRefused) {
    const std::string draft = " --quality draft --levels 0 --error-points 0";
    const fs::path one = dir / "one", two = dir / "two";
    ASSERT_EQ(nimbus::test::runCli("bake " + scene + draft + " --seed 1 -o " + (dir / "a.nprobe").string() + " --checkpoint " + one.string() +
                                   " --report " + (dir / "a.json").string())
                  .exitCode,
              0);
    const nimbus::test::CliResult second = nimbus::test::runCli("bake " + scene + draft + " --seed 2 -o " + (dir / "b.nprobe").string() +
                                                                " --checkpoint " + two.string() + " --report " + (dir / "b.json").string());
    ASSERT_EQ(second.exitCode, 0) << second.out;
    const fs::path mine = nlohmann::json::parse(std::ifstream(dir / "b.json"))["checkpoint"]["file"].get<std::string>();
    const fs::path theirs = nlohmann::json::parse(std::ifstream(dir / "a.json"))["checkpoint"]["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(mine) && fs::exists(theirs));

    fs::copy_file(theirs, mine, fs::copy_options::overwrite_existing); // seed 1's state under seed 2's name
    const std::string again = "bake " + scene + draft + " --seed 2 -o " + (dir / "c.nprobe").string() + " --checkpoint " + two.string();
    const nimbus::test::CliResult foreign = nimbus::test::runCli(again);
    EXPECT_NE(foreign.exitCode, 0) << foreign.out;
    EXPECT_NE(foreign.out.find(mine.string() + ": key: the checkpoint is another bake's"), std::string::npos) << foreign.out;
    EXPECT_FALSE(fs::exists(dir / "c.nprobe"));

    std::string bytes = bytesOf(theirs);
    bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x40);
    std::ofstream(mine, std::ios::binary | std::ios::trunc) << bytes;
    const nimbus::test::CliResult corrupted = nimbus::test::runCli(again);
    EXPECT_NE(corrupted.exitCode, 0) << corrupted.out;
    EXPECT_NE(corrupted.out.find(mine.string() + ": checksum: mismatch"), std::string::npos) << corrupted.out;
    EXPECT_FALSE(fs::exists(dir / "c.nprobe"));

    std::ofstream(dir / "file") << "not a folder";
    const nimbus::test::CliResult file = nimbus::test::runCli("bake " + scene + draft + " -o " + (dir / "c.nprobe").string() + " --checkpoint " + (dir / "file").string());
    EXPECT_NE(file.exitCode, 0) << file.out;
    EXPECT_NE(file.out.find("--checkpoint: expected a folder, got a file"), std::string::npos) << file.out;
}

// On two MPI ranks, rank 1 killed after pass 1 ends the whole job: a non-zero exit, a message
// naming the rank, the earlier output at the path intact and no temporary beside it. The same
// bake on three ranks then resumes from rank 0's checkpoint to the single process's bytes.
TEST_F(Checkpoint, AKilledRankEndsTheJobAndItResumesOnOtherRanks) {
    if (std::string(NIMBUS_MPIEXEC).empty() || !fs::exists(NIMBUS_MPIEXEC)) GTEST_SKIP() << "mpirun not found (openmpi-bin)";
    const std::string mpirun = "env ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 " +
                               std::string(NIMBUS_MPIEXEC) + " --oversubscribe --allow-run-as-root -x ASAN_OPTIONS -x UBSAN_OPTIONS ";
    const nimbus::test::CliResult plain = nimbus::test::runCli("bake " + scene + flags + outputs("plain"));
    ASSERT_EQ(plain.exitCode, 0) << plain.out;
    const fs::path earlier = dir / "ranks.nprobe";
    std::ofstream(earlier) << "an earlier bake";

    const fs::path ck = dir / "ck";
    const Background b = start(mpirun + "-np 2 " + bin + " bake " + scene + flags + slow + outputs("ranks") + " --checkpoint " + ck.string(), dir / "job.log");
    const bool reached = waitForPasses(b, ck, 2);
    // Rank 1: the nimbus process whose environment names it and whose command line names this test's folder.
    pid_t rank1 = -1;
    for (const auto& e : fs::directory_iterator("/proc")) {
        const std::string name = e.path().filename().string();
        if (name.find_first_not_of("0123456789") != std::string::npos) continue;
        const std::string cmd = bytesOf(e.path() / "cmdline"), env = bytesOf(e.path() / "environ");
        if (cmd.find(dir.string()) != std::string::npos && cmd.find("bake") != std::string::npos &&
            env.find(std::string("OMPI_COMM_WORLD_RANK=1") + '\0') != std::string::npos)
            rank1 = pid_t(std::stol(name));
    }
    if (rank1 > 0) ::kill(rank1, SIGKILL);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(2);
    std::optional<int> code;
    while (!(code = finished(b, false)) && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!code) ::kill(b.pid, SIGKILL), finished(b, true);
    const std::string log = bytesOf(b.log);
    ASSERT_TRUE(reached) << "the job ended before its checkpoint held pass 1:\n" << log;
    ASSERT_GT(rank1, 0) << "rank 1 not found";
    ASSERT_TRUE(code.has_value()) << "the job hung after its rank 1 was killed:\n" << log;
    EXPECT_NE(*code, 0) << log;
    EXPECT_NE(log.find("rank 1"), std::string::npos) << "mpirun's message names the rank:\n" << log;
    EXPECT_NE(log.find("stopped by a signal (another rank ended"), std::string::npos) << "rank 0 says what happened:\n" << log;
    EXPECT_NE(log.find("the same command resumes from the last pass in " + ck.string()), std::string::npos) << log;
    EXPECT_EQ(bytesOf(earlier), "an earlier bake");
    EXPECT_TRUE(leftovers(dir, "ranks", earlier).empty()) << "temporaries beside the output";
    const int held = checkpointPasses(ck);
    ASSERT_GE(held, 2);
    ASSERT_LT(held, 13);

    const nimbus::test::CliResult resumed = nimbus::test::runCommand(mpirun + "-np 3 " + bin + " bake " + scene + flags + outputs("ranks") + " --checkpoint " + ck.string());
    ASSERT_EQ(resumed.exitCode, 0) << resumed.out;
    expectSameAsPlain("ranks");
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "ranks.json"));
    EXPECT_EQ(j["checkpoint"]["resumed_after_pass"].get<int>(), held - 1) << j["checkpoint"].dump();
    EXPECT_EQ(j["ranks"].size(), 3u);
}

// The stages after the passes are kept too: a bake whose checkpoint holds some of them reads
// those back, computes the rest, and writes the same bytes; on two MPI ranks as well, where
// rank 0 reads each stage and sends it to the other.
TEST_F(Checkpoint, LaterStagesAreReadBack) {
    const std::string levels = " --quality draft --levels 2 --error-points 8";
    const nimbus::test::CliResult plain = nimbus::test::runCli("bake " + scene + levels + outputs("plain"));
    ASSERT_EQ(plain.exitCode, 0) << plain.out;
    const fs::path ck = dir / "ck";
    const std::string command = "bake " + scene + levels + " --checkpoint " + ck.string();
    ASSERT_EQ(nimbus::test::runCli(command + outputs("first")).exitCode, 0);
    expectSameAsPlain("first");
    std::vector<std::string> stages;
    for (const auto& e : fs::directory_iterator(ck)) {
        const std::string name = e.path().filename().string();
        if (name.find("-level-2-") != std::string::npos || name.find("-reference") != std::string::npos) fs::remove(e.path());
        else if (name.find("-level-1-") != std::string::npos) stages.push_back(name);
    }
    ASSERT_EQ(stages.size(), 2u) << "level 1's centres and probes kept";

    const nimbus::test::CliResult again = nimbus::test::runCli(command + outputs("again"));
    ASSERT_EQ(again.exitCode, 0) << again.out;
    expectSameAsPlain("again");
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "again.json"));
    std::vector<std::string> names;
    for (const auto& s : j["ranks"][0]["stages"]) names.push_back(s["stage"].get<std::string>());
    EXPECT_EQ(names, (std::vector<std::string>{"level 1 centres (from the checkpoint)", "level 1 probes (from the checkpoint)", "level 2 centres",
                                               "level 2 probes"}))
        << j["ranks"].dump();

    if (std::string(NIMBUS_MPIEXEC).empty() || !fs::exists(NIMBUS_MPIEXEC)) GTEST_SKIP() << "mpirun not found (openmpi-bin): the MPI half skipped";
    const nimbus::test::CliResult ranks = nimbus::test::runCommand(
        "ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 " + std::string(NIMBUS_MPIEXEC) + " --oversubscribe --allow-run-as-root -x ASAN_OPTIONS -np 2 " +
        bin + " " + command + outputs("ranks"));
    ASSERT_EQ(ranks.exitCode, 0) << ranks.out;
    expectSameAsPlain("ranks");
    const nlohmann::json r = nlohmann::json::parse(std::ifstream(dir / "ranks.json"));
    for (const auto& s : r["ranks"][1]["stages"])
        EXPECT_NE(s["stage"].get<std::string>().find("(from the checkpoint)"), std::string::npos) << r["ranks"].dump();
}
