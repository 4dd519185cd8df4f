// nimbus/runtime/volume_slot.h — hot reload: a new bake replaces the loaded one while other
// threads sample.
//
// A VolumeSlot holds an immutable ProbeVolume behind a shared pointer. A sampling
// thread takes a snapshot (get()) and queries it for as long as it likes — a frame, a batch —
// while another thread loads the new bake (ProbeVolume::tryLoad, off the render thread) and
// publishes it (replace()); threads that took the old snapshot finish on the old volume, which
// is freed when the last of them lets go. No query ever sees half of each.
//
//     runtime::VolumeSlot slot(std::make_shared<const runtime::ProbeVolume>(runtime::ProbeVolume::load(path)));
//     // any thread, per frame:
//     const auto volume = slot.get();
//     volume->irradianceBatch(...);
//     // the reload thread, when the file changed:
//     if (auto r = runtime::ProbeVolume::tryLoad(path)) slot.replace(std::make_shared<const runtime::ProbeVolume>(std::move(*r.volume)));
//
// Take one snapshot per batch or frame, not per point: get() takes a mutex for the copy of
// the pointer (tens of nanoseconds uncontended). A mutex rather than
// std::atomic<std::shared_ptr>: libstdc++ 12's implementation of the latter guards its pointer
// with a lock bit that ThreadSanitizer reports as a data race, and MSVC's differs again; the
// mutex is correct everywhere and provably so.
//
// Thread-safety: get() and replace() may run on any threads at once (tested under
// ThreadSanitizer: tests/runtime/kernel_test.cpp, ctest `runtime.kernel` in build-runtime-tsan).
#pragma once

#include <nimbus/runtime/probe_volume.h>

#include <memory>
#include <mutex>

namespace nimbus::runtime {

class VolumeSlot {
public:
    explicit VolumeSlot(std::shared_ptr<const ProbeVolume> volume = {}) : mVolume(std::move(volume)) {}
    VolumeSlot(const VolumeSlot&) = delete;
    VolumeSlot& operator=(const VolumeSlot&) = delete;

    /// The volume now in the slot (null before the first), kept alive while the caller holds it.
    std::shared_ptr<const ProbeVolume> get() const {
        const std::lock_guard<std::mutex> lock(mMutex);
        return mVolume;
    }
    /// Publishes `volume`: later get()s return it; earlier snapshots keep the old one, which is
    /// freed (outside the lock) when the last of them lets go.
    void replace(std::shared_ptr<const ProbeVolume> volume) {
        {
            const std::lock_guard<std::mutex> lock(mMutex);
            mVolume.swap(volume);
        }
        // `volume` now holds the old one: released here, not under the lock.
    }

private:
    mutable std::mutex mMutex;
    std::shared_ptr<const ProbeVolume> mVolume;
};

} // namespace nimbus::runtime
