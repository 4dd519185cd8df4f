// nimbus — command-line front end.
//
// Exit codes: 0 success; 1 bad input (a nimbus::Error: unreadable file, invalid value);
// 2 bad command line; 3 an unexpected internal failure.
#include "commands.h"

#include <nimbus/core/error.h>

#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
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
    nimbus::tools::addVizCommand(app);
    nimbus::tools::addViewCommand(app);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    } catch (const nimbus::InternalError& e) {
        std::fprintf(stderr, "nimbus: internal error: %s\n", e.what());
        return 3;
    } catch (const nimbus::Error& e) {
        std::fprintf(stderr, "nimbus: error: %s\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "nimbus: internal error: %s\n", e.what());
        return 3;
    }
    return 0;
}
