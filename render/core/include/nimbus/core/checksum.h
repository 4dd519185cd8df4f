// nimbus/core/checksum.h — the checksum of nimbus's binary files (FNV-1a, 64 bit).
#pragma once

#include <cstddef>
#include <cstdint>

namespace nimbus {

/// FNV-1a's offset basis: the hash of nothing.
inline constexpr std::uint64_t kFnv1a64Basis = 0xcbf29ce484222325ull;

/// The hash of `data`, continuing from `h` (the hash of what came before it), so that a hash
/// can be taken over several buffers: fnv1a64(b, nb, fnv1a64(a, na)) hashes a then b.
inline std::uint64_t fnv1a64(const std::uint8_t* data, std::size_t size, std::uint64_t h = kFnv1a64Basis) {
    for (std::size_t i = 0; i < size; ++i) {
        h ^= data[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

} // namespace nimbus
