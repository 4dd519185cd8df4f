// nimbus/bake/error_estimate.h — stage: the bake's error against the reference path tracer,
// where receivers are (what every bake reports next to its time).
//
// The points come in groups, because an estimate from open space alone is flattering: the
// fields go wrong next to walls (light leaks through thin walls, shadows fall between
// probes), in doorways and under lights (1/r² outruns any lattice), which is where dynamic
// objects and surfaces are. Every group draws its points in free space (not in or touching
// geometry) inside the allocated lattice's cells (half a spacing beyond its outer probes,
// where the sampler clamps), with uniformly random normals:
//   open         uniformly in the lattice's cells' box;
//   near surface 2–30 cm from a surface point drawn by area, on either side of it;
//   doorway      where the free width across x or z is under 1.3 m and over 2.5 m along the
//                other (found by rejection; none in a scene without such passages);
//   under light  0.1–1.5 m from a point, spot, sphere or rect light, on its lit side.
// The points are split evenly between the groups the scene has, round robin, so no group
// can be avoided; each group's error is reported, worst first.
//
// Thread-safety: reentrant; makeErrorPoints runs the reference on the caller's task arena.
#pragma once

#include <nimbus/bake/capture_pass.h>
#include <nimbus/bake/sample.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace nimbus::bake {

enum class ErrorGroup : int { Open = 0, NearSurface = 1, Doorway = 2, UnderLight = 3 };
inline constexpr int kErrorGroups = 4;
/// "open", "near surface", "doorway", "under light".
const char* errorGroupName(ErrorGroup g);

/// Points, their normals and groups, and the reference path tracer's irradiance there.
struct ErrorPoints {
    std::vector<glm::dvec3> points, normals, reference, referenceError;
    std::vector<ErrorGroup> groups;
};
/// The reference's noise the estimate aims for at each point: its standard error over the
/// point's floored irradiance (relativeError's denominator). 2.5% keeps the noise a quarter
/// of a 10% target, where 2,048 paths left 9.5% in the courtyard's sunlit points.
inline constexpr double kReferenceNoiseTarget = 0.025;
/// Points noisier than that are sampled further, doubling, up to this many times `samples`.
inline constexpr std::uint64_t kReferenceSampleGrowth = 16;
/// The least distance from a drawn point to any surface [m], the near-surface group's own
/// lower bound. Closer, a point measures the ray tracer's self-intersection margin rather
/// than light: one drawn 2 cm from a courtyard wall's foot lay 0.3 mm above the ground, where
/// the reference (its paths offset along the point's normal, into the ground) read 0 and the
/// probes 0.65 W/m² — 600% at one point, 2.4 points of the scene's mean on its own.
inline constexpr double kErrorPointClearance = 0.02;
/// `count` points drawn from `seed` as above, at least kErrorPointClearance from every
/// surface, each with a reference of `samples` paths, or
/// more (up to kReferenceSampleGrowth times) where its noise is above kReferenceNoiseTarget;
/// the references shared among `distribution`'s ranks when given (every rank returns them all),
/// and read from and kept in `stages` when given (a bake's checkpoint).
ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed, Distribution* distribution = nullptr, StageStore* stages = nullptr);

/// The reference at given points, all with one normal (a slice through the scene): points
/// not in free space inside the allocated lattice (as the groups above require) are dropped,
/// and `kept` (when given) receives the indices of those kept. Groups are Open.
ErrorPoints referenceAt(const scene::RayTracer& tracer, const lattice::ProbeField& field, const std::vector<glm::dvec3>& points,
                        const glm::dvec3& normal, std::uint64_t samples, std::uint64_t seed, std::vector<std::size_t>* kept = nullptr);

/// The estimate's floor for `points`: 10% of their mean reference irradiance [W/m²].
double errorFloor(const ErrorPoints& points);
/// Each point's relative error (relativeError below) of `field` sampled with `options`,
/// floored at `floor` (errorFloor of the points the estimate is about).
std::vector<double> pointErrors(const lattice::ProbeField& field, const ErrorPoints& points, const SampleOptions& options, double floor);

/// Relative irradiance error of `field` sampled at the points, against the reference,
/// floored at 10% of all the points' mean irradiance; over all points and per group.
struct GroupError {
    ErrorGroup group = ErrorGroup::Open;
    std::size_t points = 0;
    double mean = 0.0, p95 = 0.0;
};
struct ErrorEstimate {
    double mean = 0.0, p95 = 0.0, referenceNoise = 0.0;
    std::vector<GroupError> groups; ///< the groups that have points, worst mean first
};
ErrorEstimate estimateError(const lattice::ProbeField& field, const ErrorPoints& points, const SampleOptions& options);

/// The estimate's measure for one value: the RGB distance of `value` from `reference` over √3,
/// relative to the reference's mean RGB floored at `floor` [W/m²] (estimateError uses 10% of
/// the points' mean irradiance; the refinement of nimbus/bake/refine.h the same of its cells).
double relativeError(const glm::dvec3& value, const glm::dvec3& reference, double floor);
/// A capture's irradiance along ±X, ±Y, ±Z with its runtime lights' direct light (`truth`),
/// and what `field` interpolates there with `options` (`interpolated`): how the bake measures
/// its own field against captures between probes (refine.h, Note [Gradient keep]).
struct AxisIrradiance {
    std::array<glm::dvec3, 6> truth, interpolated;
};
AxisIrradiance axisIrradiance(const lattice::ProbeField& field, const ProbeCapture& capture, const SampleOptions& options);
/// relativeError averaged over the six axes.
double axisError(const AxisIrradiance& e, double floor);
/// The floor of axisError for a set of captures, as errorFloor is for points: 10% of the mean
/// irradiance of `irradiance[i].truth` over the captures that are valid (kProbeValid).
double axisErrorFloor(const std::vector<ProbeCapture>& captures, const std::vector<AxisIrradiance>& irradiance);

/// A reference's relative noise on the same measure: its standard error (RGB) over √3,
/// relative to its mean RGB floored at `floor` (what kReferenceNoiseTarget is compared with).
double referenceNoise(const glm::dvec3& standardError, const glm::dvec3& reference, double floor);

} // namespace nimbus::bake
