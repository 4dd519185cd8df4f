// Running the nimbus command line from a test: `run("bake x.json -o y.nprobe")` returns the
// exit code (−1 when a signal ended it) and stdout and stderr together. The test target
// defines NIMBUS_BIN, the path of the nimbus executable.
#pragma once

#include <array>
#include <cstdio>
#include <string>
#include <sys/wait.h>

namespace nimbus::test {

struct CliResult {
    int exitCode;
    std::string out; // stdout and stderr together
};

/// Any shell command line, its stderr with its stdout.
inline CliResult runCommand(const std::string& commandLine) {
    const std::string cmd = commandLine + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    std::array<char, 4096> buf;
    while (std::size_t n = std::fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
    const int status = pclose(p);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline CliResult runCli(const std::string& args, const std::string& envPrefix = "") {
    return runCommand(envPrefix + std::string(NIMBUS_BIN) + " " + args);
}

} // namespace nimbus::test
