// nimbus — command-line front end.
//
// Exit codes: 0 success; 1 bad input (a nimbus::Error: unreadable file, invalid value);
// 2 bad command line; 3 an unexpected internal failure.
#include "commands.h"
#include "mpi_session.h"

#include <nimbus/core/error.h>

#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

int main(int argc, char** argv) {
    // Under mpirun or srun, MPI for the whole run (docs/distributed.md); alone, none.
    nimbus::tools::MpiSession mpi(argc, argv);
    nimbus::tools::setCommandLine(argc, argv);
    const int rank = nimbus::tools::processRank();
    // A failure of one rank alone, once the ranks share work, ends them all (the others may
    // wait for it in an exchange); one the ranks agree on (a start-up check) is printed once.
    auto fail = [&](const char* kind, const char* what, int code) {
        if (nimbus::tools::distribution() && !nimbus::tools::ranksDisagreed()) {
            std::fprintf(stderr, "nimbus: %s (rank %d): %s\n", kind, rank, what);
            if (nimbus::tools::ranksStarted()) nimbus::tools::MpiSession::abortAll(code);
        } else if (rank == 0) {
            std::fprintf(stderr, "nimbus: %s: %s\n", kind, what);
        }
        return code;
    };
    // Past a file-size limit (ulimit -f) a write fails with EFBIG, which the writers report
    // with the file's name, instead of the process being killed mid-write.
    std::signal(SIGXFSZ, SIG_IGN);
    CLI::App app{"nimbus: volumetric lighting and SH irradiance volumes", "nimbus"};
    app.set_version_flag("--version", "nimbus " NIMBUS_VERSION);
    app.require_subcommand(1);
    nimbus::tools::addShCommand(app);
    nimbus::tools::addSceneCommand(app);
    nimbus::tools::addBakeCommand(app);
    nimbus::tools::addSampleCommand(app);
    nimbus::tools::addCloudCommand(app);
    nimbus::tools::addFieldsCommand(app);
    nimbus::tools::addPrtCommand(app);
    nimbus::tools::addVizCommand(app);
    nimbus::tools::addViewCommand(app);
    if (nimbus::tools::distribution() && (argc < 2 || std::string(argv[1]) != "bake")) {
        if (rank == 0) std::fprintf(stderr, "nimbus: error: only `nimbus bake` runs on several MPI ranks: start %s without mpirun or srun\n",
                                    argc < 2 ? "nimbus" : argv[1]);
        return 1;
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (rank != 0) return e.get_exit_code() == 0 ? 0 : 2; // every rank parses alike: rank 0 says it
        return app.exit(e) == 0 ? 0 : 2;
    } catch (const nimbus::InternalError& e) {
        return fail("internal error", e.what(), 3);
    } catch (const nimbus::Error& e) {
        return fail("error", e.what(), 1);
    } catch (const std::exception& e) {
        return fail("internal error", e.what(), 3);
    }
    return 0;
}
