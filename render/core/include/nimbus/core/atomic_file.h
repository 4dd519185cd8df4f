// nimbus/core/atomic_file.h — all-or-nothing file output.
//
// Every file nimbus writes goes through AtomicOutput: the data is written to a temporary
// file in the destination's own folder (so the final rename stays on one file system and is
// atomic on POSIX), and only commit() renames it over the destination. If the writer throws,
// or the process dies, the destination is untouched; the destructor removes an uncommitted
// temporary.
//
//     nimbus::AtomicOutput out("bake.nprobe");
//     writeEverything(out.path());   // any writer that takes a path
//     out.commit();                  // rename(tmp, "bake.nprobe")
//
// The temporary keeps the destination's extension (name.tmp-<pid>-<n>.ext) so that writers
// choosing a format by extension (OpenImageIO, VTK) still pick the right one.
//
// Thread-safety: distinct AtomicOutput objects may be used from different threads.
#pragma once

#include <nimbus/core/error.h>

#include <atomic>
#include <filesystem>
#include <string>
#include <system_error>
#include <unistd.h>

namespace nimbus {

class AtomicOutput {
public:
    explicit AtomicOutput(std::filesystem::path destination) : mDestination(std::move(destination)) {
        static std::atomic<unsigned> counter{0};
        const std::filesystem::path dir = mDestination.has_parent_path() ? mDestination.parent_path()
                                                                         : std::filesystem::path(".");
        std::error_code ec;
        if (!std::filesystem::is_directory(dir, ec))
            throw FileError(mDestination.string() + ": expected an existing folder '" + dir.string() +
                            "' to write into");
        mTemporary = dir / (mDestination.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                            std::to_string(counter++) + mDestination.extension().string());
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

    /// Atomically replaces the destination with the temporary file.
    void commit() {
        std::error_code ec;
        std::filesystem::rename(mTemporary, mDestination, ec);
        if (ec)
            throw FileError(mDestination.string() + ": could not move the finished file into place: " +
                            ec.message());
        mCommitted = true;
    }

private:
    std::filesystem::path mDestination;
    std::filesystem::path mTemporary;
    bool mCommitted = false;
};

} // namespace nimbus
