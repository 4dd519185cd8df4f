// nimbus/prt/lobes.h — local, deformable PRT (Sloan, Luna & Snyder 2005): each vertex's
// transfer as a few zonal-harmonic lobes in the vertex's local frame, evaluated after
// deformation by turning the lobes with the vertex's new frame. GLM, the SH core and the
// standard library only (nimbus::prt_runtime); the fit is nimbus/prt/lobe_fit.h (nimbus::prt).
// docs/prt.md, "Deformable objects (LDPRT)".
//
// Convention. A lobe j of a vertex is a zonal harmonic: per band l and channel c a zonal
// coefficient g_jlc (its SH coefficient of Y_l0 about its own axis), turned to its unit axis
// s_j, where its SH coefficients are g_jlc · √(4π/(2l+1)) · Y_lm(s_j) (a zonal harmonic rotates
// by evaluating the basis at its axis). A vertex's fitted transfer is the sum of its lobes; its
// exit radiance under a lighting L (SH in the same frame as the axes) is
//     L_out,c = Σ_j Σ_l g_jlc √(4π/(2l+1)) Σ_m Y_lm(s_j) L_lm,c.
// Axes are stored in the vertex's local frame: Frame::fromZ(n) of its rest normal n (tangent
// x, bitangent y, normal z; nimbus/core/frame.h). After deformation the caller gives each
// vertex's new frame (the three unit axes as the columns of a rotation, object or world frame,
// in the lighting's frame); the axes turn with it.
#pragma once

#include <nimbus/core/constants.h>
#include <nimbus/prt/transfer_field.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <span>
#include <vector>

namespace nimbus::prt {

/// √(4π/(2l+1)): a zonal coefficient of band l turned to axis s has SH coefficients
/// zonalScale(l) · g_l · Y_lm(s).
inline double zonalScale(int l) { return std::sqrt(4.0 * kPi / (2.0 * l + 1.0)); }

/// The SH transfer a vertex's lobes stand for (order² RGB, in the frame `frame`, its rest frame
/// when null): what the fit error is measured on.
void lobeTransferSH(const LobeTransfer& t, std::size_t vertex, const glm::mat3* frame, std::span<float> out);

/// Each vertex's exit radiance under `lighting` (order² RGB, in the frames' frame) into `out`.
/// `frames` holds each vertex's deformed frame (columns: tangent, bitangent, normal), or is
/// empty for the rest pose (the object frame). Throws InvalidArgument for sizes that disagree.
void shadeLobes(const LobeTransfer& t, std::span<const glm::mat3> frames, std::span<const glm::vec3> lighting, std::span<glm::vec3> out);

/// The lobes in the runtime's layout (Note [Packed lobes] in lobes.cpp): blocks of kShadeBlock
/// vertices, each lobe's axis and zonal coefficients lane by lane, shaded many vertices at once.
struct PackedLobes {
    int order = 0, lobes = 0;
    std::size_t vertices = 0;
    /// Block b, lobe j, row r (axis x, y, z, then band l channel c at 3 + 3l + c), lane i at
    /// ((b · lobes + j) · (3 + 3 · order) + r) · kShadeBlock + i. A vertex without a normal has
    /// the axis +Z and zero coefficients.
    std::vector<float> data;
    /// Each vertex's rest frame, Frame::fromZ of its rest normal (identity without a normal).
    std::vector<glm::mat3> restFrames;
};
/// Throws InvalidArgument for lobes whose sizes disagree.
PackedLobes packLobes(const LobeTransfer& t);

/// shadeLobes on the packed layout: the same values to float rounding (tests), several times
/// faster (bench_prt, BM_LdprtShadePacked).
void shadeLobes(const PackedLobes& p, std::span<const glm::mat3> frames, std::span<const glm::vec3> lighting, std::span<glm::vec3> out);

} // namespace nimbus::prt
