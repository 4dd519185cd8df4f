// ensureDisplay (commands.h): `nimbus viz` and `nimbus view --screenshot` need an X display
// (Debian's VTK and GLFW draw through GLX). On a headless machine the command starts its own
// virtual X server, Xvfb, for as long as it runs: Xvfb chooses a free display itself
// (-displayfd), so concurrent commands never collide, and the command's exit status is its
// own (xvfb-run, used before, replaced it with 5 when its own clean-up failed).
#include "commands.h"

#include <X11/Xlib.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>

namespace nimbus::tools {
namespace {

// How long Xvfb may take to report its display: it is ready in well under a second on an
// idle machine; a loaded 2-core CI runner has been seen to take a few.
constexpr int kXvfbStartTimeoutMs = 30000;

// The server this process started; stopped when the process exits normally (a killed
// process takes it along: PR_SET_PDEATHSIG).
struct XvfbServer {
    pid_t pid = -1;
    ~XvfbServer() { stop(); }
    void stop() {
        if (pid <= 0) return;
        ::kill(pid, SIGTERM);
        int status = 0;
        while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
        pid = -1;
    }
};

XvfbServer& server() {
    static XvfbServer s;
    return s;
}

// Starts Xvfb on a free display with one WxHx24 screen; returns its display name (":N").
std::string startXvfb(const std::string& who, int width, int height) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) throw FileError(who + ": cannot start Xvfb: pipe: " + std::strerror(errno));
    const std::string fdArg = std::to_string(fds[1]), screen = std::to_string(width) + "x" + std::to_string(height) + "x24";
    const pid_t parent = ::getpid();
    const pid_t pid = ::fork();
    if (pid < 0) {
        const int e = errno;
        ::close(fds[0]);
        ::close(fds[1]);
        throw FileError(who + ": cannot start Xvfb: fork: " + std::strerror(e));
    }
    if (pid == 0) {
        // The child: only async-signal-safe calls until exec.
        ::prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (::getppid() != parent) ::_exit(127);
        ::fcntl(fds[1], F_SETFD, 0); // the display number's pipe survives exec
        const int null = ::open("/dev/null", O_RDWR);
        if (null >= 0) {
            ::dup2(null, STDIN_FILENO);
            ::dup2(null, STDOUT_FILENO);
            ::dup2(null, STDERR_FILENO);
        }
        // -noreset: without it the server resets when its last client disconnects, dropping a
        // window that connects during the reset (a command that renders one window after another).
        const char* argv[] = {"Xvfb", "-displayfd", fdArg.c_str(), "-screen", "0", screen.c_str(), "-nolisten", "tcp", "-noreset", nullptr};
        ::execvp("Xvfb", const_cast<char* const*>(argv));
        ::_exit(127);
    }
    ::close(fds[1]);
    server().pid = pid;
    // Xvfb writes "N\n" once it listens on display N; EOF before that means it died.
    std::string number;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(kXvfbStartTimeoutMs);
    while (number.empty() || number.back() != '\n') {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
        pollfd p{fds[0], POLLIN, 0};
        const int ready = left > 0 ? ::poll(&p, 1, int(left)) : 0;
        if (ready < 0 && errno == EINTR) continue;
        char buf[16];
        const ssize_t n = ready > 0 ? ::read(fds[0], buf, sizeof buf) : 0;
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            ::close(fds[0]);
            server().stop();
            throw FileError(who + ": there is no X display (DISPLAY is unset) and Xvfb " +
                            (ready == 0 ? "did not report a display within " + std::to_string(kXvfbStartTimeoutMs / 1000) + " s"
                                        : std::string("failed to start (is the xvfb package installed? a file-size limit also stops it)")) +
                            "; set DISPLAY to an X server to draw there");
        }
        number.append(buf, std::size_t(n));
    }
    ::close(fds[0]);
    number.pop_back();
    return ":" + number;
}

} // namespace

void ensureDisplay(const std::string& who, int width, int height) {
    if (!std::getenv("DISPLAY")) {
        const std::string name = startXvfb(who, width, height);
        ::setenv("DISPLAY", name.c_str(), 1);
        ::setenv("LIBGL_ALWAYS_SOFTWARE", "1", 0); // Mesa llvmpipe: the same pixels on every machine
    }
    // VTK aborts the process when its X connection fails; ask X first, and say why.
    Display* d = XOpenDisplay(nullptr);
    if (!d)
        throw FileError(who + ": cannot open the X display " + std::getenv("DISPLAY") +
                        "; unset DISPLAY to let nimbus start its own Xvfb");
    XCloseDisplay(d);
}

} // namespace nimbus::tools
