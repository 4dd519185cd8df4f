// Editing a nimbus file's bytes by hand in the format tests.
#pragma once

#include <nimbus/core/checksum.h>

#include <cstdint>
#include <vector>

namespace nimbus::test {

/// After changing bytes by hand: the trailing FNV-1a checksum over the rest redone, so that
/// the reader's structural checks, not the checksum, refuse the change.
inline void rechecksum(std::vector<std::uint8_t>& b) {
    const std::uint64_t sum = fnv1a64(b.data(), b.size() - 8);
    for (int k = 0; k < 8; ++k) b[b.size() - 8 + std::size_t(k)] = std::uint8_t(sum >> (8 * k));
}

} // namespace nimbus::test
