// study_dynamic: how well the runtime lights a dynamic object moving through the bundled level.
//
// Bakes scenes/level/level.json as the main command does (0.75 m, sparse; with --gradients,
// also per-probe gradients, kept per brick as the bake measures unless --gradient-bricks all),
// then moves a sphere (radius 0.3 m) along a path — a walk through the ground floor,
// one through the upper floor, through the doorways found on both floors, and two walks out
// of the house across the lattice's faces — and
// compares the runtime's irradiance at points on the sphere (centre + r·n, normal n; 8 per
// position, 1,000 in all) with the reference path tracer. The relative error is that of the
// bake report (floored at 10% of the mean irradiance: near-zero E makes ratios meaningless).
// Points are grouped: next to a wall (a surface within 0.3 m), in a doorway (free width under
// 1.3 m across, over 2.5 m along), just outside the lattice, and in the open.
// The last two rows add the runtime lights shadowed exactly at each point to the baked layer,
// as an engine that shades them with its own shadow maps would.
// Usage: build/bin/study_dynamic [--samples N] [--spacing METRES] [--cube-res N] [--bounces N]
//        [--levels N] [--target-error E] [--max-probes N] [--baked-lights] [--error-points N] [--threads T]
//        [--tolerance T] [--path-seed N] [--gradients none|lattice|capture] [--gradient-bricks measured|all] [--dump FILE.csv]
// (prints a Markdown table; defaults 16384 samples, 0.75 m, the bake's default capture, bounces
// and tolerance; --path-seed draws other random walks (default 2026), to check a change on
// points it was not measured on; --dump writes one CSV row per point;
// --spacing 0 with --target-error lets the bake search the spacing, bake::bakeToTarget;
// --baked-lights bakes the level's runtime lights into the SH, no light layers; --error-points
// also reports the bake's own error estimate, leak-aware; the rows with gradients are printed
// only for a bake with --gradients)
#include <nimbus/bake/bake.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

using namespace nimbus;

namespace {

constexpr double kRadius = 0.3;          // [m] the dynamic sphere
constexpr std::size_t kPoints = 1000;
constexpr int kNormalsPerPosition = 8;

enum Group { Wall, Doorway, Outside, Open, kGroups };

bool insideGeometry(const scene::RayTracer& t, const glm::dvec3& p) {
    cubemap::CaptureOptions o;
    o.resolution = 4;
    return cubemap::renderCubeMap(t, p, o).backFaceFraction() > 0.0;
}

// A walk through free space at height y: straight runs in random horizontal directions,
// stopping 0.5 m before whatever they meet; sphere positions every 0.25 m.
void walk(const scene::RayTracer& t, glm::dvec3 p, int positions, SplitMix64& rng, std::vector<glm::dvec3>& out) {
    int added = 0;
    for (int attempt = 0; attempt < 2000 && added < positions; ++attempt) {
        const double phi = 2 * std::numbers::pi * rng.uniform();
        const glm::dvec3 d(std::cos(phi), 0.0, std::sin(phi));
        const double run = std::min(t.freeDistance(p, d) - 0.5, 1.0 + 3.0 * rng.uniform());
        if (run < 0.5) continue;
        for (double s = 0.25; s <= run && added < positions; s += 0.25, ++added) out.push_back(p + s * d);
        p += run * d;
    }
}

void line(const glm::dvec3& a, const glm::dvec3& b, int positions, std::vector<glm::dvec3>& out) {
    for (int i = 0; i < positions; ++i) out.push_back(a + (b - a) * (double(i) / double(positions - 1)));
}

// Free width across x and z at p (wall to wall through p).
glm::dvec2 widths(const scene::RayTracer& t, const glm::dvec3& p) {
    return {t.freeDistance(p, {1, 0, 0}) + t.freeDistance(p, {-1, 0, 0}), t.freeDistance(p, {0, 0, 1}) + t.freeDistance(p, {0, 0, -1})};
}

bool doorwayLike(const glm::dvec2& w) { return (w.x < 1.3 && w.y > 2.5) || (w.y < 1.3 && w.x > 2.5); }

// Doorways at height y: scan the box for points that are narrow across one axis and long
// along the other, keep centres at least 2 m apart, and pass the sphere through each (from
// 1 m before to 1 m after, along the long axis).
void throughDoorways(const scene::RayTracer& t, const glm::dvec3& lo, const glm::dvec3& hi, double y, int maxDoors,
                     std::vector<glm::dvec3>& out) {
    std::vector<glm::dvec3> doors;
    for (double z = lo.z; z <= hi.z; z += 0.1)
        for (double x = lo.x; x <= hi.x; x += 0.1) {
            const glm::dvec3 p(x, y, z);
            const glm::dvec2 w = widths(t, p);
            if (!doorwayLike(w) || std::min(w.x, w.y) < 0.7 || std::max(w.x, w.y) > 12.0 || insideGeometry(t, p)) continue;
            bool near = false;
            for (const auto& d : doors) near |= glm::length(d - p) < 2.0;
            if (!near && int(doors.size()) < maxDoors) doors.push_back(p);
        }
    std::fprintf(stderr, "study_dynamic: %zu doorways at y = %.1f m\n", doors.size(), y);
    for (const auto& d : doors) {
        const glm::dvec2 w = widths(t, d);
        const glm::dvec3 along = w.x < w.y ? glm::dvec3(0, 0, 1) : glm::dvec3(1, 0, 0);
        line(d - along, d + along, 7, out);
    }
}

} // namespace

int main(int argc, char** argv) {
    std::uint64_t samples = 16384;
    double spacing = 0.75;
    int threads = 0, cubeRes = 0, bounces = -1, levels = 0;
    double targetError = 0.0, tolerance = -1.0;
    std::uint64_t maxProbes = 0;
    bool bakedLights = false;
    int errorPoints = 0;
    const char* dumpPath = nullptr;
    std::uint64_t pathSeed = 2026;
    bake::GradientKind gradients = bake::GradientKind::Lattice; // the bake's default, kept where measured
    bool measuredGradients = true;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--samples") == 0 && i + 1 < argc) samples = std::strtoull(argv[++i], nullptr, 10);
        else if (std::strcmp(argv[i], "--threads") == 0 && i + 1 < argc) threads = std::atoi(argv[++i]);
        else if (std::strcmp(argv[i], "--spacing") == 0 && i + 1 < argc) spacing = std::atof(argv[++i]);
        else if (std::strcmp(argv[i], "--cube-res") == 0 && i + 1 < argc) cubeRes = std::atoi(argv[++i]);
        else if (std::strcmp(argv[i], "--bounces") == 0 && i + 1 < argc) bounces = std::atoi(argv[++i]);
        else if (std::strcmp(argv[i], "--levels") == 0 && i + 1 < argc) levels = std::atoi(argv[++i]);
        else if (std::strcmp(argv[i], "--target-error") == 0 && i + 1 < argc) targetError = std::atof(argv[++i]);
        else if (std::strcmp(argv[i], "--max-probes") == 0 && i + 1 < argc) maxProbes = std::strtoull(argv[++i], nullptr, 10);
        else if (std::strcmp(argv[i], "--baked-lights") == 0) bakedLights = true;
        else if (std::strcmp(argv[i], "--error-points") == 0 && i + 1 < argc) errorPoints = std::atoi(argv[++i]);
        else if (std::strcmp(argv[i], "--tolerance") == 0 && i + 1 < argc) tolerance = std::atof(argv[++i]);
        else if (std::strcmp(argv[i], "--path-seed") == 0 && i + 1 < argc) pathSeed = std::strtoull(argv[++i], nullptr, 10);
        else if (std::strcmp(argv[i], "--dump") == 0 && i + 1 < argc) dumpPath = argv[++i];
        else if (std::strcmp(argv[i], "--gradients") == 0 && i + 1 < argc && std::strcmp(argv[i + 1], "lattice") == 0) gradients = bake::GradientKind::Lattice, ++i;
        else if (std::strcmp(argv[i], "--gradients") == 0 && i + 1 < argc && std::strcmp(argv[i + 1], "capture") == 0) gradients = bake::GradientKind::Capture, ++i;
        else if (std::strcmp(argv[i], "--gradients") == 0 && i + 1 < argc && std::strcmp(argv[i + 1], "none") == 0) gradients = bake::GradientKind::None, ++i;
        else if (std::strcmp(argv[i], "--gradient-bricks") == 0 && i + 1 < argc && std::strcmp(argv[i + 1], "all") == 0) measuredGradients = false, ++i;
        else if (std::strcmp(argv[i], "--gradient-bricks") == 0 && i + 1 < argc && std::strcmp(argv[i + 1], "measured") == 0) measuredGradients = true, ++i;
        else {
            std::fprintf(stderr, "usage: study_dynamic [--samples N] [--spacing METRES] [--cube-res N] [--bounces N] [--levels N] [--target-error E] [--max-probes N] [--baked-lights] [--error-points N] [--threads T] [--tolerance T] [--path-seed N] [--gradients none|lattice|capture] [--gradient-bricks measured|all] [--dump FILE.csv]\n");
            return 2;
        }
    }
    tbb::global_control tc(tbb::global_control::max_allowed_parallelism, threads > 0 ? std::size_t(threads) : tbb::this_task_arena::max_concurrency());
    try {
        scene::Scene s = scene::loadScene(std::filesystem::path(NIMBUS_SOURCE_DIR) / "scenes/level/level.json");
        if (bakedLights)
            for (scene::Light& l : s.lights) l.runtime = false;
        const scene::RayTracer tracer(s);
        bake::BakeOptions o;
        o.spacing = spacing;
        o.cubeRes = cubeRes;
        o.bounces = bounces;
        o.tolerance = tolerance;
        o.levels = levels;
        o.targetError = targetError;
        o.maxProbes = maxProbes;
        o.sparse = true;
        o.gradients = gradients;
        o.measuredGradients = measuredGradients;
        o.errorPoints = errorPoints;
        bake::BakeReport report;
        const auto t0 = std::chrono::steady_clock::now();
        const runtime::ProbeVolume volume(bake::bakeToTarget(tracer, o, report));
        const double bakeSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const std::size_t fileBytes = lattice::serializeProbeFile(volume.field()).size();
        for (const auto& c : report.candidates)
            std::printf("search candidate %.3g m, %d levels%s%s, order %d, %zu runtime lights: %zu probes, %zu bytes, %.1f s, its estimate %.1f%% mean, %.1f%% p95%s\n",
                        c.spacing, c.levels, c.representation.empty() ? "" : " as ", c.representation.c_str(), c.order, c.runtimeLights, c.probes,
                        std::size_t(c.bytes), c.seconds, 100 * c.meanError, 100 * c.p95Error, c.chosen ? " (chosen)" : "");
        const lattice::LatticeLayout& L = volume.field().layout;
        const glm::dvec3 lo = L.origin, hi = L.position(L.dims - 1);

        // The path: ground floor, upper floor, doorways, out of the house across two lattice faces.
        SplitMix64 rng(pathSeed);
        std::vector<glm::dvec3> centres;
        scene::Bounds house; // the FZK-Haus mesh, not the ground slab
        for (const scene::Mesh& m : s.meshes)
            if (m.name == "fzk_haus")
                for (const glm::vec3& v : m.positions) house.extend(glm::dvec3(v));
        // Outside first and doorways next, so that the 1,000 points hold them all; the walks
        // fill the rest.
        line({lo.x + 1.5, 1.0, -5.0}, {lo.x - 1.5, 1.0, -5.0}, 9, centres);
        line({6.0, 1.0, hi.z - 1.5}, {6.0, 1.0, hi.z + 1.5}, 9, centres);
        throughDoorways(tracer, house.lo, house.hi, 1.0, 4, centres);
        throughDoorways(tracer, house.lo, house.hi, 3.9, 3, centres);
        walk(tracer, {4.0, 1.0, -4.0}, 60, rng, centres);
        walk(tracer, {8.0, 3.9, -6.0}, 40, rng, centres);
        glm::dvec3 toSun(0.0);
        for (const scene::Light& l : s.lights)
            if (l.type == scene::LightType::Directional) toSun = -glm::normalize(l.direction);

        std::vector<glm::dvec3> points, normals;
        std::vector<int> group;
        std::vector<bool> sunlit; // the sun reaches the point and its side of the sphere
        for (std::size_t c = 0; c < centres.size() && points.size() < kPoints; ++c) {
            for (int k = 0; k < kNormalsPerPosition && points.size() < kPoints; ++k) {
                // A Fibonacci set of normals, turned per position.
                const double z = 1 - (2 * k + 1) / double(kNormalsPerPosition);
                const double phi = k * std::numbers::pi * (3 - std::sqrt(5.0)) + 0.7 * double(c);
                const glm::dvec3 n(std::sqrt(1 - z * z) * std::cos(phi), z, std::sqrt(1 - z * z) * std::sin(phi));
                const glm::dvec3 p = centres[c] + kRadius * n;
                if (insideGeometry(tracer, p)) continue;
                int g = Open;
                const bool outside = glm::any(glm::lessThan(p, lo)) || glm::any(glm::greaterThan(p, hi));
                double nearest = 1e9;
                for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx)
                            if (dx || dy || dz) nearest = std::min(nearest, tracer.freeDistance(p, glm::normalize(glm::dvec3(dx, dy, dz))));
                const double wx = tracer.freeDistance(p, {1, 0, 0}) + tracer.freeDistance(p, {-1, 0, 0});
                const double wz = tracer.freeDistance(p, {0, 0, 1}) + tracer.freeDistance(p, {0, 0, -1});
                if (outside) g = Outside;
                else if (doorwayLike({wx, wz})) g = Doorway;
                else if (nearest < 0.3) g = Wall;
                points.push_back(p);
                normals.push_back(n);
                group.push_back(g);
                sunlit.push_back(glm::dot(n, toSun) > 0.0 && tracer.freeDistance(p, toSun) > 1e8);
            }
        }

        std::vector<glm::dvec3> ref(points.size());
        std::vector<double> refNoise(points.size());
        reference::ReferenceOptions ro;
        ro.samples = samples;
        ro.seed = 11;
        const auto t1 = std::chrono::steady_clock::now();
        tbb::parallel_for(std::size_t(0), points.size(), [&](std::size_t k) {
            const reference::IrradianceEstimate e = reference::irradiance(tracer, points[k], normals[k], ro);
            ref[k] = e.mean;
            refNoise[k] = glm::length(e.standardError) / std::sqrt(3.0);
        });
        const double refSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
        double meanE = 0.0;
        for (const auto& e : ref) meanE += (e.x + e.y + e.z) / 3.0 / double(ref.size());

        int counts[kGroups] = {};
        for (int g : group) ++counts[g];
        std::size_t levelProbes = 0;
        for (const bake::LevelReport& l : report.levels) levelProbes += l.probes;
        const bake::BakeReport::GradientKeep& keep = report.gradientKeep;
        const std::string gradientText = gradients == bake::GradientKind::None ? "no gradients"
                                         : std::string(bake::gradientKindName(gradients)) + " gradients" +
                                               (keep.measured ? " (kept in " + std::to_string(keep.kept) + " of " + std::to_string(keep.bricks) + " bricks; error " +
                                                                    std::to_string(100 * keep.errorWith).substr(0, 4) + "% with all, " +
                                                                    std::to_string(100 * keep.errorWithout).substr(0, 4) + "% with none)"
                                                              : " (every brick)");
        std::printf("Level at %.3g m%s, sparse, %s, %s, %zu finer levels (target %.0f%%): %zu + %zu probes, %zu file bytes, bake %.1f s%s; %zu sphere positions, %zu points "
                    "(%d next to a wall, %d in a doorway, %d outside the lattice, %d in the open); reference %llu samples "
                    "per point (%.0f s)\n\n",
                    report.options.spacing, report.candidates.empty() ? "" : " (searched)", gradientText.c_str(), bakedLights ? "every light baked" : "runtime lights as the scene marks them",
                    report.levels.size(), 100 * report.options.targetError, report.probes, levelProbes, fileBytes, bakeSeconds,
                    report.errorPoints ? (", the bake's own estimate " + std::to_string(report.meanRelativeErrorLeakAware * 100).substr(0, 5) + "% mean, " +
                                          std::to_string(report.p95RelativeErrorLeakAware * 100).substr(0, 5) + "% p95 at " + std::to_string(report.errorPoints) + " points").c_str() : "",
                    centres.size(), points.size(), counts[Wall], counts[Doorway], counts[Outside], counts[Open],
                    static_cast<unsigned long long>(samples), refSeconds);
        const auto shaded = std::count(sunlit.begin(), sunlit.end(), false);
        std::printf("| sampling | all: mean | all: p95 | out of direct sun (%td): mean | p95 | wall | doorway | outside | open |\n"
                    "|---|---|---|---|---|---|---|---|---|\n", shaded);
        double noise = 0.0;
        for (std::size_t k = 0; k < points.size(); ++k) {
            const glm::dvec3& r = ref[k];
            noise += refNoise[k] / std::max({(r.x + r.y + r.z) / 3.0, 0.1 * meanE, 1e-12}) / double(points.size());
        }
        // The runtime lights' direct light shadowed exactly at each point (what an engine's own
        // shadow maps would add to the baked layer): the last two rows, to tell the error of the
        // interpolated visibility from that of the baked SH.
        std::vector<glm::dvec3> shadowed(points.size());
        for (std::size_t k = 0; k < points.size(); ++k) {
            SplitMix64 lightRng(streamSeed(5, k));
            shadowed[k] = cubemap::lightIrradiance(tracer, points[k], normals[k], normals[k], lightRng, 64, false);
        }
        struct Row {
            bool gradients, leakAware, exactShadows;
        };
        for (const Row row : {Row{false, false, false}, Row{true, false, false}, Row{false, true, false}, Row{true, true, false},
                              Row{false, false, true}, Row{false, true, true}}) {
            if (row.gradients && !volume.field().hasGradients) continue;
            runtime::SampleOptions so;
            so.gradients = row.gradients;
            so.leakAware = row.leakAware;
            if (row.exactShadows) so.layer = runtime::Layer::Baked;
            std::vector<double> rel(points.size()), shade;
            std::vector<double> byGroup[kGroups];
            for (std::size_t k = 0; k < points.size(); ++k) {
                glm::dvec3 e(volume.irradiance(glm::vec3(points[k]), glm::vec3(normals[k]), so));
                if (row.exactShadows) e += shadowed[k];
                const glm::dvec3& r = ref[k];
                rel[k] = glm::length(e - r) / std::sqrt(3.0) / std::max({(r.x + r.y + r.z) / 3.0, 0.1 * meanE, 1e-12});
                byGroup[group[k]].push_back(rel[k]);
                if (!sunlit[k]) shade.push_back(rel[k]);
            }
            auto mean = [](const std::vector<double>& v) {
                double m = 0.0;
                for (double x : v) m += x / double(std::max<std::size_t>(1, v.size()));
                return m;
            };
            auto p95 = [](std::vector<double> v) {
                if (v.empty()) return 0.0;
                std::sort(v.begin(), v.end());
                return v[std::min(v.size() - 1, std::size_t(0.95 * double(v.size())))];
            };
            std::printf("| %s%s%s | %.1f%% | %.1f%% | %.1f%% | %.1f%% |", so.gradients ? "gradients" : "trilinear",
                        so.leakAware ? " + leak-aware" : "", row.exactShadows ? ", baked layer + lights shadowed at the point" : "",
                        100 * mean(rel), 100 * p95(rel), 100 * mean(shade), 100 * p95(shade));
            for (int g = 0; g < kGroups; ++g) std::printf(" %.1f%% |", 100 * mean(byGroup[g]));
            std::printf("\n");
        }
        if (dumpPath) {
            // One row per point, for finding where the error is: the reference, the runtime's
            // default (leak-aware, the bake's gradients if any) total and its baked layer, and the runtime
            // lights' direct light shadowed exactly at the point (luminance-free RGB means).
            std::FILE* f = std::fopen(dumpPath, "w");
            if (!f) throw std::runtime_error(std::string(dumpPath) + ": cannot open for writing");
            std::fprintf(f, "group,x,y,z,nx,ny,nz,reference,total,baked,exact_lights,trilinear_total,floor\n");
            runtime::SampleOptions total, baked, trilinear;
            baked.layer = runtime::Layer::Baked;
            trilinear.leakAware = false;
            auto avg = [](const glm::dvec3& v) { return (v.x + v.y + v.z) / 3.0; };
            for (std::size_t k = 0; k < points.size(); ++k) {
                const glm::vec3 p(points[k]), n(normals[k]);
                std::fprintf(f, "%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", group[k], points[k].x, points[k].y, points[k].z,
                             normals[k].x, normals[k].y, normals[k].z, avg(ref[k]), avg(glm::dvec3(volume.irradiance(p, n, total))),
                             avg(glm::dvec3(volume.irradiance(p, n, baked))), avg(shadowed[k]), avg(glm::dvec3(volume.irradiance(p, n, trilinear))),
                             0.1 * meanE);
            }
            std::fclose(f);
        }
        std::printf("\n(reference noise: %.1f%% mean relative standard error; per-group columns are means)\n", 100 * noise);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "study_dynamic: %s\n", e.what());
        return 1;
    }
    return 0;
}
