// Running a packed-shading kernel over a PackedTransfer's blocks (Note [Packed shading] in
// transfer_field.cpp), inside nimbus::prt_runtime.
#pragma once

#include <nimbus/prt/transfer_field.h>

#include <span>

namespace nimbus::prt::detail {

/// Calls kernel(firstBlock, blockCount, rgb) so that the whole blocks of `vertices` write
/// straight into `out` (RGB triples) and a padded last block writes through a scratch block, of
/// which only its real vertices are kept. `out` holds at least `vertices` entries.
template <class Kernel>
void forEachBlockRun(std::size_t vertices, std::span<glm::vec3> out, Kernel&& kernel) {
    if (vertices == 0) return;
    static_assert(sizeof(glm::vec3) == 3 * sizeof(float), "glm::vec3 is three packed floats");
    const std::size_t whole = vertices / kShadeBlock;
    kernel(std::size_t(0), whole, &out[0].x);
    if (whole * kShadeBlock == vertices) return;
    float rgb[3 * kShadeBlock];
    kernel(whole, std::size_t(1), rgb);
    for (std::size_t i = whole * kShadeBlock; i < vertices; ++i) {
        const std::size_t lane = i - whole * kShadeBlock;
        out[i] = glm::vec3(rgb[3 * lane], rgb[3 * lane + 1], rgb[3 * lane + 2]);
    }
}

} // namespace nimbus::prt::detail
