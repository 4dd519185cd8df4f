#include "fog_render.h"

#include "commands.h"

#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/limits.h>
#include <nimbus/core/random.h>
#include <nimbus/image/image.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/runtime/froxels.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/scene/medium.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

namespace nimbus::tools {

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
    return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

runtime::FroxelGrid parseFroxels(const std::string& text) {
    int w = 0, h = 0, d = 0;
    char x1 = 0, x2 = 0, tail = 0;
    if (std::sscanf(text.c_str(), "%d%c%d%c%d%c", &w, &x1, &h, &x2, &d, &tail) != 5 || x1 != 'x' || x2 != 'x' || w < 1 || h < 1 || d < 1 ||
        w > 1024 || h > 1024 || d > 512)
        throw InvalidArgument("--froxels: expected WxHxD, 1 to 1024 columns each way and 1 to 512 slices, got '" + text + "'");
    runtime::FroxelGrid g;
    g.width = w;
    g.height = h;
    g.depth = d;
    return g;
}

// The media's optical depth from x towards a runtime light: to a point, spot or sphere light's
// position (a rect's centre), or out of the scene for a directional light.
double towardsLight(std::span<const scene::Medium> media, const lattice::RuntimeLight& light, const glm::vec3& x) {
    const lattice::Incident in = lattice::incidentLight(light, x);
    double far = std::numeric_limits<double>::infinity();
    if (light.type != lattice::RuntimeLightType::Directional) {
        const glm::vec3 at = light.type == lattice::RuntimeLightType::Rect ? light.position + 0.5f * (light.edgeU + light.edgeV) : light.position;
        far = double(glm::length(at - x));
    }
    return scene::MediumRay(media, glm::dvec3(x), glm::dvec3(in.towards), far).opticalDepth();
}

// Note [The probes' light through fog]
// The probes were baked in clear air, so the light they hold at a froxel, L_sh(ω), is what
// would arrive there without the fog. Through it, what arrives from ω is the part that crosses
// the fog unscattered, T(ω) L_sh(ω), plus what the fog on the way scatters into ω. The second
// is taken as one scattering event, by fog lit as the froxel is, with the medium's phase: the
// light at the froxel convolved with p_HG(g). With T(ω) replaced by its mean T̄ over the sphere
// (kFogDirections rays to the first surface, the media's exact optical depth along each),
//     S ≈ T̄ S_sh(g) + S_lights(g) + ρ (1 − T̄) S_all(g²),
// where S_sh is the baked SH alone, S_lights the runtime lights (already dimmed by their own
// transmittance), and S_all(g²) everything at the phase g²: the view's phase convolved with the
// fog's is the lobe of g·g, since Henyey–Greenstein lobes' zonal harmonics multiply (g^l g^l).
// Exact in both limits the reference is tested in: a conservative fog under a uniform sky
// (ρ = 1, S = L: the white furnace) and an absorbing one (ρ = 0: S = T̄ S_sh, exact for uniform
// light). What it leaves out: the direction of T (a wall of fog on one side dims the whole SH),
// and the fog's multiple scattering beyond the one event. T̄ varies slowly across the screen,
// so it is traced on every other column and row.
//
// The directions: the 6 axes and the 8 diagonals, unit length.
constexpr double kD = 0.57735026918962576;
const glm::dvec3 kFogDirections[14] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {kD, kD, kD}, {kD, kD, -kD},
                                       {kD, -kD, kD}, {kD, -kD, -kD}, {-kD, kD, kD}, {-kD, kD, -kD}, {-kD, -kD, kD}, {-kD, -kD, -kD}};

double luminance(const glm::dvec3& c) { return 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z; }

} // namespace

const char* fogLightingName(FogLighting l) { return l == FogLighting::Thin ? "thin" : l == FogLighting::Shadowed ? "shadowed" : "full"; }

FogLighting parseFogLighting(const std::string& text) {
    for (const FogLighting l : {FogLighting::Thin, FogLighting::Shadowed, FogLighting::Full})
        if (text == fogLightingName(l)) return l;
    throw InvalidArgument("--fog-lighting: expected thin, shadowed or full, got '" + text + "'");
}

double fogFarDistance(const scene::Scene& scene, const glm::dvec3& eye) {
    double far = 0.0;
    for (const scene::Medium& m : scene.media)
        for (int c = 0; c < 8; ++c) far = std::max(far, glm::length(m.corner(c) - eye));
    return far;
}

FogCamera::FogCamera(const glm::dvec3& eyeWS, const glm::dvec3& target, double fovDegrees, double widthOverHeight)
    : eye(eyeWS), view(lookAt(eyeWS, target, "--camera")), tanHalf(std::tan(0.5 * fovDegrees * std::numbers::pi / 180.0)), aspect(widthOverHeight) {}

glm::dvec3 FogCamera::ray(double u, double v) const {
    return glm::normalize(view.forward + (2.0 * u - 1.0) * tanHalf * aspect * view.right + (1.0 - 2.0 * v) * tanHalf * view.up);
}

bool FogCamera::project(const glm::dvec3& p, double& u, double& v, double& distance) const {
    const glm::dvec3 d = p - eye;
    const double z = glm::dot(d, view.forward);
    distance = glm::length(d);
    if (!(z > 0.0)) return false;
    u = 0.5 * (1.0 + glm::dot(d, view.right) / (z * tanHalf * aspect));
    v = 0.5 * (1.0 - glm::dot(d, view.up) / (z * tanHalf));
    return true;
}

FogFroxels fogFroxels(const scene::Scene& scene, const runtime::ProbeVolume& volume, const FogCamera& camera, const runtime::FroxelGrid& grid,
                      FogLighting lighting, const scene::RayTracer* tracer) {
    runtime::validateFroxelGrid(grid);
    // 1. Per froxel: the media's extinction over it and their scattering σ_s · S, S from the
    //    probes at its centre with each medium's own phase (ProbeVolume::inScatteringBatch).
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t n = grid.froxelCount();
    std::vector<glm::vec3> scattering(n, glm::vec3(0.0f));
    std::vector<float> px(n), py(n), pz(n), vx(n), vy(n), vz(n);
    tbb::parallel_for(0, grid.depth, [&](int k) {
        for (int y = 0; y < grid.height; ++y)
            for (int x = 0; x < grid.width; ++x) {
                const std::size_t i = grid.index(x, y, k);
                const glm::dvec3 d = camera.ray((x + 0.5) / grid.width, (y + 0.5) / grid.height);
                const glm::dvec3 p = camera.eye + double(grid.sliceCentre(k)) * d;
                px[i] = float(p.x), py[i] = float(p.y), pz[i] = float(p.z);
                vx[i] = float(d.x), vy[i] = float(d.y), vz[i] = float(d.z);
            }
    });
    // Each medium's extinction per froxel: its optical depth along the froxel's centre ray over
    // the slice, divided by the slice's length (exact along that ray, so a froxel that a box's
    // face or a grid's voxels cut is as dense as what it holds, not as its centre).
    struct Share {
        std::vector<std::size_t> at; // froxels
        std::vector<float> sigma;    // the medium's mean σ_t in each
    };
    std::vector<Share> shares(scene.media.size());
    std::vector<float> extinction(n, 0.0f);
    for (std::size_t mi = 0; mi < scene.media.size(); ++mi) {
        std::vector<std::vector<std::pair<std::size_t, float>>> columns(std::size_t(grid.width) * std::size_t(grid.height));
        tbb::parallel_for(std::size_t(0), columns.size(), [&](std::size_t c) {
            const int x = int(c % std::size_t(grid.width)), y = int(c / std::size_t(grid.width));
            const scene::MediumRay ray(std::span<const scene::Medium>(scene.media).subspan(mi, 1), camera.eye,
                                       camera.ray((x + 0.5) / grid.width, (y + 0.5) / grid.height), double(grid.farDistance));
            if (ray.empty()) return;
            for (int k = 0; k < grid.depth; ++k) {
                const double d0 = grid.sliceDistance(k), d1 = grid.sliceDistance(k + 1);
                const double tau = ray.opticalDepth(d1) - ray.opticalDepth(d0);
                if (tau > 0.0) columns[c].push_back({grid.index(x, y, k), float(tau / (d1 - d0))});
            }
        });
        for (const auto& column : columns)
            for (const auto& [i, sigma] : column) {
                shares[mi].at.push_back(i);
                shares[mi].sigma.push_back(sigma);
                extinction[i] += sigma;
            }
    }
    // Full: T̄, the mean transmittance around a froxel (Note [The probes' light through fog]), on
    // every other column and row (it varies slowly across the screen), where there is fog.
    const int cw = (grid.width + 1) / 2, ch = (grid.height + 1) / 2;
    const auto coarseOf = [&](std::size_t i) {
        const std::size_t x = i % std::size_t(grid.width), y = i / std::size_t(grid.width) % std::size_t(grid.height);
        const std::size_t k = i / (std::size_t(grid.width) * std::size_t(grid.height));
        return (k * std::size_t(ch) + y / 2) * std::size_t(cw) + x / 2;
    };
    std::vector<float> meanT(lighting == FogLighting::Full ? std::size_t(cw) * std::size_t(ch) * std::size_t(grid.depth) : 0, 1.0f);
    if (lighting == FogLighting::Full)
        tbb::parallel_for(0, grid.depth, [&](int k) {
            for (int y = 0; y < ch; ++y)
                for (int x = 0; x < cw; ++x) {
                    const std::size_t i = grid.index(std::min(2 * x, grid.width - 1), std::min(2 * y, grid.height - 1), k);
                    const glm::dvec3 p(px[i], py[i], pz[i]);
                    if (!(extinction[i] > 0.0f)) continue;
                    double mean = 0.0;
                    for (const glm::dvec3& d : kFogDirections) {
                        const double far = tracer ? tracer->freeDistance(p, d, std::numeric_limits<double>::infinity()) : std::numeric_limits<double>::infinity();
                        mean += std::exp(-scene::MediumRay(scene.media, p, d, far).opticalDepth()) / double(std::size(kFogDirections));
                    }
                    meanT[(std::size_t(k) * std::size_t(ch) + std::size_t(y)) * std::size_t(cw) + std::size_t(x)] = float(mean);
                }
        });
    const std::size_t inMedia = std::size_t(std::count_if(extinction.begin(), extinction.end(), [](float e) { return e > 0.0f; }));
    for (std::size_t mi = 0; mi < scene.media.size(); ++mi) {
        const scene::Medium& m = scene.media[mi];
        const std::vector<std::size_t>& at = shares[mi].at;
        const std::vector<float>& sigma = shares[mi].sigma;
        std::vector<float> qx(at.size()), qy(at.size()), qz(at.size()), wx(at.size()), wy(at.size()), wz(at.size()), r(at.size()), g(at.size()), bl(at.size());
        for (std::size_t j = 0; j < at.size(); ++j) {
            qx[j] = px[at[j]], qy[j] = py[at[j]], qz[j] = pz[at[j]];
            wx[j] = vx[at[j]], wy[j] = vy[at[j]], wz[j] = vz[at[j]];
        }
        // In chunks on every core (a point's result does not depend on its batch). Each runtime
        // light's transmittance through the media from the froxel towards it (unless
        // thin): the fog's own shadow, which the probes, baked in clear air, lack.
        const std::vector<lattice::RuntimeLight>& lights = volume.runtimeLights();
        constexpr std::size_t kChunk = 4096;
        tbb::parallel_for(std::size_t(0), (at.size() + kChunk - 1) / kChunk, [&](std::size_t c) {
            const std::size_t c0 = c * kChunk, len = std::min(kChunk, at.size() - c0);
            const auto in = [&](std::vector<float>& v) { return std::span<const float>(v).subspan(c0, len); };
            const auto out = [&](std::vector<float>& v) { return std::span<float>(v).subspan(c0, len); };
            if (lighting == FogLighting::Thin) {
                volume.inScatteringBatch(in(qx), in(qy), in(qz), in(wx), in(wy), in(wz), float(m.g), out(r), out(g), out(bl));
                return;
            }
            std::vector<float> lightT(lights.size() * len);
            for (std::size_t j = 0; j < len; ++j) {
                const glm::vec3 x(qx[c0 + j], qy[c0 + j], qz[c0 + j]);
                for (std::size_t l = 0; l < lights.size(); ++l) lightT[l * len + j] = float(std::exp(-towardsLight(scene.media, lights[l], x)));
            }
            volume.inScatteringBatch(in(qx), in(qy), in(qz), in(wx), in(wy), in(wz), float(m.g), out(r), out(g), out(bl), lightT);
            if (lighting != FogLighting::Full) return;
            // Note [The probes' light through fog]: S = T̄ S_sh + S_lights + ρ (1 − T̄) A.
            std::vector<float> sr(len), sg(len), sb(len), ar(len), ag(len), ab(len);
            runtime::SampleOptions baked;
            baked.layer = runtime::Layer::Baked;
            volume.inScatteringBatch(in(qx), in(qy), in(qz), in(wx), in(wy), in(wz), float(m.g), sr, sg, sb, baked);
            volume.inScatteringBatch(in(qx), in(qy), in(qz), in(wx), in(wy), in(wz), float(m.g * m.g), ar, ag, ab, lightT);
            for (std::size_t j = 0; j < len; ++j) {
                const std::size_t i = c0 + j;
                const float t = meanT[coarseOf(at[i])], k = 1.0f - t;
                const glm::vec3 rho(m.albedo);
                r[i] += (t - 1.0f) * sr[j] + rho.x * k * ar[j];
                g[i] += (t - 1.0f) * sg[j] + rho.y * k * ag[j];
                bl[i] += (t - 1.0f) * sb[j] + rho.z * k * ab[j];
            }
        });
        const glm::vec3 albedo(m.albedo);
        for (std::size_t j = 0; j < at.size(); ++j) {
            scattering[at[j]] += sigma[j] * albedo * glm::vec3(r[j], g[j], bl[j]);
        }
    }
    const double inScatterMs = msSince(t0);
    // 2. Front to back.
    const auto t1 = std::chrono::steady_clock::now();
    FogFroxels out;
    out.grid = grid;
    out.integrated.resize(n);
    runtime::integrateFroxels(grid, scattering, extinction, out.integrated);
    out.integrateMs = msSince(t1);
    out.extinction = std::move(extinction);
    out.inMedia = inMedia;
    out.inScatterMs = inScatterMs;
    return out;
}

void runFogRender(const FogRenderArgs& a) {
    if (!(a.exposure >= 0.0 && a.exposure <= 1e30)) throw InvalidArgument("--exposure: expected a finite factor >= 0, got " + formatNumber(a.exposure));
    if (a.reference > (std::uint64_t(1) << 32))
        throw InvalidArgument("--reference: expected 0 to 4294967296 paths per froxel, got " + std::to_string(a.reference));
    if (a.checkFroxels < 1 || a.checkFroxels > 100000)
        throw InvalidArgument("--check-froxels: expected 1 to 100000, got " + std::to_string(a.checkFroxels));
    const auto [w, h] = parseImageSize(a.size);
    runtime::FroxelGrid grid = parseFroxels(a.froxels);
    AtomicOutputSet outputs;
    outputs.addInput(a.scene);
    outputs.addInput(a.probes);
    const std::filesystem::path out = outputs.add(a.output, "--output");
    const scene::Scene s = scene::loadScene(a.scene);
    if (s.media.empty())
        throw FileError(a.scene + ": /media: expected at least one medium for the fog render (docs/scene-format.md, \"media\")");
    const runtime::ProbeVolume volume = runtime::ProbeVolume::load(a.probes);
    const scene::RayTracer tracer(s);

    // The default camera frames the scene from above its +Z side, as the viewer starts.
    const scene::Bounds b = s.bounds();
    glm::dvec3 target = 0.5 * (b.lo + b.hi), eye = target + glm::normalize(glm::dvec3(0.35, 0.3, 1.0)) * glm::length(b.hi - b.lo);
    double fov = 50.0;
    if (!a.camera.empty()) parseCamera(a.camera, eye, target, fov);
    const FogCamera rays(eye, target, fov, double(w) / double(h));
    const double far = fogFarDistance(s, eye);
    grid.nearDistance = float(a.nearDistance);
    grid.farDistance = float(std::max(far, 2.0 * a.nearDistance));
    if (!(a.nearDistance > 0.0) || !(grid.nearDistance < grid.farDistance))
        throw InvalidArgument("--near: expected a distance above 0 and below the fog's far side (" + formatNumber(far) + " m), got " +
                              formatNumber(a.nearDistance));
    const FogFroxels froxels = fogFroxels(s, volume, rays, grid, a.lighting, &tracer);
    const std::size_t n = grid.froxelCount();
    const std::vector<glm::vec4>& fog = froxels.integrated;
    const std::vector<float>& extinction = froxels.extinction;
    const std::size_t inMedia = froxels.inMedia;
    const double inScatterMs = froxels.inScatterMs, integrateMs = froxels.integrateMs;

    // 3. Each pixel: its surface lit by the probes (albedo/π · E + emission; the environment where
    //    it sees none), seen through the fog to its distance.
    const auto t2 = std::chrono::steady_clock::now();
    const std::size_t pixels = std::size_t(w) * std::size_t(h);
    std::vector<glm::dvec3> direct(pixels, glm::dvec3(0.0)), albedo(pixels, glm::dvec3(0.0));
    std::vector<float> dist(pixels, std::numeric_limits<float>::infinity());
    std::vector<float> sx(pixels, 0.0f), sy(pixels, 0.0f), sz(pixels, 0.0f), nx(pixels, 0.0f), ny(pixels, 1.0f), nz(pixels, 0.0f);
    tbb::parallel_for(0, h, [&](int row) {
        for (int col = 0; col < w; ++col) {
            const std::size_t i = std::size_t(row) * std::size_t(w) + std::size_t(col);
            const glm::dvec3 d = rays.ray((col + 0.5) / w, (row + 0.5) / h);
            const scene::Hit hit = tracer.intersect(scene::Ray{glm::vec3(eye), glm::vec3(d), 0.0f, std::numeric_limits<float>::infinity()});
            if (!hit.hit()) {
                direct[i] = s.environment.eval(d);
                continue;
            }
            dist[i] = hit.t;
            if (hit.kind == scene::HitKind::AreaLight) {
                direct[i] = tracer.areaLightRadiance(hit);
                continue;
            }
            if (!hit.frontFace) continue; // the inside of a solid is black
            direct[i] = s.materials[hit.material].emission;
            albedo[i] = tracer.albedo(hit);
            const glm::dvec3 p = hit.position + tracer.epsilon() * hit.geometricNormal;
            sx[i] = float(p.x), sy[i] = float(p.y), sz[i] = float(p.z);
            nx[i] = float(hit.shadingNormal.x), ny[i] = float(hit.shadingNormal.y), nz[i] = float(hit.shadingNormal.z);
        }
    });
    std::vector<float> er(pixels), eg(pixels), eb(pixels);
    volume.irradianceBatch(sx, sy, sz, nx, ny, nz, er, eg, eb);
    image::Image img(w, h);
    tbb::parallel_for(0, h, [&](int row) {
        for (int col = 0; col < w; ++col) {
            const std::size_t i = std::size_t(row) * std::size_t(w) + std::size_t(col);
            const glm::dvec3 surface = direct[i] + albedo[i] / std::numbers::pi * glm::dvec3(er[i], eg[i], eb[i]);
            const float distance = std::isfinite(dist[i]) ? dist[i] : grid.farDistance;
            const glm::vec4 f = runtime::lookupFroxels(grid, fog, float((col + 0.5) / w), float((row + 0.5) / h), distance);
            for (int c = 0; c < 3; ++c) img.rgb[i * 3 + std::size_t(c)] = float(a.exposure * (double(f[c]) + double(f.w) * surface[c]));
        }
    });
    const double shadeMs = msSince(t2);
    outputs.write(out, [&](const std::filesystem::path& p) { image::writeImage(p, img); });

    // 4. With --reference: the integrated froxels against the path tracer with the media in the
    //    scene, at froxels in front of the first surface on their ray and inside a medium.
    nlohmann::json check;
    if (a.reference > 0) {
        const auto t3 = std::chrono::steady_clock::now();
        std::vector<std::size_t> candidates;
        std::vector<double> surface(std::size_t(grid.width) * std::size_t(grid.height));
        for (int y = 0; y < grid.height; ++y)
            for (int x = 0; x < grid.width; ++x)
                surface[std::size_t(y) * std::size_t(grid.width) + std::size_t(x)] =
                    tracer.freeDistance(eye, rays.ray((x + 0.5) / grid.width, (y + 0.5) / grid.height), std::numeric_limits<double>::infinity());
        for (std::size_t i = 0; i < n; ++i) {
            const int x = int(i % std::size_t(grid.width)), y = int(i / std::size_t(grid.width) % std::size_t(grid.height)), k = int(i / (std::size_t(grid.width) * std::size_t(grid.height)));
            if (double(grid.sliceDistance(k + 1)) < surface[std::size_t(y) * std::size_t(grid.width) + std::size_t(x)] && extinction[i] > 0.0f)
                candidates.push_back(i);
        }
        // A seeded draw of the froxels to check, in index order (deterministic).
        SplitMix64 pick(a.seed);
        std::vector<std::size_t> chosen;
        for (std::size_t c = 0; c < candidates.size(); ++c)
            if (pick.uniform() * double(candidates.size() - c) < double(std::size_t(a.checkFroxels) - chosen.size())) chosen.push_back(candidates[c]);
        std::vector<double> err(chosen.size()), errT(chosen.size()), want(chosen.size());
        for (std::size_t j = 0; j < chosen.size(); ++j) {
            const std::size_t i = chosen[j];
            const int x = int(i % std::size_t(grid.width)), y = int(i / std::size_t(grid.width) % std::size_t(grid.height)), k = int(i / (std::size_t(grid.width) * std::size_t(grid.height)));
            reference::ReferenceOptions ro;
            ro.samples = a.reference;
            ro.seed = streamSeed(a.seed, i);
            const reference::MediumEstimate e = reference::mediumRadiance(tracer, eye, rays.ray((x + 0.5) / grid.width, (y + 0.5) / grid.height),
                                                                          double(grid.sliceDistance(k + 1)), ro);
            want[j] = luminance(e.mean);
            err[j] = luminance(glm::dvec3(fog[i])) - want[j];
            errT[j] = std::abs(double(fog[i].w) - e.transmittance);
        }
        double meanWant = 0.0;
        for (const double v : want) meanWant += v / double(std::max<std::size_t>(1, want.size()));
        // Relative to the reference, floored at 10% of its mean (as the other studies: dark
        // froxels near the eye do not dominate).
        std::vector<double> rel(chosen.size());
        double meanRel = 0.0, bias = 0.0, maxT = 0.0;
        for (std::size_t j = 0; j < chosen.size(); ++j) {
            const double floor = std::max(want[j], 0.1 * meanWant);
            rel[j] = std::abs(err[j]) / floor;
            meanRel += rel[j] / double(chosen.size());
            bias += err[j] / double(chosen.size());
            maxT = std::max(maxT, errT[j]);
        }
        std::vector<double> sorted = rel;
        std::sort(sorted.begin(), sorted.end());
        const double p95 = sorted.empty() ? 0.0 : sorted[std::min(sorted.size() - 1, std::size_t(std::ceil(0.95 * double(sorted.size()))) - 1)];
        check = {{"froxels", chosen.size()},
                 {"paths_per_froxel", a.reference},
                 {"mean_error", meanRel},
                 {"p95_error", p95},
                 {"bias", meanWant > 0.0 ? bias / meanWant : 0.0},
                 {"transmittance_max_error", maxT},
                 {"reference_ms", msSince(t3)}};
    }
    outputs.commitAll();
    const double perMillion = 1e6 / double(n);
    if (a.json) {
        nlohmann::json j{{"froxels", {grid.width, grid.height, grid.depth}},
                         {"froxels_in_media", inMedia},
                         {"fog_lighting", fogLightingName(a.lighting)},
                         {"far_m", grid.farDistance},
                         {"in_scatter_ms", inScatterMs},
                         {"integrate_ms", integrateMs},
                         {"in_scatter_ms_per_million_froxels", inScatterMs * perMillion},
                         {"shade_ms", shadeMs}};
        if (!check.is_null()) j["reference"] = check;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("fog: %d x %d x %d froxels to %.1f m, %zu in media: in-scattering %.1f ms, integration %.1f ms, shading %.1f ms -> %s\n",
                    grid.width, grid.height, grid.depth, double(grid.farDistance), inMedia, inScatterMs, integrateMs, shadeMs, a.output.c_str());
        if (!check.is_null())
            std::printf("fog: %zu froxels against the path tracer (%llu paths each): %.1f%% mean, %.1f%% p95, bias %+.1f%%, transmittance within %.2g\n",
                        check["froxels"].get<std::size_t>(), static_cast<unsigned long long>(a.reference), 100 * check["mean_error"].get<double>(),
                        100 * check["p95_error"].get<double>(), 100 * check["bias"].get<double>(), check["transmittance_max_error"].get<double>());
    }
}

} // namespace nimbus::tools
