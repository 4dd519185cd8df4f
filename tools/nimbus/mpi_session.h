// The MPI ranks a `nimbus` process was started among (docs/distributed.md): the bake's
// Distribution over MPI_COMM_WORLD. A process started without a launcher (mpirun, srun) never
// initialises MPI and is one rank.
#pragma once

#include <nimbus/bake/distribution.h>

#include <cstdint>
#include <string>

namespace nimbus::tools {

/// MPI for the life of main(): initialised in the constructor when a launcher started the
/// process (its environment says so), finalised in the destructor.
class MpiSession {
public:
    MpiSession(int& argc, char**& argv);
    ~MpiSession();
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;
    /// Ends every rank at once with `code` (a failure that the other ranks cannot know of:
    /// they may be waiting in an exchange).
    [[noreturn]] static void abortAll(int code);
};

/// The ranks of this process's job, or null when it is one process alone.
bake::Distribution* distribution();
/// This process's rank (0 alone).
int processRank();

/// The process's command line (main() records it), its words joined by spaces.
void setCommandLine(int argc, char** argv);
const std::string& commandLine();
/// A 64-bit hash as 16 hex digits.
std::string hashText(std::uint64_t h);
/// FNV-1a of this process's own executable (/proc/self/exe), as hashText: ranks must run one binary.
std::string binaryHash();
/// True once a distributed command's ranks agreed on their start (checkRanksAgree): an error
/// after that may be one rank's alone, and the others wait for it in an exchange.
bool ranksStarted();
/// True when the last checkRanksAgree failed: every rank throws that same error.
bool ranksDisagreed();

/// Collective, at a distributed command's start: every rank's `fingerprint` (its arguments,
/// binary and inputs' hash) or its error; throws the same Error on every rank when one failed
/// or they differ, naming the rank and what differs. Nothing without a distribution.
void checkRanksAgree(const std::string& what, const std::string& fingerprint, const std::string& error);

} // namespace nimbus::tools
