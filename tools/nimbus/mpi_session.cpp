// MPI for the nimbus tool (mpi_session.h).
#include "mpi_session.h"

#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>

// The C API only: Open MPI's and MPICH's mpi.h otherwise pull in the C++ bindings (removed in
// MPI-3), which need a library nimbus does not link.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <climits>
#include <cstdio>
#include <fstream>
#include <cstdlib>
#include <memory>

namespace nimbus::tools {

namespace {

class MpiDistribution final : public bake::Distribution {
public:
    MpiDistribution() {
        MPI_Comm_rank(MPI_COMM_WORLD, &mRank);
        MPI_Comm_size(MPI_COMM_WORLD, &mSize);
    }
    int rank() const override { return mRank; }
    int size() const override { return mSize; }
    std::vector<std::vector<std::uint8_t>> allGather(const std::vector<std::uint8_t>& mine) override {
        if (mine.size() > std::size_t(INT_MAX)) throw Error("MPI exchange: a rank's results are " + std::to_string(mine.size()) + " bytes, above MPI's 2 GiB a message");
        const int count = int(mine.size());
        const std::size_t ranks = static_cast<std::size_t>(mSize);
        std::vector<int> counts(ranks), displs(ranks);
        MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
        long long total = 0;
        for (int r = 0; r < mSize; ++r) {
            if (total > INT_MAX) throw Error("MPI exchange: every rank's results together are above MPI's 2 GiB a message");
            displs[std::size_t(r)] = int(total);
            total += counts[std::size_t(r)];
        }
        if (total > INT_MAX) throw Error("MPI exchange: every rank's results together are above MPI's 2 GiB a message");
        std::vector<std::uint8_t> all(static_cast<std::size_t>(total));
        MPI_Allgatherv(mine.data(), count, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, MPI_COMM_WORLD);
        std::vector<std::vector<std::uint8_t>> out(ranks);
        for (int r = 0; r < mSize; ++r)
            out[std::size_t(r)].assign(all.begin() + displs[std::size_t(r)], all.begin() + displs[std::size_t(r)] + counts[std::size_t(r)]);
        return out;
    }

private:
    int mRank = 0, mSize = 1;
};

std::unique_ptr<MpiDistribution> gDistribution;
bool gInitialised = false, gStarted = false, gDisagreed = false;
std::string gCommandLine;

// A launcher's environment: Open MPI's mpirun, MPICH's and Slurm's PMI.
bool launchedByMpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

} // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
    if (!launchedByMpi()) return;
    MPI_Init(&argc, &argv);
    gInitialised = true;
    gDistribution = std::make_unique<MpiDistribution>();
}

MpiSession::~MpiSession() {
    if (!gInitialised) return;
    gDistribution.reset();
    MPI_Finalize();
}

void MpiSession::abortAll(int code) {
    if (gInitialised) MPI_Abort(MPI_COMM_WORLD, code);
    std::exit(code);
}

void setCommandLine(int argc, char** argv) {
    gCommandLine.clear();
    for (int i = 0; i < argc; ++i) {
        if (i > 0) gCommandLine.push_back(' ');
        gCommandLine.append(argv[i]);
    }
}
const std::string& commandLine() { return gCommandLine; }

std::string hashText(std::uint64_t h) {
    char text[32];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
    return text;
}

std::string binaryHash() {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    std::uint64_t h = kFnv1a64Basis;
    std::vector<char> buf(1 << 20);
    while (in.read(buf.data(), std::streamsize(buf.size())) || in.gcount() > 0) {
        h = fnv1a64(reinterpret_cast<const std::uint8_t*>(buf.data()), std::size_t(in.gcount()), h);
        if (!in) break;
    }
    return hashText(h);
}

bool ranksStarted() { return gStarted; }
bool ranksDisagreed() { return gDisagreed; }

bake::Distribution* distribution() { return gDistribution && gDistribution->size() > 1 ? gDistribution.get() : nullptr; }

int processRank() { return gDistribution ? gDistribution->rank() : 0; }

void checkRanksAgree(const std::string& what, const std::string& fingerprint, const std::string& error) {
    bake::Distribution* d = distribution();
    if (!d) {
        if (!error.empty()) throw Error(error);
        return;
    }
    std::string mine(error.empty() ? "ok\n" : "error\n");
    mine.append(error.empty() ? fingerprint : error);
    gDisagreed = true; // until they are shown to agree: every throw below is every rank's
    const std::vector<std::vector<std::uint8_t>> all = d->allGather(std::vector<std::uint8_t>(mine.begin(), mine.end()));
    std::vector<std::string> text;
    for (const auto& b : all) text.emplace_back(b.begin(), b.end());
    for (std::size_t r = 0; r < text.size(); ++r)
        if (text[r].rfind("error\n", 0) == 0) throw Error(what + ": rank " + std::to_string(r) + " of " + std::to_string(text.size()) + ": " + text[r].substr(6));
    for (std::size_t r = 1; r < text.size(); ++r)
        if (text[r] != text[0])
            throw Error(what + ": rank " + std::to_string(r) + " of " + std::to_string(text.size()) +
                        " was started differently from rank 0 (its arguments, binary or inputs differ): rank 0 has " + text[0].substr(3) +
                        "; rank " + std::to_string(r) + " has " + text[r].substr(3));
    gDisagreed = false;
    gStarted = true;
}

} // namespace nimbus::tools
