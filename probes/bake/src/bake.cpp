// The probe bake: lattice selection, capture passes, validity, dilation, gradients, error
// estimate. See nimbus/bake/bake.h and docs/bake.md.
#include <nimbus/bake/bake.h>

#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>

namespace nimbus::bake {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kPi = std::numbers::pi;

double seconds(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

std::uint64_t peakResidentBytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::uint64_t(std::stoull(line.substr(6))) * 1024;
    return 0;
}

scene::Bounds bakeDomain(const scene::Scene& s) {
    scene::Bounds b;
    if (!s.probeVolumes.empty()) {
        for (const auto& v : s.probeVolumes) {
            b.extend(v.lo);
            b.extend(v.hi);
        }
        return b;
    }
    for (const auto& m : s.meshes)
        for (const auto& p : m.positions) b.extend(glm::dvec3(p));
    if (b.empty()) throw InvalidArgument(s.path.string() + ": nothing to bake: expected meshes or probe_volumes");
    return b;
}

bool overlapsVolume(const scene::Scene& s, const glm::dvec3& lo, const glm::dvec3& hi) {
    for (const auto& v : s.probeVolumes)
        if (lo.x <= v.hi.x && hi.x >= v.lo.x && lo.y <= v.hi.y && hi.y >= v.lo.y && lo.z <= v.hi.z && hi.z >= v.lo.z) return true;
    return false;
}

// Irradiance at 6 axis normals from an SH (the residual's measure of a probe).
void axisIrradiance(int order, const std::vector<glm::dvec3>& sh, std::size_t probe, double out[18]) {
    static const glm::dvec3 axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    const std::size_t n = std::size_t(order * order);
    thread_local std::vector<double> y;
    y.resize(n);
    for (int a = 0; a < 6; ++a) {
        sh::evalBasis(order, axes[a], y);
        glm::dvec3 e(0.0);
        for (std::size_t i = 0; i < n; ++i) e += sh::clampedCosineCoefficient(sh::bandOf(int(i))) * y[i] * sh[probe * n + i];
        for (int c = 0; c < 3; ++c) out[3 * a + c] = e[c];
    }
}

// Dilation: an invalid probe takes the mean of its valid (or already filled) 6-neighbours;
// rounds repeat until nothing changes. Each round reads the previous round's state, so the
// order of probes does not matter. Returns the number of probes filled.
std::size_t dilate(lattice::ProbeField& field, const std::vector<std::size_t>& probes) {
    const std::size_t n3 = std::size_t(field.coefficientCount()) * 3;
    std::size_t filled = 0;
    for (std::size_t i : probes) field.flags[i] &= std::uint8_t(~lattice::kProbeFilled);
    for (int round = 0; round < 4 * std::max({field.layout.dims.x, field.layout.dims.y, field.layout.dims.z}); ++round) {
        std::vector<std::pair<std::size_t, std::vector<float>>> fills;
        for (std::size_t i : probes) {
            if (field.flags[i] & (lattice::kProbeValid | lattice::kProbeFilled)) continue;
            const glm::ivec3 p = field.probeCoord(i);
            std::vector<float> sum(n3, 0.0f);
            int count = 0;
            for (const glm::ivec3 d : {glm::ivec3(1, 0, 0), glm::ivec3(-1, 0, 0), glm::ivec3(0, 1, 0), glm::ivec3(0, -1, 0),
                                       glm::ivec3(0, 0, 1), glm::ivec3(0, 0, -1)}) {
                const std::int64_t j = field.probeIndex(p + d);
                if (j < 0 || !(field.flags[std::size_t(j)] & (lattice::kProbeValid | lattice::kProbeFilled))) continue;
                for (std::size_t k = 0; k < n3; ++k) sum[k] += field.shOf(std::size_t(j))[k];
                ++count;
            }
            if (count == 0) continue;
            for (float& v : sum) v /= float(count);
            fills.emplace_back(i, std::move(sum));
        }
        if (fills.empty()) break;
        for (auto& [i, v] : fills) {
            std::copy(v.begin(), v.end(), field.shOf(i));
            field.flags[i] |= lattice::kProbeFilled;
            ++filled;
        }
    }
    return filled;
}

} // namespace

ErrorPoints makeErrorPoints(const scene::RayTracer& tracer, const lattice::ProbeField& field, int count, std::uint64_t samples,
                            std::uint64_t seed) {
    ErrorPoints out;
    SplitMix64 rng(streamSeed(seed, 0xe77e));
    cubemap::CaptureOptions test;
    test.resolution = 4;
    const glm::dvec3 lo = field.layout.origin, hi = field.layout.position(field.layout.dims - glm::ivec3(1));
    for (int attempt = 0; attempt < 50 * count && int(out.points.size()) < count; ++attempt) {
        const glm::dvec3 x(lo.x + rng.uniform() * (hi.x - lo.x), lo.y + rng.uniform() * (hi.y - lo.y), lo.z + rng.uniform() * (hi.z - lo.z));
        const glm::dvec3 nrm = sh::uniformSphereDirection(rng);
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

BakeOptions BakeOptions::resolved(const scene::Bounds& domain) const {
    BakeOptions o = *this;
    const int q = quality == Quality::Draft ? 0 : quality == Quality::Default ? 1 : 2;
    const glm::dvec3 extent = domain.hi - domain.lo;
    const double longest = std::max({extent.x, extent.y, extent.z, 1e-3});
    if (o.spacing <= 0.0) o.spacing = longest / (q == 0 ? 6.0 : q == 1 ? 12.0 : 24.0);
    if (o.cubeRes <= 0) o.cubeRes = q == 0 ? 8 : q == 1 ? 16 : 32;
    if (o.bounces < 0) o.bounces = q == 0 ? 4 : q == 1 ? 8 : 16;
    if (o.tolerance < 0.0) o.tolerance = q == 0 ? 0.02 : q == 1 ? 0.01 : 0.005;
    if (o.sparseDistance <= 0.0) o.sparseDistance = 1.5 * o.spacing;
    if (!(o.spacing > 0.0) || !std::isfinite(o.spacing)) throw InvalidArgument("--spacing: expected a finite number > 0");
    sh::requireOrder(o.order, 8, "--order");
    if (o.cubeRes < 2 || o.cubeRes > 256) throw InvalidArgument("--cube-res: expected 2 to 256, got " + std::to_string(o.cubeRes));
    if (o.supersample < 1 || o.supersample > 8) throw InvalidArgument("--supersample: expected 1 to 8, got " + std::to_string(o.supersample));
    if (o.bounces > 1000) throw InvalidArgument("--bounces: expected 0 to 1000, got " + std::to_string(o.bounces));
    if (!(o.tolerance >= 0.0)) throw InvalidArgument("--tolerance: expected a number >= 0");
    return o;
}

std::uint64_t estimateMemory(std::size_t probes, const BakeOptions& o, std::size_t triangles, int threads) {
    const std::uint64_t n = std::uint64_t(o.order) * std::uint64_t(o.order);
    // Bake state: delta, current and previous non-delta SH in double (3 × n² × 24 B), the
    // field itself (n² × 12 B SH, 36 B per coefficient of gradients, 192 B of distances,
    // offsets and flags), one working copy for interpolation.
    const std::uint64_t perProbe = 3 * n * 24 + n * 12 * 2 + (o.gradients != GradientKind::None ? n * 36 : 0) + 192 + 16;
    // Per thread: one capture (rays, records, planar RGB, distances: ~80 B per ray).
    const std::uint64_t rays = 6ull * std::uint64_t(o.cubeRes) * std::uint64_t(o.cubeRes) * std::uint64_t(o.supersample * o.supersample);
    const std::uint64_t perThread = rays * 80;
    // Embree BVH and the scene's vertex data: ~150 B per triangle.
    return std::uint64_t(probes) * perProbe + std::uint64_t(std::max(1, threads)) * perThread + std::uint64_t(triangles) * 150;
}

lattice::ProbeField bake(const scene::RayTracer& tracer, const BakeOptions& options, BakeReport& report, const Progress& progress) {
    const auto start = Clock::now();
    const scene::Scene& sc = tracer.scene();
    const scene::Bounds domain = bakeDomain(sc);
    const BakeOptions o = options.resolved(domain);
    report = BakeReport{};
    report.options = o;

    // ---- Lattice: dims cover the domain, centred on it.
    lattice::ProbeField field;
    field.order = o.order;
    field.hasGradients = o.gradients != GradientKind::None;
    field.hasDistances = true;
    const glm::dvec3 extent = domain.hi - domain.lo;
    std::uint64_t total = 1;
    // Probes at cell centres of a grid of `spacing` cells covering the domain: every probe
    // lies inside the domain, at least half a cell from its faces (where walls usually are).
    for (int a = 0; a < 3; ++a) {
        field.layout.dims[a] = std::max(1, int(std::ceil(extent[a] / o.spacing - 1e-9)));
        total *= std::uint64_t(field.layout.dims[a]);
    }
    if (total > (1ull << 26))
        throw InvalidArgument("--spacing: " + std::to_string(o.spacing) + " m gives " + std::to_string(total) +
                              " probes; expected at most 67,108,864 (use a larger spacing or --sparse)");
    field.layout.spacing = o.spacing;
    field.layout.origin = 0.5 * (domain.lo + domain.hi) - 0.5 * o.spacing * glm::dvec3(field.layout.dims - glm::ivec3(1));
    report.latticeProbes = std::size_t(total);

    // ---- Bricks: every brick, or (sparse) only those a dynamic object can reach.
    const glm::ivec3 bd = field.layout.brickDims();
    std::vector<glm::ivec3> candidates;
    for (int z = 0; z < bd.z; ++z)
        for (int y = 0; y < bd.y; ++y)
            for (int x = 0; x < bd.x; ++x) candidates.emplace_back(x, y, z);
    std::vector<glm::ivec3> kept;
    if (!o.sparse) {
        kept = candidates;
    } else {
        std::vector<std::uint8_t> keep(candidates.size(), 0);
        cubemap::CaptureOptions probeCo;
        probeCo.resolution = 4;
        tbb::parallel_for(std::size_t(0), candidates.size(), [&](std::size_t b) {
            const glm::ivec3 lo = candidates[b] * lattice::kBrickSize;
            const glm::ivec3 hi = glm::min(lo + glm::ivec3(lattice::kBrickSize - 1), field.layout.dims - glm::ivec3(1));
            const bool inVolume = !sc.probeVolumes.empty() && overlapsVolume(sc, field.layout.position(lo), field.layout.position(hi));
            bool near = false, allInside = true;
            for (int z = lo.z; z <= hi.z; ++z)
                for (int y = lo.y; y <= hi.y; ++y)
                    for (int x = lo.x; x <= hi.x; ++x) {
                        const cubemap::Capture c = cubemap::renderCubeMap(tracer, field.layout.position({x, y, z}), probeCo);
                        const double dmin = double(*std::min_element(c.distance.begin(), c.distance.end()));
                        const double back = c.backFaceFraction();
                        if (back < 0.99) allInside = false;
                        if (dmin <= o.sparseDistance && back < 0.99) near = true;
                    }
            keep[b] = (inVolume || near) && !allInside;
        });
        for (std::size_t b = 0; b < candidates.size(); ++b)
            if (keep[b]) kept.push_back(candidates[b]);
    }
    // Probes that are real lattice points, per kept brick.
    auto countProbes = [&](const std::vector<glm::ivec3>& bricks) {
        std::size_t n = 0;
        for (const auto& b : bricks) {
            const glm::ivec3 lo = b * lattice::kBrickSize;
            const glm::ivec3 hi = glm::min(lo + glm::ivec3(lattice::kBrickSize), field.layout.dims);
            n += std::size_t(hi.x - lo.x) * std::size_t(hi.y - lo.y) * std::size_t(hi.z - lo.z);
        }
        return n;
    };
    report.probes = countProbes(kept);
    report.skippedProbes = report.latticeProbes - report.probes;

    const int threads = tbb::this_task_arena::max_concurrency();
    report.memoryEstimate = estimateMemory(report.probes, o, sc.triangleCount(), threads);
    report.memorySaved = estimateMemory(report.latticeProbes, o, 0, 0) - estimateMemory(report.probes, o, 0, 0);
    if (o.maxMemory > 0 && report.memoryEstimate > o.maxMemory)
        throw Error("the bake needs about " + std::to_string(report.memoryEstimate / (1024 * 1024)) + " MiB (" +
                    std::to_string(report.probes) + " probes), above --max-memory " + std::to_string(o.maxMemory / (1024 * 1024)) +
                    " MiB: use a larger --spacing, --sparse or a lower --order");
    field.allocate(kept);

    // The probes to capture: data slots that are real lattice points, in slot order.
    std::vector<std::size_t> probes;
    for (std::size_t i = 0; i < field.probeCapacity(); ++i)
        if (field.inLattice(i)) probes.push_back(i);
    const std::size_t n = std::size_t(field.coefficientCount());
    const std::size_t cap = field.probeCapacity();
    // Per probe: the closed-form delta lights, and the captured radiance — in full (`current`)
    // and without the area lights seen directly (`gatherable`, what surfaces gather).
    std::vector<glm::dvec3> deltaSH(cap * n, glm::dvec3(0.0)), current(cap * n, glm::dvec3(0.0)), previous(cap * n, glm::dvec3(0.0)),
        gatherable(cap * n, glm::dvec3(0.0));
    const sh::CubeProjection table(o.order, o.cubeRes);

    // The previous pass's non-delta probes, as a field the sampler reads (float, no gradients).
    lattice::ProbeField gather = field;
    gather.hasGradients = false;
    gather.gradients.clear();

    auto captureOptions = [&](std::size_t probe, bool normals) {
        cubemap::CaptureOptions co;
        co.resolution = o.cubeRes;
        co.supersample = o.supersample;
        co.seed = streamSeed(o.seed, probe);
        co.recordNormals = normals;
        co.separateAreaLights = true;
        return co;
    };
    // Exitant radiance of a surface in passes ≥ 1: Le + albedo/π · (E_lights + E_probes), the
    // lights by next-event estimation at the hit (delta lights exactly; sphere and rect lights
    // with kAreaSamples shadow rays, seeded by the hit position so that the result does not
    // depend on which thread shades it), everything else from the previous pass's probes with
    // the directly seen area lights removed (so no light is counted twice).
    constexpr int kAreaSamples = 4;
    const cubemap::SurfaceRadiance bounce = [&](const scene::Hit& h, const glm::dvec3&) {
        std::uint64_t key = 0;
        for (int a = 0; a < 3; ++a) key = key * 0x100000001b3ull ^ std::uint64_t(std::bit_cast<std::uint64_t>(h.position[a]));
        SplitMix64 rng(streamSeed(o.seed, key));
        const glm::dvec3 e = cubemap::lightIrradiance(tracer, h.position, h.shadingNormal, h.geometricNormal, rng, kAreaSamples) +
                             sampleIrradiance(gather, h.position, h.shadingNormal, SampleOptions{false, true});
        return sc.materials[h.material].emission + tracer.albedo(h) / kPi * e;
    };
    const double maxDistance = 2.0 * o.spacing;
    // Per texel of the capture: its distance bin and solid angle (the same for every probe).
    std::vector<int> texelBin;
    std::vector<double> texelSolidAngle;
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < o.cubeRes; ++j)
            for (int ii = 0; ii < o.cubeRes; ++ii) {
                texelBin.push_back(lattice::distanceBin(sh::cubeTexelDirection(sh::CubeFace(f), ii, j, o.cubeRes)));
                texelSolidAngle.push_back(sh::cubeTexelSolidAngle(ii, j, o.cubeRes));
            }

    auto probePosition = [&](std::size_t i) {
        return field.layout.position(field.probeCoord(i)) + glm::dvec3(glm::vec3(field.offsets[3 * i], field.offsets[3 * i + 1], field.offsets[3 * i + 2]));
    };

    // Runs `work(probe)` over all probes in chunks, reporting progress between chunks.
    auto forEachProbe = [&](int pass, double residual, const std::function<void(std::size_t)>& work) {
        const std::size_t chunk = std::max<std::size_t>(64, probes.size() / 100);
        for (std::size_t s = 0; s < probes.size(); s += chunk) {
            const std::size_t e = std::min(probes.size(), s + chunk);
            tbb::parallel_for(s, e, [&](std::size_t k) { work(probes[k]); });
            if (progress) progress(pass, e, probes.size(), residual);
        }
    };

    std::vector<std::uint64_t> rays(cap, 0);
    double residual = 1.0;
    for (int pass = 0; pass <= o.bounces; ++pass) {
        const auto passStart = Clock::now();
        std::fill(rays.begin(), rays.end(), 0);
        forEachProbe(pass, residual, [&](std::size_t i) {
            std::uint64_t r = 0;
            glm::dvec3 pos = probePosition(i);
            cubemap::Capture c = pass == 0 ? cubemap::renderCubeMap(tracer, pos, captureOptions(i, false))
                                           : cubemap::renderCubeMap(tracer, pos, bounce, captureOptions(i, false));
            r += c.rays;
            if (pass == 0) {
                std::uint8_t flag = lattice::kProbeValid;
                if (c.backFaceFraction() > o.backFaceThreshold) {
                    // Inside geometry: step along the freest direction (the longest front-face
                    // or missed ray) and capture again.
                    std::size_t best = 0;
                    double bestD = -1.0;
                    for (std::size_t t = 0; t < c.distance.size(); ++t)
                        if (!c.backFace[t] && double(c.distance[t]) > bestD) bestD = double(c.distance[t]), best = t;
                    flag = 0;
                    bool pushThrough = false;
                    if (bestD <= 0.0) {
                        // Entirely inside a solid: the nearest back face is the way out.
                        double nearest = std::numeric_limits<double>::infinity();
                        for (std::size_t t = 0; t < c.distance.size(); ++t)
                            if (double(c.distance[t]) < nearest) nearest = double(c.distance[t]), best = t;
                        if (nearest < 0.5 * o.spacing) {
                            bestD = nearest;
                            pushThrough = true;
                        }
                    }
                    if (bestD > 0.0) {
                        const int res = o.cubeRes;
                        const int face = int(best / std::size_t(res * res));
                        const int j = int((best / std::size_t(res)) % std::size_t(res)), ii = int(best % std::size_t(res));
                        const glm::dvec3 dir = sh::cubeTexelDirection(sh::CubeFace(face), ii, j, res);
                        const double step = pushThrough ? bestD + 0.05 * o.spacing
                                                        : std::min(0.45 * o.spacing, std::isinf(bestD) ? 0.45 * o.spacing : 0.5 * bestD);
                        const glm::dvec3 moved = pos + step * dir;
                        cubemap::Capture c2 = cubemap::renderCubeMap(tracer, moved, captureOptions(i, false));
                        r += c2.rays;
                        if (c2.backFaceFraction() <= o.backFaceThreshold) {
                            flag = lattice::kProbeValid | lattice::kProbeRelocated;
                            for (int a = 0; a < 3; ++a) field.offsets[3 * i + std::size_t(a)] = float(moved[a] - field.layout.position(field.probeCoord(i))[a]);
                            pos = moved;
                            c = std::move(c2);
                        }
                    }
                }
                field.flags[i] = flag;
                // Leak statistics: solid-angle weighted mean and mean square of the hit
                // distance (clamped to 2 × spacing) in each of the 24 direction bins.
                double w[lattice::kDistanceBins] = {}, m1[lattice::kDistanceBins] = {}, m2[lattice::kDistanceBins] = {};
                for (std::size_t t = 0; t < c.distance.size(); ++t) {
                    const int bin = texelBin[t];
                    const double om = texelSolidAngle[t];
                    const double d = std::min(double(c.distance[t]), maxDistance);
                    w[bin] += om;
                    m1[bin] += om * d;
                    m2[bin] += om * d * d;
                }
                for (int b = 0; b < lattice::kDistanceBins; ++b) {
                    field.distances[i * lattice::kDistanceBins * 2 + std::size_t(b) * 2] = float(m1[b] / w[b]);
                    field.distances[i * lattice::kDistanceBins * 2 + std::size_t(b) * 2 + 1] = float(m2[b] / w[b]);
                }
                const sh::RadianceSH d = cubemap::analyticLightsSH(tracer, pos, o.order);
                for (std::size_t k = 0; k < n; ++k) deltaSH[i * n + k] = d[k];
            }
            sh::RadianceSH s(o.order), lights(o.order);
            if (field.flags[i] & lattice::kProbeValid) {
                table.projectPlanar(c.red, c.green, c.blue, s);
                table.projectPlanar(c.lightRed, c.lightGreen, c.lightBlue, lights);
            }
            for (std::size_t k = 0; k < n; ++k) {
                current[i * n + k] = s[k];
                gatherable[i * n + k] = s[k] - lights[k];
            }
            rays[i] = r;
        });
        // Residual: relative change of the probes' irradiance along the six axes, in probe order.
        double num = 0.0, den = 0.0;
        for (std::size_t i : probes) {
            if (!(field.flags[i] & lattice::kProbeValid)) continue;
            std::vector<glm::dvec3> tot(n), prev(n);
            for (std::size_t k = 0; k < n; ++k) {
                tot[k] = current[i * n + k] + deltaSH[i * n + k];
                prev[k] = previous[i * n + k] + deltaSH[i * n + k];
            }
            double a[18], b[18];
            axisIrradiance(o.order, tot, 0, a);
            axisIrradiance(o.order, prev, 0, b);
            for (int k = 0; k < 18; ++k) {
                num += (a[k] - b[k]) * (a[k] - b[k]);
                den += a[k] * a[k];
            }
        }
        residual = pass == 0 ? 1.0 : (den > 0.0 ? std::sqrt(num / den) : 0.0);
        PassReport pr;
        pr.pass = pass;
        pr.seconds = seconds(passStart);
        for (std::size_t i : probes) pr.rays += rays[i];
        pr.residual = residual;
        report.passes.push_back(pr);
        report.rays += pr.rays;
        previous = current;
        if (pass == 0) gather.distances = field.distances;
        for (std::size_t i : probes) {
            gather.flags[i] = field.flags[i];
            for (int a = 0; a < 3; ++a) gather.offsets[3 * i + std::size_t(a)] = field.offsets[3 * i + std::size_t(a)];
            for (std::size_t k = 0; k < n; ++k)
                for (int ch = 0; ch < 3; ++ch) gather.shOf(i)[3 * k + std::size_t(ch)] = float(gatherable[i * n + k][ch]);
        }
        dilate(gather, probes); // so that surfaces next to invalid probes still gather light
        if (pass >= 1 && residual < o.tolerance) {
            report.converged = true;
            break;
        }
    }

    // ---- The output: total SH (non-delta + delta) of valid probes, then dilation.
    for (std::size_t i : probes) {
        if (!(field.flags[i] & lattice::kProbeValid)) continue;
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) field.shOf(i)[3 * k + std::size_t(ch)] = float(current[i * n + k][ch] + deltaSH[i * n + k][ch]);
    }
    for (std::size_t i : probes) {
        if (field.flags[i] & lattice::kProbeValid) continue;
        ++report.invalidProbes;
    }
    for (std::size_t i : probes)
        if (field.flags[i] & lattice::kProbeRelocated) ++report.relocatedProbes;
    report.filledProbes = dilate(field, probes);

    // ---- Gradients.
    if (o.gradients == GradientKind::Lattice) {
        // Central differences over the lattice (one-sided where a neighbour is missing).
        for (std::size_t i : probes) {
            const glm::ivec3 p = field.probeCoord(i);
            float* g = field.gradientOf(i);
            for (int axis = 0; axis < 3; ++axis) {
                glm::ivec3 e(0);
                e[axis] = 1;
                auto usable = [&](std::int64_t j) { return j >= 0 && (field.flags[std::size_t(j)] & (lattice::kProbeValid | lattice::kProbeFilled)); };
                const std::int64_t a = field.probeIndex(p + e), b = field.probeIndex(p - e);
                const bool ua = usable(a), ub = usable(b);
                if (!ua && !ub) continue;
                const float* hi = ua ? field.shOf(std::size_t(a)) : field.shOf(i);
                const float* lo = ub ? field.shOf(std::size_t(b)) : field.shOf(i);
                const double h = o.spacing * ((ua ? 1 : 0) + (ub ? 1 : 0));
                for (std::size_t k = 0; k < n; ++k)
                    for (int ch = 0; ch < 3; ++ch) g[9 * k + 3 * std::size_t(ch) + std::size_t(axis)] = float(double(hi[3 * k + std::size_t(ch)] - lo[3 * k + std::size_t(ch)]) / h);
            }
        }
    } else if (o.gradients == GradientKind::Capture) {
        // Translational gradient from each probe's own cube map and hit distances (Annen et
        // al. 2004), differentiating c_i = ∫ L(p) Y_i(ω) cosθ_p / r² dA over the visible surface
        // points p with respect to the probe position x (Note [Capture gradient] in docs/bake.md):
        //   ∇c_i = Σ_t L_t Ω_t [ −(I − ωωᵀ)∇Y_i / r + Y_i (I − ωωᵀ) n / (r cosθ_p) + 2 Y_i ω / r ].
        // Misses (the environment at infinity) have no parallax. Delta lights: central
        // differences of their closed-form SH.
        const auto gradStart = Clock::now();
        std::uint64_t gradRays = 0;
        std::vector<std::uint64_t> gr(cap, 0);
        forEachProbe(int(report.passes.size()), residual, [&](std::size_t i) {
            if (!(field.flags[i] & lattice::kProbeValid)) return;
            const glm::dvec3 pos = probePosition(i);
            const cubemap::Capture c = cubemap::renderCubeMap(tracer, pos, bounce, captureOptions(i, true));
            gr[i] = c.rays;
            const int res = o.cubeRes;
            std::vector<double> y(n), yp(n), ym(n);
            std::vector<glm::dvec3> grad(n * 3, glm::dvec3(0.0)); // [k][channel] → xyz
            const double eps = 1e-4;
            for (int f = 0; f < 6; ++f)
                for (int j = 0; j < res; ++j)
                    for (int ii = 0; ii < res; ++ii) {
                        const std::size_t t = (std::size_t(f) * std::size_t(res) + std::size_t(j)) * std::size_t(res) + std::size_t(ii);
                        const double r = double(c.distance[t]);
                        if (!std::isfinite(r) || r <= 0.0 || c.backFace[t]) continue;
                        const glm::dvec3 L(c.red[t], c.green[t], c.blue[t]);
                        if (L == glm::dvec3(0.0)) continue;
                        const glm::dvec3 w = sh::cubeTexelDirection(sh::CubeFace(f), ii, j, res);
                        const glm::dvec3 nrm(c.normals[3 * t], c.normals[3 * t + 1], c.normals[3 * t + 2]);
                        const double cosp = std::max(0.05, -glm::dot(nrm, w));
                        const double om = sh::cubeTexelSolidAngle(ii, j, res);
                        const glm::dvec3 t1 = glm::normalize(glm::cross(std::abs(w.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0), w));
                        const glm::dvec3 t2 = glm::cross(w, t1);
                        sh::evalBasis(o.order, w, y);
                        std::vector<glm::dvec3> tangential(n, glm::dvec3(0.0));
                        for (const glm::dvec3 tt : {t1, t2}) {
                            sh::evalBasis(o.order, w + eps * tt, yp);
                            sh::evalBasis(o.order, w - eps * tt, ym);
                            for (std::size_t k = 0; k < n; ++k) tangential[k] += (yp[k] - ym[k]) / (2 * eps) * tt;
                        }
                        const glm::dvec3 nt = nrm - glm::dot(nrm, w) * w; // (I − ωωᵀ) n
                        for (std::size_t k = 0; k < n; ++k) {
                            const glm::dvec3 dk = (-tangential[k] + y[k] * nt / cosp + 2.0 * y[k] * w) / r;
                            for (int ch = 0; ch < 3; ++ch) grad[k * 3 + std::size_t(ch)] += L[ch] * om * dk;
                        }
                    }
            const double h = 0.01 * o.spacing;
            for (int axis = 0; axis < 3; ++axis) {
                glm::dvec3 e(0.0);
                e[axis] = h;
                const sh::RadianceSH a = cubemap::analyticLightsSH(tracer, pos + e, o.order);
                const sh::RadianceSH b = cubemap::analyticLightsSH(tracer, pos - e, o.order);
                for (std::size_t k = 0; k < n; ++k)
                    for (int ch = 0; ch < 3; ++ch) grad[k * 3 + std::size_t(ch)][axis] += (a[k][ch] - b[k][ch]) / (2 * h);
            }
            float* g = field.gradientOf(i);
            for (std::size_t k = 0; k < n; ++k)
                for (int ch = 0; ch < 3; ++ch)
                    for (int axis = 0; axis < 3; ++axis) g[9 * k + 3 * std::size_t(ch) + std::size_t(axis)] = float(grad[k * 3 + std::size_t(ch)][axis]);
        });
        for (std::size_t i : probes) gradRays += gr[i];
        PassReport pr;
        pr.pass = int(report.passes.size());
        pr.seconds = seconds(gradStart);
        pr.rays = gradRays;
        pr.residual = residual;
        report.passes.push_back(pr);
        report.rays += gradRays;
    }

    // ---- Error estimate: irradiance at random points between probes against the reference.
    if (o.errorPoints > 0) {
        const ErrorPoints pts = makeErrorPoints(tracer, field, o.errorPoints, o.errorSamples, o.seed);
        const ErrorEstimate est = estimateError(field, pts, SampleOptions{o.gradients != GradientKind::None, false});
        report.errorPoints = pts.points.size();
        report.meanRelativeError = est.mean;
        report.p95RelativeError = est.p95;
        report.referenceStandardError = est.referenceNoise;
        const ErrorEstimate leak = estimateError(field, pts, SampleOptions{o.gradients != GradientKind::None, true});
        report.meanRelativeErrorLeakAware = leak.mean;
        report.p95RelativeErrorLeakAware = leak.p95;
    }

    nlohmann::json params;
    params["scene"] = sc.path.string();
    params["order"] = o.order;
    params["spacing"] = o.spacing;
    params["cube_res"] = o.cubeRes;
    params["supersample"] = o.supersample;
    params["bounces"] = o.bounces;
    params["tolerance"] = o.tolerance;
    params["gradients"] = gradientKindName(o.gradients);
    params["sparse"] = o.sparse;
    params["seed"] = o.seed;
    params["quality"] = qualityName(o.quality);
    params["passes"] = report.passes.size();
    params["units"] = "radiance SH [W sr^-1 m^-2], positions [m], gradients [per m], distances [m]";
    field.bakeParameters = params.dump();
    report.seconds = seconds(start);
    report.peakMemory = peakResidentBytes();
    return field;
}

} // namespace nimbus::bake
