// nimbus/core/allocator.h — where the memory of nimbus's probe data comes from.
//
// Engines account for every byte and often own the heap (a console's memory budget, a level
// streaming arena, a tracking allocator in debug builds). Every array of a probe field
// (lattice::ProbeField's SH, gradients, flags, offsets, statistics, layers, brick tables, its
// levels) and of a runtime::ProbeVolume's tables is a nimbus::Array, whose blocks come from
// the hooks set here — or from operator new when none are set. So is the file a volume is
// read from (ProbeVolume::tryLoad). The small rest (messages, light names, the bake's
// parameter text) uses the default heap.
//
//     nimbus::Allocator hooks;
//     hooks.allocate = [](std::size_t bytes, std::size_t alignment, void* user) { … };
//     hooks.deallocate = [](void* p, std::size_t bytes, std::size_t alignment, void* user) { … };
//     hooks.user = &myArena;
//     if (!nimbus::setAllocator(hooks)) …; // before the first load
//
// The C API's nimbus_set_allocator is the same. A block goes back to the hooks that gave it,
// so setAllocator is refused while any block from the current ones is held (heldBytes() > 0).
// An allocate hook that returns nullptr is an out-of-memory: std::bad_alloc, which the try*
// loaders and the C API turn into their message (without exceptions, termination).
//
// Thread-safety: allocation and release may run on any thread (the hooks must allow it);
// setAllocator must not run while another thread loads, copies or frees probe data.
#pragma once

#include <nimbus/core/error.h>

#include <atomic>
#include <cstddef>
#include <limits>
#include <new>
#include <vector>

namespace nimbus {

/// An allocator's two functions and its state; both functions set, or neither (the default:
/// operator new and delete). `alignment` is a power of two; `bytes` > 0.
struct Allocator {
    void* (*allocate)(std::size_t bytes, std::size_t alignment, void* user) = nullptr;
    void (*deallocate)(void* memory, std::size_t bytes, std::size_t alignment, void* user) = nullptr;
    void* user = nullptr;
};

namespace detail {
struct AllocatorState {
    Allocator hooks;
    std::atomic<std::size_t> heldBytes{0};
};
inline AllocatorState gAllocator;
} // namespace detail

/// Routes probe data's arrays through `hooks` (see above), or back to operator new with
/// Allocator{}. False, and nothing changes, when only one function is set or when blocks from
/// the current hooks are still held.
inline bool setAllocator(const Allocator& hooks) noexcept {
    if ((hooks.allocate == nullptr) != (hooks.deallocate == nullptr)) return false;
    if (detail::gAllocator.heldBytes.load(std::memory_order_acquire) != 0) return false;
    detail::gAllocator.hooks = hooks;
    return true;
}

/// Bytes of probe data's arrays held now (from the hooks, or from operator new without them).
inline std::size_t heldBytes() noexcept { return detail::gAllocator.heldBytes.load(std::memory_order_relaxed); }

/// The std::allocator nimbus::Array uses: stateless, so arrays move and swap freely; every
/// block goes to the hooks of nimbus::setAllocator.
template <class T>
struct ArrayAllocator {
    using value_type = T;
    ArrayAllocator() noexcept = default;
    template <class U>
    ArrayAllocator(const ArrayAllocator<U>&) noexcept {}

    T* allocate(std::size_t n) {
        if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) NIMBUS_THROW(std::bad_alloc());
        const std::size_t bytes = n * sizeof(T);
        const Allocator& h = detail::gAllocator.hooks;
        void* p = h.allocate ? h.allocate(bytes, alignof(T), h.user) : ::operator new(bytes, std::align_val_t(alignof(T)), std::nothrow);
        if (p == nullptr) NIMBUS_THROW(std::bad_alloc());
        detail::gAllocator.heldBytes.fetch_add(bytes, std::memory_order_relaxed);
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t n) noexcept {
        const std::size_t bytes = n * sizeof(T);
        detail::gAllocator.heldBytes.fetch_sub(bytes, std::memory_order_release);
        const Allocator& h = detail::gAllocator.hooks;
        if (h.deallocate)
            h.deallocate(p, bytes, alignof(T), h.user);
        else
            ::operator delete(p, std::align_val_t(alignof(T)));
    }
    template <class U>
    bool operator==(const ArrayAllocator<U>&) const noexcept {
        return true;
    }
};

/// A std::vector whose blocks come from nimbus::setAllocator's hooks.
template <class T>
using Array = std::vector<T, ArrayAllocator<T>>;

} // namespace nimbus
