// nimbus/runtime/probe_volume.h — sampling a baked probe field at runtime.
//
// What engines link so that dynamic objects are lit by the baked probes: GLM and the C++
// standard library only (no Embree, OpenVDB, VTK, OpenImageIO or TBB). A ProbeVolume loads a
// .nprobe file (fully validated by nimbus::lattice) and answers, for world-space positions
// [m] and unit normals:
//   * irradiance(positionWS, normalWS) → RGB [W/m²];
//   * radianceSH(positionWS) → the interpolated radiance SH (for PRT objects, glossy shading);
//   * batch forms over structure-of-arrays inputs.
// Interpolation is trilinear over the 8 surrounding probes, optionally extrapolating each
// along its gradient and weighting it by visibility (the bake's distance statistics) and the
// normal (leak-aware); outside the lattice positions clamp to it, or fade to a fallback
// ambient SH over a given distance.
//
// Thread-safety: a ProbeVolume is immutable after loading; every query is const and may run
// on many threads at once.
#pragma once

#include <nimbus/lattice/probe_field.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <filesystem>
#include <span>
#include <vector>

namespace nimbus::runtime {

enum class Outside { Clamp, Fade };

struct SampleOptions {
    bool gradients = true;  ///< extrapolate along per-probe gradients when the file has them
    bool leakAware = false; ///< visibility (Chebyshev) and normal weights; skips filled probes
    Outside outside = Outside::Clamp;
    float fadeDistance = 1.0f; ///< [m] with Outside::Fade: blend to `fallback` over this distance
};

class ProbeVolume {
public:
    explicit ProbeVolume(lattice::ProbeField field);
    static ProbeVolume load(const std::filesystem::path& file);

    int order() const { return mField.order; }
    const lattice::ProbeField& field() const { return mField; }

    /// Fallback ambient radiance SH (order² RGB triples) used outside the lattice with Fade.
    void setFallback(std::vector<glm::vec3> sh);

    /// Interpolated radiance SH at a position (order² RGB triples into `out`).
    void radianceSH(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options,
                    std::span<glm::vec3> out) const;
    glm::vec3 irradiance(const glm::vec3& positionWS, const glm::vec3& normalWS, const SampleOptions& options = {}) const;

    /// Batch irradiance over structure-of-arrays positions and normals; outputs r, g, b arrays.
    void irradianceBatch(std::span<const float> px, std::span<const float> py, std::span<const float> pz,
                         std::span<const float> nx, std::span<const float> ny, std::span<const float> nz,
                         std::span<float> r, std::span<float> g, std::span<float> b, const SampleOptions& options = {}) const;

private:
    lattice::ProbeField mField;
    std::vector<glm::vec3> mFallback;
    std::vector<float> mIrradianceScale; ///< Â_l per coefficient (clamped cosine, band-wise)
};

} // namespace nimbus::runtime
