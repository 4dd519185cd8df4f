// `nimbus bake` on several MPI ranks (docs/distributed.md): the same bytes as one process on
// any number of ranks and threads, and ranks that cannot agree stop at once with one message.
#include "cli_run.h"
#include "test_data.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace {

std::string bytesOf(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// `mpirun` with this machine's flags for a test (several ranks on one machine, as root in CI),
// running `program` (one or more `-np N nimbus …` groups, ':'-separated). In the sanitizer
// build the ranks run without LeakSanitizer: Open MPI's own allocations are not freed by
// MPI_Finalize (a two-rank MPI_Allreduce program built with ASan reports 121 kB in 3,347 of
// them), and every other check stays on.
nimbus::test::CliResult mpirun(const std::string& program) {
    return nimbus::test::runCommand("ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:strict_string_checks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 " +
                                    std::string(NIMBUS_MPIEXEC) + " --oversubscribe --allow-run-as-root -x ASAN_OPTIONS -x UBSAN_OPTIONS " + program);
}

class Mpi : public ::testing::Test {
protected:
    void SetUp() override {
        if (std::string(NIMBUS_MPIEXEC).empty() || !std::filesystem::exists(NIMBUS_MPIEXEC)) GTEST_SKIP() << "mpirun not found (openmpi-bin)";
        dir = nimbus::test::scratchDir("mpi");
    }
    std::filesystem::path dir;
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/two_rooms/two_rooms.json";
    const std::string bin = NIMBUS_BIN;
};

} // namespace

// The two rooms with two finer levels and an error estimate, so that every distributed stage
// runs (the passes, both levels' captures, the reference points), and --encoding auto, which
// measures each encoding at those points: the .nprobe, .vdb and .vtp bytes of 1, 2 and 3 ranks
// (3 with 1 thread each, 2 with 2) equal the plain process's.
TEST_F(Mpi, BakeIsBitIdenticalOnAnyNumberOfRanks) {
    const std::string flags = " --quality draft --levels 2 --error-points 8 --encoding auto";
    auto outputs = [&](const std::string& name) {
        const std::filesystem::path base = dir / name;
        return " -o " + (base.string() + ".nprobe") + " --vdb " + (base.string() + ".vdb") + " --vtk " + (base.string() + ".vtp") +
               " --report " + (base.string() + ".json");
    };
    const nimbus::test::CliResult plain = nimbus::test::runCli("bake " + scene + flags + outputs("plain"));
    ASSERT_EQ(plain.exitCode, 0) << plain.out;
    struct Run {
        const char* name;
        int ranks, threads;
    };
    for (const Run r : {Run{"np1", 1, 0}, Run{"np2", 2, 2}, Run{"np3", 3, 1}}) {
        const nimbus::test::CliResult m = mpirun("-np " + std::to_string(r.ranks) + " " + bin + " bake " + scene + flags + outputs(r.name) +
                                                 " --threads " + std::to_string(r.threads));
        ASSERT_EQ(m.exitCode, 0) << m.out;
        for (const char* ext : {".nprobe", ".vdb", ".vtp"})
            EXPECT_TRUE(bytesOf(dir / (std::string(r.name) + ext)) == bytesOf(dir / (std::string("plain") + ext))) << r.name << ext;
        EXPECT_EQ(m.out.find("nimbus bake"), m.out.rfind("nimbus bake")) << "rank 0 alone prints the summary:\n" << m.out;
        const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / (std::string(r.name) + ".json")));
        ASSERT_EQ(j["ranks"].size(), std::size_t(r.ranks)) << j.dump(2);
        std::size_t probes = 0;
        for (const auto& rank : j["ranks"]) probes += rank["pass_probes"][0].get<std::size_t>();
        EXPECT_EQ(probes, j["probes"]["baked"].get<std::size_t>()) << "pass 0's probes, shared";
        if (r.ranks > 1) {
            EXPECT_GT(j["exchanges"][0]["bytes"].get<std::uint64_t>(), 0u);
        }
    }
}

// The capture gradients (`--gradients capture`, on every brick so that the file keeps them)
// shared between two ranks: the single process's bytes.
TEST_F(Mpi, CaptureGradientsAreShared) {
    const std::string flags = " --quality draft --levels 0 --error-points 0 --gradients capture --gradient-bricks all";
    const std::string plain = (dir / "plain.nprobe").string(), ranks = (dir / "ranks.nprobe").string();
    const nimbus::test::CliResult one = nimbus::test::runCli("bake " + scene + flags + " -o " + plain);
    ASSERT_EQ(one.exitCode, 0) << one.out;
    const nimbus::test::CliResult two = mpirun("-np 2 " + bin + " bake " + scene + flags + " -o " + ranks + " --threads 1 --report " + (dir / "r.json").string());
    ASSERT_EQ(two.exitCode, 0) << two.out;
    EXPECT_TRUE(bytesOf(ranks) == bytesOf(plain));
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "r.json"));
    bool shared = false;
    for (const auto& e : j["exchanges"]) shared = shared || (e["stage"] == "capture gradients" && e["bytes"].get<std::uint64_t>() > 0);
    EXPECT_TRUE(shared) << j["exchanges"].dump();
}

// Ranks that cannot run the same bake stop before any work with one message and a non-zero
// exit, and write nothing: one rank's scene missing from its file system (an MPMD start:
// each group its own command line), and ranks started with different arguments.
TEST_F(Mpi, RanksThatDisagreeStopWithOneMessage) {
    const std::string out = (dir / "x.nprobe").string();
    const std::string missing = (dir / "nowhere" / "two_rooms.json").string();
    const nimbus::test::CliResult lost =
        mpirun("-np 1 " + bin + " bake " + scene + " -o " + out + " : -np 1 " + bin + " bake " + missing + " -o " + out);
    EXPECT_NE(lost.exitCode, 0) << lost.out;
    EXPECT_NE(lost.out.find("rank 1 of 2"), std::string::npos) << lost.out;
    EXPECT_NE(lost.out.find("nowhere"), std::string::npos) << lost.out;
    EXPECT_EQ(lost.out.find("nimbus: error"), lost.out.rfind("nimbus: error")) << "one message:\n" << lost.out;
    EXPECT_FALSE(std::filesystem::exists(out));

    const nimbus::test::CliResult differ =
        mpirun("-np 1 " + bin + " bake " + scene + " -o " + out + " --seed 1 : -np 1 " + bin + " bake " + scene + " -o " + out + " --seed 2");
    EXPECT_NE(differ.exitCode, 0) << differ.out;
    EXPECT_NE(differ.out.find("started differently"), std::string::npos) << differ.out;
    EXPECT_NE(differ.out.find("--seed 2"), std::string::npos) << differ.out;
    EXPECT_FALSE(std::filesystem::exists(out));

    const nimbus::test::CliResult other = mpirun("-np 2 " + bin + " sample " + out + " --at 1,1,1");
    EXPECT_NE(other.exitCode, 0) << other.out;
    EXPECT_NE(other.out.find("only `nimbus bake` runs on several MPI ranks"), std::string::npos) << other.out;
}
