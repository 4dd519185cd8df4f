// nimbus/fields/shadow_field.h — shadow fields (Zhou et al. 2005) with SH exponentiation
// (Ren et al. 2006) for rigid objects and local lights that move.
//
// What it is. The irradiance at a receiver point x with unit normal n,
//     E(x, n) = ∫ L(x, ω) V(x, ω) max(0, n·ω) dω,
// is evaluated in SH of order n (4 to 6; `order` below): L from the lights, V = Π V_i the
// visibility left by the blockers, and the clamped cosine T_n(ω) = max(0, n·ω) as a zonal
// harmonic rotated to n. Each factor is precomputed on concentric shells around its owner:
//   * an object occlusion field (OcclusionField, "OOF") stores, at the sample points of K
//     shells × 6·R² cube texels around a rigid object, the SH of its occlusion
//     O(p, ω) = 1 − V(p, ω) (1 where the object blocks direction ω seen from p), and the SH
//     of log V for the exponentiation path (below);
//   * a source radiance field (SourceField, "SRF") stores the SH of the radiance that one
//     local light (point, spot, sphere, rect) sends to each sample point around it;
//     distant light (the environment and directional lights) is one constant SRF.
// At runtime the fields are interpolated trilinearly (between the two nearest shells with
// weights linear in a bounding sphere's solid angle, bilinearly between the four nearest texels of a cube face), rotated from the
// owner's frame into the world (sh::ShRotation; an OOF is blended in the frames of its samples
// and rotated once per blocker and query by sh::ZyzRotator, Note [Aligned interpolation]),
// and combined:
//   Product       V = (1 − O₁) * (1 − O₂) * …  by the SH triple product (sh::TripleProduct),
//                 one product per blocker (Zhou et al.);
//   Exponentiation V = exp*(Σ log V_i): the blockers' log-visibility vectors are summed and
//                 exponentiated once (Ren et al.), exp* evaluated in the same truncated
//                 product algebra by scaling and squaring (Note [exp*] in shadow_field.cpp):
//                 3 + ⌈log₂ s⌉ products whatever the blocker count.
// and E = Σ_i L_i (V * T_n)_i — one more product, shared by every light with the same
// blockers. A blocker shadows a local light only when it can lie between the light and the
// receiver (its bounding sphere starts nearer than the light); it shadows distant light
// always.
//
// Spaces and units. Fields live in their owner's frame (object frame of the mesh, in
// metres; a light's SRF in the frame of the light as the scene gives it). A blocker instance
// is placed by a Placement (x_w = t + s R x_o; occlusion is invariant under the similarity,
// directions turn by R). A light instance is placed by a translation (its SRF moves with it).
// Radiance in W·sr⁻¹·m⁻², irradiance in W·m⁻², linear RGB. SH convention: nimbus/sh/basis.h.
//
// Shells. An object's shells run from `innerRadius` (0.25 × the bounding radius by default)
// to `outerRadius` (8 × the bounding radius: a sphere's occlusion there is 0.4% of the
// sphere), dense near the bounding sphere, where occlusion changes fastest (Note [Shell
// radii]); a light's are geometric. Inside the innermost shell the innermost values hold;
// past the outermost shell the OOF fades linearly to zero over one more shell step (its
// `influenceRadius`), so its edge is not a step, and an SRF falls off as 1/r² from its
// outermost shell (exact for any light seen from afar).
//
// Thread-safety: fields and a prepared ShadowScene are immutable; const members may run on
// many threads at once.
#pragma once

#include <nimbus/fields/placement.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/coeffs.h>
#include <nimbus/sh/exponential.h>
#include <nimbus/sh/product.h>
#include <nimbus/sh/rotation.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

namespace nimbus::fields {

inline constexpr int kMinShadowOrder = 1;
inline constexpr int kMaxShadowOrder = kMaxFileOrder; // nimbus/core/limits.h

/// K shells × 6·R² texels around `center`, at increasing radii.
struct ShellLayout {
    glm::dvec3 center{0.0};
    int resolution = 0;
    std::vector<double> radii; ///< strictly increasing, > 0
    double ownerRadius = 0.0;  ///< the owner's bounding radius (radial weights)

    /// K radii geometric from inner to outer (a light's SRF).
    static std::vector<double> geometricRadii(int shells, double inner, double outer);
    /// An object's radii (Note [Shell radii] in shadow_field.cpp): a quarter of them evenly
    /// from `inner` up to the bounding radius ρ, the rest geometric in the distance from ρ
    /// (first step 0.1 ρ) out to `outer`.
    static std::vector<double> objectRadii(int shells, double boundingRadius, double inner, double outer);

    int shells() const { return int(radii.size()); }
    double innerRadius() const { return radii.front(); }
    double outerRadius() const { return radii.back(); }
    std::size_t texelsPerShell() const { return std::size_t(6) * std::size_t(resolution) * std::size_t(resolution); }
    std::size_t samples() const { return radii.size() * texelsPerShell(); }
    /// One more step past the outermost shell (the ratio of the last two radii; 1.25 for one).
    double influenceRadius() const;
    /// Sample index of shell k, face, column i, row j (sh/cubemap.h texel layout).
    std::size_t index(int shell, int face, int i, int j) const {
        return (std::size_t(shell) * 6 + std::size_t(face)) * std::size_t(resolution) * std::size_t(resolution) +
               std::size_t(j) * std::size_t(resolution) + std::size_t(i);
    }
    glm::dvec3 samplePoint(std::size_t sample) const;
    /// The variable radial weights are linear in (Note [Radial weights] in shadow_field.cpp).
    double radialVariable(double r) const;

    /// Up to 8 samples and weights for a point of the owner's frame. Past the outermost
    /// shell an OOF (`fadeOut`) fades linearly to zero at influenceRadius(), an SRF falls off
    /// as 1/r² (the weights of the outer shell scaled by (outer / r)²).
    struct Taps {
        std::array<std::uint32_t, 8> sample{};
        std::array<double, 8> weight{};
        int count = 0;
        glm::dvec3 direction{0.0, 0.0, 1.0}; ///< unit, from the centre to the point
        int face = 0;                        ///< the cube face of `direction` (every tap's)
    };
    Taps taps(const glm::dvec3& pointOwner, bool fadeOut) const;
};

struct OcclusionFieldOptions {
    int shells = 16;          ///< concentric shells
    int resolution = 16;      ///< cube-map face resolution per shell
    int order = 4;            ///< SH order (4 to 6 recommended, 1 to 8 accepted)
    int rays = 1024;          ///< visibility rays per sample point
    double innerRadius = 0.0; ///< [m], object frame; 0 = 0.25 × the bounding radius
    double outerRadius = 0.0; ///< [m], object frame; 0 = 8 × the bounding radius
    std::uint64_t seed = 1;
};

struct ShadowBakeReport {
    std::uint64_t rays = 0;
    double seconds = 0.0;
};

/// The object occlusion field of one rigid mesh.
class OcclusionField {
public:
    OcclusionField() = default;
    /// Ray-casts the mesh (positions taken as the object frame) with Embree. Throws
    /// InvalidArgument for bad options or an empty mesh.
    static OcclusionField bake(const scene::Mesh& mesh, const OcclusionFieldOptions& options, ShadowBakeReport* report = nullptr);

    int order() const { return mOrder; }
    const ShellLayout& layout() const { return mLayout; }
    double radius() const { return mRadius; } ///< bounding radius about layout().center
    /// Occlusion SH (order² values, object frame) at a point of the object frame.
    void occlusion(const glm::dvec3& pointObject, std::span<double> out) const;
    /// SH of log V (order² values) at a point of the object frame.
    void logVisibility(const glm::dvec3& pointObject, std::span<double> out) const;
    /// The same in the query direction's own frame F (Note [Aligned interpolation] in
    /// shadow_field.cpp): the object-frame SH is ShRotation(F) applied to `out`.
    glm::dmat3 occlusionLocal(const glm::dvec3& pointObject, std::span<double> out) const { return interpolateLocal(mOcclusion, pointObject, out); }
    glm::dmat3 logVisibilityLocal(const glm::dvec3& pointObject, std::span<double> out) const { return interpolateLocal(mLog, pointObject, out); }
    /// The stored sample values (samples × order², sample-major, each in its sample's frame).
    const std::vector<float>& occlusionSamples() const { return mOcclusion; }
    const std::vector<float>& logSamples() const { return mLog; }
    std::size_t bytes() const { return (mOcclusion.size() + mLog.size()) * sizeof(float); }

    /// Binary file (docs/fields.md), written atomically. Throws FileError.
    void write(const std::filesystem::path& file) const;
    /// Throws FileError naming the file and the field that is wrong.
    static OcclusionField read(const std::filesystem::path& file);

private:
    glm::dmat3 interpolateLocal(const std::vector<float>& values, const glm::dvec3& p, std::span<double> out) const;
    void interpolateObject(const std::vector<float>& values, const glm::dvec3& p, std::span<double> out) const;

    int mOrder = 0;
    double mRadius = 0.0;
    ShellLayout mLayout;
    std::vector<float> mOcclusion, mLog;
};

/// The frame of a sample or query in direction `dir` (unit, from the owner's centre) on cube
/// face `face`: columns x, y, z with z = −dir (Note [Aligned interpolation]).
glm::dmat3 sampleFrame(const glm::dvec3& dir, int face);

/// The floor below which the log-visibility is clamped (V = 0 cannot be logged): fully
/// blocked directions keep e^kLogFloor of the light. Note [log V] in shadow_field.cpp.
inline constexpr double kLogFloor = -4.0;

/// Radiance SH (order², world frame of the light) that `light` sends to `point`, unoccluded:
/// a point or spot light is a delta of intensity/d² (times the spot falloff), a sphere light
/// a uniform disc (sh::discSH), a rect light a 16 × 16 quadrature of its area. Directional
/// lights are distant (see distantLightSH). The slow reference of SourceField.
sh::RadianceSH localLightSH(const scene::Light& light, const glm::dvec3& point, int order);
/// Radiance SH of the distant light: the environment (projected by quadrature) and the
/// directional lights (discs of their angular radius).
sh::RadianceSH distantLightSH(const scene::Scene& scene, int order);

/// The source radiance field of one local light.
class SourceField {
public:
    SourceField() = default;
    /// Samples localLightSH on shells around the light (inner radius: the sphere light's
    /// radius, or 1% of the outer; outer: `outerRadius`). Throws InvalidArgument for a
    /// directional light or bad options.
    static SourceField bake(const scene::Light& light, int order, int shells, int resolution, double outerRadius);
    int order() const { return mOrder; }
    const ShellLayout& layout() const { return mLayout; }
    /// Radiance SH at a point of the light's frame.
    sh::RadianceSH radiance(const glm::dvec3& pointLight) const;
    /// The same into `out` (resized to the field's order when it differs; no allocation
    /// otherwise).
    void radiance(const glm::dvec3& pointLight, sh::RadianceSH& out) const;
    std::size_t bytes() const { return mValues.size() * sizeof(float); }

private:
    int mOrder = 0;
    ShellLayout mLayout;
    std::vector<float> mValues; ///< samples × order² × 3 (RGB per coefficient), each in its sample's frame
    std::shared_ptr<const sh::ZyzRotator> mRotator;
};

/// SH (order², world frame) of the receiver's cosine transfer max(0, n·ω) about the unit
/// normal n: the clamped cosine's zonal coefficients Â_l √((2l+1)/4π), rotated to n.
std::vector<double> cosineTransfer(int order, const glm::dvec3& normal);


enum class ShadowMethod { Product, Exponentiation };

struct ShadowBlocker {
    const OcclusionField* field = nullptr;
    Placement placement;
};
struct ShadowLight {
    const SourceField* field = nullptr;
    glm::dvec3 offset{0.0}; ///< translation of the light from where it was baked [m]
};

/// One frame of blockers and lights, prepared for many receiver queries.
class ShadowScene {
public:
    /// Every field must have `order`; placements must be proper rotations and positive scales.
    ShadowScene(int order, std::vector<ShadowBlocker> blockers, std::vector<ShadowLight> lights, sh::RadianceSH distant);
    int order() const { return mOrder; }
    /// E(x, n) [W·m⁻²] at a world point and unit normal, clamped below at 0 (the negative
    /// lobes of a truncated product; the unclamped value is `raw` when asked for).
    glm::dvec3 irradiance(const glm::dvec3& point, const glm::dvec3& normal, ShadowMethod method, glm::dvec3* raw = nullptr) const;
    /// The blockers whose influence sphere contains the point (the query's "find the
    /// blockers" step), for statistics.
    int blockersNear(const glm::dvec3& point) const;

private:
    int mOrder;
    sh::TripleProduct mProduct;
    sh::ZyzRotator mRotator;
    std::vector<double> mZonal; ///< the clamped cosine's zonal coefficients
    std::vector<ShadowBlocker> mBlockers;
    std::vector<ShadowLight> mLights;
    sh::RadianceSH mDistant;
};

} // namespace nimbus::fields
