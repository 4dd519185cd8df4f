// nimbus/core/atomic_file.h — all-or-nothing file output.
//
// Every file nimbus writes goes through AtomicOutput: the data is written to a temporary
// file in the destination's own folder (so the final rename stays on one file system and is
// atomic on POSIX), and only commit() puts it in place. commit() first makes sure every byte
// reached the disk (fsync, so a full disk or a file-size limit that a writer ignored shows up
// here), then renames, then syncs the folder. If the writer throws, or the process dies, the
// destination is untouched; the destructor removes an uncommitted temporary, and the next
// AtomicOutput for the same destination removes temporaries that dead processes left.
//
//     nimbus::AtomicOutput out("bake.nprobe");
//     writeEverything(out.path());   // any writer that takes a path
//     out.commit();                  // fsync, rename(tmp, "bake.nprobe"), fsync the folder
//
// A writer from a library that may ignore write errors (OpenVDB, VTK, OpenImageIO) must be
// checked after writing (its file read back) before commit(): see the exporters.
//
// The temporary keeps the destination's extension (name.tmp-<pid>-<n>.ext) so that writers
// choosing a format by extension (OpenImageIO, VTK) still pick the right one.
//
// AtomicOutputSet commits several outputs of one command together: every output is checked
// before any work (folders exist and are writable, no path twice, none equal to an input),
// every writer fills its temporary, and only then are they all renamed.
//
// POSIX (open, fsync, rename, getpid, kill): the bake's side only; the runtime never includes it
// (tools/check_runtime_symbols.sh checks).
//
// Thread-safety: distinct AtomicOutput objects may be used from different threads.
#pragma once

#include <nimbus/core/error.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>
#include <span>
#include <signal.h>
#include <string>
#include <system_error>
#include <vector>

#include <fcntl.h>
#include <unistd.h>

namespace nimbus {

namespace detail {

inline std::string osReason(int err) { return std::strerror(err); }

/// fsync of an existing file or folder; false with errno set when it fails.
inline bool syncPath(const std::filesystem::path& p, bool directory) {
    const int fd = ::open(p.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
    if (fd < 0) return false;
    const bool ok = ::fsync(fd) == 0 || errno == EINVAL; // EINVAL: the file system cannot sync
    const int saved = errno;
    ::close(fd);
    errno = saved;
    return ok;
}

/// Removes `stem.tmp-<pid>-<n><ext>` files in `dir` whose process no longer exists.
inline void removeStaleTemporaries(const std::filesystem::path& dir, const std::string& stem, const std::string& ext) {
    std::error_code ec;
    std::filesystem::directory_iterator it(dir, ec);
    if (ec) return;
    const std::string prefix = stem + ".tmp-";
    for (const auto& entry : it) {
        const std::string name = entry.path().filename().string();
        if (name.size() <= prefix.size() + ext.size() || name.compare(0, prefix.size(), prefix) != 0 ||
            name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
            continue;
        const std::string middle = name.substr(prefix.size(), name.size() - prefix.size() - ext.size()); // <pid>-<n>
        const std::size_t dash = middle.find('-');
        if (dash == 0 || dash == std::string::npos || middle.find_first_not_of("0123456789-") != std::string::npos) continue;
        const long pid = std::strtol(middle.substr(0, dash).c_str(), nullptr, 10);
        if (pid <= 0 || pid == long(::getpid())) continue;
        if (::kill(pid_t(pid), 0) != 0 && errno == ESRCH) std::filesystem::remove(entry.path(), ec);
    }
}

} // namespace detail

/// Writes `n` bytes as the whole content of `path` (a temporary), checking every write and
/// the close; FileError naming `name` (the destination) and the system's reason otherwise.
inline void writeWholeFile(const std::filesystem::path& path, const void* data, std::size_t n, const std::string& name) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) throw FileError(name + ": could not be opened for writing: " + detail::osReason(errno));
    const auto* p = static_cast<const char*>(data);
    std::size_t done = 0;
    while (done < n) {
        const ssize_t w = ::write(fd, p + done, n - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            const int err = w < 0 ? errno : ENOSPC;
            ::close(fd);
            throw FileError(name + ": could not be written (" + std::to_string(done) + " of " + std::to_string(n) +
                            " bytes): " + detail::osReason(err));
        }
        done += std::size_t(w);
    }
    if (::close(fd) != 0) throw FileError(name + ": could not be written: " + detail::osReason(errno));
}

class AtomicOutput {
public:
    /// Refuses (FileError naming the destination) a missing or read-only folder and a
    /// destination that is a folder, before anything is written.
    explicit AtomicOutput(std::filesystem::path destination) : mDestination(std::move(destination)) {
        static std::atomic<unsigned> counter{0};
        const std::filesystem::path dir = folder();
        std::error_code ec;
        if (!std::filesystem::is_directory(dir, ec))
            throw FileError(mDestination.string() + ": expected an existing folder '" + dir.string() + "' to write into");
        if (::access(dir.c_str(), W_OK) != 0)
            throw FileError(mDestination.string() + ": the folder '" + dir.string() + "' is not writable: " + detail::osReason(errno));
        if (std::filesystem::is_directory(mDestination, ec))
            throw FileError(mDestination.string() + ": expected a file name, got a folder");
        detail::removeStaleTemporaries(dir, mDestination.stem().string(), mDestination.extension().string());
        mTemporary = dir / (mDestination.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) +
                            mDestination.extension().string());
    }
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;
    ~AtomicOutput() {
        if (!mCommitted) {
            std::error_code ec;
            std::filesystem::remove(mTemporary, ec);
        }
    }

    /// Where the writer should write.
    const std::filesystem::path& path() const { return mTemporary; }
    const std::filesystem::path& destination() const { return mDestination; }

    /// Checks that the temporary exists and is on disk (fsync); FileError otherwise, with the
    /// destination untouched. commit() calls it; AtomicOutputSet calls it for every output
    /// before renaming any.
    void prepare() {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(mTemporary, ec))
            throw FileError(mDestination.string() + ": the writer produced no file");
        if (!detail::syncPath(mTemporary, false))
            throw FileError(mDestination.string() + ": could not be written to disk: " + detail::osReason(errno));
        mPrepared = true;
    }
    /// Atomically replaces the destination with the (prepared) temporary.
    void publish() {
        if (!mPrepared) prepare();
        std::error_code ec;
        std::filesystem::rename(mTemporary, mDestination, ec);
        if (ec) throw FileError(mDestination.string() + ": could not move the finished file into place: " + ec.message());
        mCommitted = true;
        detail::syncPath(folder(), true); // best effort: the rename itself has happened
    }
    void commit() {
        prepare();
        publish();
    }

private:
    std::filesystem::path folder() const { return mDestination.has_parent_path() ? mDestination.parent_path() : std::filesystem::path("."); }

    std::filesystem::path mDestination;
    std::filesystem::path mTemporary;
    bool mPrepared = false;
    bool mCommitted = false;
};

/// Writes `bytes` to `path` all or nothing (AtomicOutput); FileError naming the file when the
/// folder is missing, the file cannot be opened, or a write or the close fails (disk full).
inline void writeBytesAtomically(const std::filesystem::path& path, std::span<const std::uint8_t> bytes) {
    AtomicOutput out(path);
    writeWholeFile(out.path(), bytes.data(), bytes.size(), path.string());
    out.commit();
}

/// The outputs of one command, committed together or not at all.
class AtomicOutputSet {
public:
    /// Inputs no output may overwrite (the scene, the mesh, the file being converted).
    void addInput(const std::filesystem::path& input) {
        if (!input.empty()) mInputs.push_back(key(input));
    }
    /// Registers an output (ignored when empty) and returns where its writer should write.
    /// FileError naming `what` (the option that named it) for a path given twice or equal
    /// to an input, and AtomicOutput's refusals.
    std::filesystem::path add(const std::filesystem::path& output, const std::string& what) {
        if (output.empty()) return {};
        const std::string k = key(output);
        for (const std::string& in : mInputs)
            if (in == k) throw FileError(output.string() + ": " + what + ": expected a new file, got the input itself");
        for (const auto& [other, name] : mKeys)
            if (other == k) throw FileError(output.string() + ": " + what + ": expected a path of its own, got the one given for " + name);
        mKeys.emplace_back(k, what);
        mOutputs.push_back(std::make_unique<AtomicOutput>(output));
        return mOutputs.back()->path();
    }
    /// Runs `write(temporary)` for the output whose temporary add() returned; a FileError it
    /// throws names the destination instead of the temporary.
    template <typename Write>
    void write(const std::filesystem::path& temporary, Write&& write) {
        try {
            write(temporary);
        } catch (const FileError& e) {
            std::string m = e.what();
            for (const auto& o : mOutputs)
                for (std::size_t at = m.find(o->path().string()); at != std::string::npos; at = m.find(o->path().string(), at))
                    m.replace(at, o->path().string().size(), o->destination().string());
            throw FileError(m);
        }
    }
    /// Every output prepared (on disk), then every one renamed into place.
    void commitAll() {
        for (auto& o : mOutputs) o->prepare();
        for (auto& o : mOutputs) o->publish();
    }

private:
    static std::string key(const std::filesystem::path& p) {
        std::error_code ec;
        const std::filesystem::path c = std::filesystem::weakly_canonical(std::filesystem::absolute(p, ec), ec);
        return (ec ? p : c).lexically_normal().string();
    }
    std::vector<std::string> mInputs;
    std::vector<std::pair<std::string, std::string>> mKeys;
    std::vector<std::unique_ptr<AtomicOutput>> mOutputs;
};

} // namespace nimbus
