// Stage: the bake's error against the reference, where receivers are (nimbus/bake/error_estimate.h).
#include <nimbus/bake/error_estimate.h>

#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/projection.h>

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace nimbus::bake {

const char* errorGroupName(ErrorGroup g) {
    constexpr const char* kNames[kErrorGroups] = {"open", "near surface", "doorway", "under light"};
    return kNames[int(g)];
}

namespace {

// The lattice's cells, not its probe centres: receivers between the floor and the first layer
// of probes (half a cell up) are where the sampler clamps, and they count.
glm::dvec3 cellsLo(const lattice::ProbeField& f) { return f.layout.origin - 0.5 * f.layout.spacing; }
glm::dvec3 cellsHi(const lattice::ProbeField& f) { return f.layout.position(f.layout.dims - glm::ivec3(1)) + 0.5 * f.layout.spacing; }

// Free space inside the allocated lattice's cells, at least `clearance` [m] from every surface
// along the 96 directions of a 6×4² capture.
bool freeInLattice(const scene::RayTracer& tracer, const lattice::ProbeField& field, const glm::dvec3& x, double clearance = 0.0) {
    if (!std::isfinite(x.x) || !std::isfinite(x.y) || !std::isfinite(x.z)) return false;
    if (glm::any(glm::lessThan(x, cellsLo(field))) || glm::any(glm::greaterThan(x, cellsHi(field)))) return false;
    const glm::ivec3 cell = glm::clamp(glm::ivec3(glm::floor((x - field.layout.origin) / field.layout.spacing + 0.5)), glm::ivec3(0),
                                       field.layout.dims - glm::ivec3(1));
    if (field.probeIndex(cell) < 0) return false; // outside the allocated (sparse) lattice
    cubemap::CaptureOptions test;
    test.resolution = 4;
    const cubemap::Capture c = cubemap::renderCubeMap(tracer, x, test);
    if (c.backFaceFraction() != 0.0) return false; // inside or touching geometry
    return std::all_of(c.distance.begin(), c.distance.end(), [&](float d) { return double(d) >= clearance; });
}

// The reference irradiance at every point of `out`: `samples` paths each, then more where the
// estimate is noisier than kReferenceNoiseTarget of the point's floored irradiance (the
// denominator of relativeError), doubling up to kReferenceSampleGrowth × samples. Each round
// is an independent estimate (its own seed) merged by sample count, and depends only on the
// point, so the result does not depend on the thread count.
void addReference(const scene::RayTracer& tracer, std::uint64_t samples, std::uint64_t seed, ErrorPoints& out, Distribution* d,
                  StageStore* stages = nullptr) {
    const std::size_t count = out.points.size();
    out.reference.resize(count);
    out.referenceError.resize(count);
    std::vector<std::uint64_t> taken(count, samples);
    auto estimate = [&](std::size_t k, std::uint64_t n, std::uint64_t round) {
        reference::ReferenceOptions ro;
        ro.samples = n;
        ro.seed = round == 0 ? seed : streamSeed(streamSeed(seed, k), round);
        ro.media = false; // the probes do not model fog (Scene::media): measure what they do model
        return reference::irradiance(tracer, out.points[k], out.normals[k], ro);
    };
    // Each round's points shared among the bake's ranks (nimbus/bake/distribution.h).
    const int ranks = d ? d->size() : 1;
    const auto pack = [&](std::size_t k, ByteWriter& w) {
        w.put(out.reference[k]);
        w.put(out.referenceError[k]);
    };
    const auto unpack = [&](std::size_t k, ByteReader& r) {
        out.reference[k] = r.get<glm::dvec3>();
        out.referenceError[k] = r.get<glm::dvec3>();
    };
    distribute(d, "reference", shareByCost(std::vector<double>(count, 1.0), ranks), [&](std::size_t k) {
        const reference::IrradianceEstimate ref = estimate(k, samples, 0);
        out.reference[k] = ref.mean;
        out.referenceError[k] = ref.standardError;
    }, pack, unpack, stages);
    const double floor = errorFloor(out); // from the first round: the same for every point
    auto noise = [&](std::size_t k) { return referenceNoise(out.referenceError[k], out.reference[k], floor); };
    std::vector<double> noisy(count);
    for (std::size_t k = 0; k < count; ++k) noisy[k] = noise(k) > kReferenceNoiseTarget ? 1.0 : 0.0;
    distribute(d, "reference, noisy points", shareByCost(noisy, ranks), [&](std::size_t k) {
        for (std::uint64_t round = 1; noise(k) > kReferenceNoiseTarget && taken[k] * 2 <= samples * kReferenceSampleGrowth; ++round) {
            const std::uint64_t n = taken[k];
            const reference::IrradianceEstimate more = estimate(k, n, round);
            // Two estimates of n paths each: their mean, and the standard error of a mean of 2n.
            out.reference[k] = 0.5 * (out.reference[k] + more.mean);
            out.referenceError[k] = 0.5 * glm::sqrt(out.referenceError[k] * out.referenceError[k] + more.standardError * more.standardError);
            taken[k] = 2 * n;
        }
    }, pack, unpack, stages);
}

// Draws candidate points of each group; `accept` decides free space and the lattice.
class Candidates {
public:
    Candidates(const scene::RayTracer& tracer, const lattice::ProbeField& field, SplitMix64& rng)
        : mTracer(tracer), mField(field), mRng(rng), mLo(cellsLo(field)), mHi(cellsHi(field)) {
        // Triangles by area, for the near-surface group.
        double total = 0.0;
        for (std::size_t m = 0; m < tracer.scene().meshes.size(); ++m) {
            const scene::Mesh& mesh = tracer.scene().meshes[m];
            for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
                const glm::uvec3 i = mesh.triangles[t];
                const glm::dvec3 a(mesh.positions[i.x]), b(mesh.positions[i.y]), c(mesh.positions[i.z]);
                total += 0.5 * glm::length(glm::cross(b - a, c - a));
                mAreaCdf.push_back(total);
                mTriangles.emplace_back(m, t);
            }
        }
        for (const scene::Light& l : tracer.scene().lights)
            if (l.type != scene::LightType::Directional) mLights.push_back(&l);
    }

    bool hasSurfaces() const { return !mTriangles.empty() && mAreaCdf.back() > 0.0; }
    bool hasLights() const { return !mLights.empty(); }

    glm::dvec3 open() { return {lerp(mLo.x, mHi.x), lerp(mLo.y, mHi.y), lerp(mLo.z, mHi.z)}; }

    glm::dvec3 nearSurface() {
        const double u = mRng.uniform() * mAreaCdf.back();
        const std::size_t k = std::size_t(std::upper_bound(mAreaCdf.begin(), mAreaCdf.end(), u) - mAreaCdf.begin());
        const auto [m, t] = mTriangles[std::min(k, mTriangles.size() - 1)];
        const scene::Mesh& mesh = mTracer.scene().meshes[m];
        const glm::uvec3 i = mesh.triangles[t];
        const glm::dvec3 a(mesh.positions[i.x]), b(mesh.positions[i.y]), c(mesh.positions[i.z]);
        double s = mRng.uniform(), r = mRng.uniform();
        if (s + r > 1.0) s = 1.0 - s, r = 1.0 - r;
        const glm::dvec3 n = glm::normalize(glm::cross(b - a, c - a));
        const double side = mRng.uniform() < 0.5 ? -1.0 : 1.0;
        return a + s * (b - a) + r * (c - a) + side * (0.02 + 0.28 * mRng.uniform()) * n;
    }

    glm::dvec3 doorway() {
        // Rejection from open points: narrow across one horizontal axis, long along the other.
        const glm::dvec3 p = open();
        const double wx = mTracer.freeDistance(p, {1, 0, 0}) + mTracer.freeDistance(p, {-1, 0, 0});
        const double wz = mTracer.freeDistance(p, {0, 0, 1}) + mTracer.freeDistance(p, {0, 0, -1});
        const bool narrow = (wx < 1.3 && wz > 2.5) || (wz < 1.3 && wx > 2.5);
        return narrow && std::min(wx, wz) > 0.4 ? p : glm::dvec3(std::nan(""));
    }

    glm::dvec3 underLight() {
        const scene::Light& l = *mLights[std::min(std::size_t(mRng.uniform() * double(mLights.size())), mLights.size() - 1)];
        const double d = 0.1 + 1.4 * mRng.uniform();
        glm::dvec3 dir = uniformSphereDirection(mRng);
        switch (l.type) {
        case scene::LightType::Point: return l.position + d * dir;
        case scene::LightType::Spot:
            if (glm::dot(dir, l.direction) < 0.0) dir = -dir;
            return l.position + d * dir;
        case scene::LightType::Sphere: return l.center + (l.radius + d) * dir;
        case scene::LightType::Rect: {
            const glm::dvec3 n = glm::normalize(glm::cross(l.edgeU, l.edgeV));
            if (glm::dot(dir, n) < 0.0) dir = -dir;
            return l.corner + mRng.uniform() * l.edgeU + mRng.uniform() * l.edgeV + d * dir;
        }
        case scene::LightType::Directional: break;
        }
        return glm::dvec3(std::nan(""));
    }

    bool accept(const glm::dvec3& x) const { return freeInLattice(mTracer, mField, x, kErrorPointClearance); }

private:
    double lerp(double a, double b) { return a + mRng.uniform() * (b - a); }

    const scene::RayTracer& mTracer;
    const lattice::ProbeField& mField;
    SplitMix64& mRng;
    glm::dvec3 mLo, mHi;
    std::vector<double> mAreaCdf;
    std::vector<std::pair<std::size_t, std::size_t>> mTriangles;
    std::vector<const scene::Light*> mLights;
};

} // namespace

ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed, Distribution* distribution, StageStore* stages) {
    ErrorPoints out;
    SplitMix64 rng(streamSeed(seed, 0xe77e));
    Candidates draw(tracer, field, rng);
    std::vector<ErrorGroup> active = {ErrorGroup::Open};
    if (draw.hasSurfaces()) active.push_back(ErrorGroup::NearSurface);
    active.push_back(ErrorGroup::Doorway);
    if (draw.hasLights()) active.push_back(ErrorGroup::UnderLight);
    // Round robin over the groups; a group that finds no point in its tries (a scene without
    // doorways) leaves its turns to the others. Doorways are rare in a level's box (a few m³ of
    // ten thousand) and their four-ray test is cheap, so they get a hundred times the tries.
    constexpr int kTriesPerPoint = 200, kDoorwayTries = 20000;
    for (std::size_t turn = 0; int(out.points.size()) < count && !active.empty(); ++turn) {
        const std::size_t slot = turn % active.size();
        const ErrorGroup g = active[slot];
        bool found = false;
        const int tries = g == ErrorGroup::Doorway ? kDoorwayTries : kTriesPerPoint;
        for (int attempt = 0; attempt < tries && !found; ++attempt) {
            const glm::dvec3 x = g == ErrorGroup::Open          ? draw.open()
                                 : g == ErrorGroup::NearSurface ? draw.nearSurface()
                                 : g == ErrorGroup::Doorway     ? draw.doorway()
                                                                : draw.underLight();
            const glm::dvec3 nrm = uniformSphereDirection(rng);
            if (!draw.accept(x)) continue;
            out.points.push_back(x);
            out.normals.push_back(nrm);
            out.groups.push_back(g);
            found = true;
        }
        if (!found) active.erase(active.begin() + std::ptrdiff_t(slot));
    }
    addReference(tracer, samples, seed, out, distribution, stages);
    return out;
}

ErrorPoints referenceAt(const scene::RayTracer& tracer, const lattice::ProbeField& field, const std::vector<glm::dvec3>& points,
                        const glm::dvec3& normal, std::uint64_t samples, std::uint64_t seed, std::vector<std::size_t>* kept) {
    std::vector<char> free(points.size());
    tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t k) { free[k] = freeInLattice(tracer, field, points[k]); });
    ErrorPoints out;
    if (kept) kept->clear();
    for (std::size_t k = 0; k < points.size(); ++k) {
        if (!free[k]) continue;
        out.points.push_back(points[k]);
        out.normals.push_back(normal);
        out.groups.push_back(ErrorGroup::Open);
        if (kept) kept->push_back(k);
    }
    addReference(tracer, samples, seed, out, nullptr);
    return out;
}

namespace {
double percentile95(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, std::size_t(std::ceil(0.95 * double(v.size()))) - 1)];
}
} // namespace

double relativeError(const glm::dvec3& value, const glm::dvec3& reference, double floor) {
    return referenceNoise(value - reference, reference, floor);
}

AxisIrradiance axisIrradiance(const lattice::ProbeField& field, const ProbeCapture& c, const SampleOptions& options) {
    static constexpr std::array<glm::dvec3, 6> kAxes = {glm::dvec3(1, 0, 0), glm::dvec3(-1, 0, 0), glm::dvec3(0, 1, 0),
                                                        glm::dvec3(0, -1, 0), glm::dvec3(0, 0, 1), glm::dvec3(0, 0, -1)};
    AxisIrradiance out;
    sh::RadianceSH s(field.order);
    for (std::size_t k = 0; k < s.size(); ++k) s[k] = c.sh[k];
    for (std::size_t a = 0; a < 6; ++a) {
        glm::dvec3 e = sh::irradiance(s, kAxes[a]);
        for (std::size_t l = 0; l < field.runtimeLights.size(); ++l)
            e += double(c.visibility[l]) * glm::dvec3(lattice::directIrradiance(field.runtimeLights[l], glm::vec3(c.position), glm::vec3(kAxes[a])));
        out.truth[a] = e;
        out.interpolated[a] = sampleIrradiance(field, c.position, kAxes[a], options);
    }
    return out;
}

double axisError(const AxisIrradiance& e, double floor) {
    double sum = 0.0;
    for (std::size_t a = 0; a < 6; ++a) sum += relativeError(e.interpolated[a], e.truth[a], floor);
    return sum / 6.0;
}

double axisErrorFloor(const std::vector<ProbeCapture>& captures, const std::vector<AxisIrradiance>& irradiance) {
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < captures.size(); ++i)
        if (captures[i].flags & lattice::kProbeValid)
            for (const glm::dvec3& e : irradiance[i].truth) sum += (e.x + e.y + e.z) / 3.0, ++count;
    return count > 0 ? 0.1 * sum / double(count) : 0.0;
}

double referenceNoise(const glm::dvec3& standardError, const glm::dvec3& reference, double floor) {
    return glm::length(standardError) / std::sqrt(3.0) / std::max({(reference.x + reference.y + reference.z) / 3.0, floor, 1e-12});
}

double errorFloor(const ErrorPoints& pts) {
    // In shadow or facing away from the light E is near zero, where a ratio means nothing.
    double meanE = 0.0;
    for (const auto& e : pts.reference) meanE += (e.x + e.y + e.z) / 3.0 / double(pts.reference.size());
    return 0.1 * meanE;
}

std::vector<double> pointErrors(const lattice::ProbeField& field, const ErrorPoints& pts, const SampleOptions& options, double floor) {
    std::vector<double> rel(pts.points.size());
    for (std::size_t k = 0; k < pts.points.size(); ++k)
        rel[k] = relativeError(sampleIrradiance(field, pts.points[k], pts.normals[k], options), pts.reference[k], floor);
    return rel;
}

ErrorEstimate estimateError(const lattice::ProbeField& field, const ErrorPoints& pts, const SampleOptions& options) {
    ErrorEstimate est;
    if (pts.points.empty()) return est;
    const double floor = errorFloor(pts);
    const std::vector<double> rel = pointErrors(field, pts, options, floor);
    std::array<std::vector<double>, kErrorGroups> byGroup;
    for (std::size_t k = 0; k < pts.points.size(); ++k) {
        est.mean += rel[k] / double(rel.size());
        est.referenceNoise += referenceNoise(pts.referenceError[k], pts.reference[k], floor) / double(rel.size());
        byGroup[std::size_t(k < pts.groups.size() ? int(pts.groups[k]) : 0)].push_back(rel[k]);
    }
    est.p95 = percentile95(rel);
    for (int g = 0; g < kErrorGroups; ++g) {
        const auto& v = byGroup[std::size_t(g)];
        if (v.empty()) continue;
        GroupError ge{ErrorGroup(g), v.size(), 0.0, percentile95(v)};
        for (double x : v) ge.mean += x / double(v.size());
        est.groups.push_back(ge);
    }
    std::stable_sort(est.groups.begin(), est.groups.end(), [](const GroupError& a, const GroupError& b) { return a.mean > b.mean; });
    return est;
}

} // namespace nimbus::bake
