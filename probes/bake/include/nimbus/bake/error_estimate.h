// nimbus/bake/error_estimate.h — stage: the bake's error against the reference path tracer,
// at random points between the probes (what every bake reports next to its time).
//
// Thread-safety: reentrant; makeErrorPoints runs the reference on the caller's task arena.
#pragma once

#include <nimbus/bake/sample.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/scene/ray_tracer.h>

#include <cstdint>
#include <vector>

namespace nimbus::bake {

/// Random points between the probes (inside the allocated lattice, not in or touching
/// geometry), random normals, and the reference path tracer's irradiance there.
struct ErrorPoints {
    std::vector<glm::dvec3> points, normals, reference, referenceError;
};
/// `count` points drawn from `seed`, each with a `samples`-path reference.
ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed);

/// Relative irradiance error of `field` sampled at the points, against the reference,
/// floored at 10% of the points' mean irradiance.
struct ErrorEstimate {
    double mean = 0.0, p95 = 0.0, referenceNoise = 0.0;
};
ErrorEstimate estimateError(const lattice::ProbeField& field, const ErrorPoints& points, const SampleOptions& options);

} // namespace nimbus::bake
