// Stage: the bake's error against the reference (nimbus/bake/error_estimate.h).
#include <nimbus/bake/error_estimate.h>

#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/sh/projection.h>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace nimbus::bake {

ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed) {
    ErrorPoints out;
    SplitMix64 rng(streamSeed(seed, 0xe77e));
    cubemap::CaptureOptions test;
    test.resolution = 4;
    const glm::dvec3 lo = field.layout.origin, hi = field.layout.position(field.layout.dims - glm::ivec3(1));
    for (int attempt = 0; attempt < 50 * count && int(out.points.size()) < count; ++attempt) {
        const glm::dvec3 x(lo.x + rng.uniform() * (hi.x - lo.x), lo.y + rng.uniform() * (hi.y - lo.y), lo.z + rng.uniform() * (hi.z - lo.z));
        const glm::dvec3 nrm = uniformSphereDirection(rng);
        const glm::ivec3 cell = glm::clamp(glm::ivec3(glm::floor((x - lo) / field.layout.spacing + 0.5)), glm::ivec3(0),
                                           field.layout.dims - glm::ivec3(1));
        if (field.probeIndex(cell) < 0) continue; // outside the allocated (sparse) lattice
        if (cubemap::renderCubeMap(tracer, x, test).backFaceFraction() > 0.0) continue; // inside or touching geometry
        out.points.push_back(x);
        out.normals.push_back(nrm);
    }
    out.reference.resize(out.points.size());
    out.referenceError.resize(out.points.size());
    reference::ReferenceOptions ro;
    ro.samples = samples;
    ro.seed = seed;
    tbb::parallel_for(std::size_t(0), out.points.size(), [&](std::size_t k) {
        const reference::IrradianceEstimate ref = reference::irradiance(tracer, out.points[k], out.normals[k], ro);
        out.reference[k] = ref.mean;
        out.referenceError[k] = ref.standardError;
    });
    return out;
}

ErrorEstimate estimateError(const lattice::ProbeField& field, const ErrorPoints& pts, const SampleOptions& options) {
    ErrorEstimate est;
    if (pts.points.empty()) return est;
    // Relative to the reference, floored at 10% of the points' mean irradiance: in shadow or
    // facing away from the light E is near zero, where a ratio means nothing.
    double meanE = 0.0;
    for (const auto& e : pts.reference) meanE += (e.x + e.y + e.z) / 3.0 / double(pts.reference.size());
    std::vector<double> rel(pts.points.size());
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        const glm::dvec3& r = pts.reference[k];
        const double denom = std::max({(r.x + r.y + r.z) / 3.0, 0.1 * meanE, 1e-12});
        rel[k] = glm::length(sampleIrradiance(field, pts.points[k], pts.normals[k], options) - r) / std::sqrt(3.0) / denom;
        est.mean += rel[k] / double(rel.size());
        est.referenceNoise += glm::length(pts.referenceError[k]) / std::sqrt(3.0) / denom / double(rel.size());
    }
    std::sort(rel.begin(), rel.end());
    est.p95 = rel[std::min(rel.size() - 1, std::size_t(std::ceil(0.95 * double(rel.size()))) - 1)];
    return est;
}

} // namespace nimbus::bake
