#include <nimbus/cubemap/capture.h>

#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/sh/rotation.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <limits>
#include <numbers>

namespace nimbus::cubemap {

using scene::Hit;
using scene::HitKind;
using scene::Light;
using scene::LightType;

SurfaceRadiance emissionPlusDiffuse(const scene::RayTracer& tracer, IrradianceAt irradiance) {
    const scene::RayTracer* t = &tracer;
    return [t, irradiance = std::move(irradiance)](const Hit& hit, const glm::dvec3&) {
        const glm::dvec3 e = irradiance(hit.position, hit.shadingNormal);
        return t->scene().materials[hit.material].emission + t->albedo(hit) / std::numbers::pi * e;
    };
}

double Capture::backFaceFraction() const {
    if (backFace.empty()) return 0.0;
    std::size_t n = 0;
    for (std::uint8_t b : backFace) n += b;
    return double(n) / double(backFace.size());
}

sh::CubeMapImage Capture::interleaved() const {
    sh::CubeMapImage img{resolution, std::vector<float>(red.size() * 3)};
    for (std::size_t t = 0; t < red.size(); ++t) {
        img.rgb[3 * t] = red[t];
        img.rgb[3 * t + 1] = green[t];
        img.rgb[3 * t + 2] = blue[t];
    }
    return img;
}

std::shared_ptr<const sh::CubeMapImage> prefilterEnvironment(const scene::Environment& env, int resolution) {
    if (resolution < 1) throw InvalidArgument("cubemap::prefilterEnvironment: resolution " + std::to_string(resolution) + ", expected at least 1");
    if (env.type == scene::EnvironmentType::None || env.type == scene::EnvironmentType::Constant) return nullptr;
    // Samples per texel edge: two in every map pixel a texel at the face's centre spans (2/R
    // radians against π/H), at most kMaxPrefilterSamples; an analytic sky varies over degrees.
    // Texels already finer than that point-sample as well as a mean would: no table.
    int n = kSkyPrefilterSamples;
    if (env.type == scene::EnvironmentType::Image) {
        const double need = std::ceil(4.0 * double(env.image->height) / (std::numbers::pi * double(resolution)));
        if (need < 2.0) return nullptr;
        n = int(std::min(need, double(kMaxPrefilterSamples)));
    } else if (resolution > kMaxSkyPrefilterResolution) {
        return nullptr;
    }
    return std::make_shared<const sh::CubeMapImage>(sh::cubeFromFunction(resolution, n, [&](const glm::dvec3& d) { return env.eval(d); }));
}

const std::vector<double>& stratumWeights(int r, int s) {
    thread_local int cachedR = 0, cachedS = 0;
    thread_local std::vector<double> weights;
    if (cachedR != r || cachedS != s) {
        weights.assign(std::size_t(r) * std::size_t(r) * std::size_t(s) * std::size_t(s), 0.0);
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                double* w = weights.data() + (std::size_t(j) * std::size_t(r) + std::size_t(i)) * std::size_t(s) * std::size_t(s);
                double sum = 0.0;
                for (int a = 0; a < s; ++a)
                    for (int b = 0; b < s; ++b) sum += w[a * s + b] = sh::cubeTexelSolidAngle(i * s + b, j * s + a, r * s);
                for (int k = 0; k < s * s; ++k) w[k] /= sum;
            }
        cachedR = r, cachedS = s;
    }
    return weights;
}

namespace {

glm::dvec3 environmentTexel(const sh::CubeMapImage& table, std::size_t t) {
    const float* v = table.rgb.data() + 3 * t;
    return {v[0], v[1], v[2]};
}

// Shared by both renderCubeMap overloads; `surface` null means emission only.
Capture render(const scene::RayTracer& tracer, const glm::dvec3& p, const SurfaceRadiance* surface, const CaptureOptions& o) {
    if (o.resolution < 1 || o.resolution > 4096)
        throw InvalidArgument("cubemap::renderCubeMap: resolution: expected 1 to 4096, got " + std::to_string(o.resolution));
    if (o.supersample < 1 || o.supersample > 64)
        throw InvalidArgument("cubemap::renderCubeMap: supersample: expected 1 to 64, got " + std::to_string(o.supersample));
    const int r = o.resolution, s = o.supersample;
    const std::size_t texels = std::size_t(6) * std::size_t(r) * std::size_t(r);
    const std::size_t perTexel = std::size_t(s) * std::size_t(s);
    Capture cap;
    cap.resolution = r;
    cap.red.assign(texels, 0.0f);
    cap.green.assign(texels, 0.0f);
    cap.blue.assign(texels, 0.0f);
    cap.distance.assign(texels, std::numeric_limits<float>::infinity());
    cap.backFace.assign(texels, 0);
    if (o.recordNormals) cap.normals.assign(texels * 3, 0.0f);
    if (o.separateAreaLights) {
        cap.lightRed.assign(texels, 0.0f);
        cap.lightGreen.assign(texels, 0.0f);
        cap.lightBlue.assign(texels, 0.0f);
    }
    if (o.separateEnvironment) {
        cap.skyRed.assign(texels, 0.0f);
        cap.skyGreen.assign(texels, 0.0f);
        cap.skyBlue.assign(texels, 0.0f);
    }

    // Every ray of the cube map in one stream (Embree's rtcIntersect1M, coherent): measured
    // 2.3–3.5× the throughput of single rays on cube-map rays (docs/benchmarks.md).
    thread_local std::vector<glm::vec3> dirs;
    thread_local std::vector<scene::HitRecord> hits;
    const std::size_t rayCount = texels * perTexel;
    hits.resize(rayCount);
    // Texel-centre directions are the same for every probe: cached per thread and resolution.
    thread_local int cachedResolution = 0;
    if (s == 1) {
        if (cachedResolution != r) {
            dirs.resize(texels);
            for (int f = 0; f < sh::kCubeFaceCount; ++f)
                for (int j = 0; j < r; ++j)
                    for (int i = 0; i < r; ++i)
                        dirs[(std::size_t(f) * std::size_t(r) + std::size_t(j)) * std::size_t(r) + std::size_t(i)] =
                            glm::vec3(sh::cubeTexelDirection(sh::CubeFace(f), i, j, r));
            cachedResolution = r;
        }
    } else {
        cachedResolution = 0;
        dirs.resize(rayCount);
        for (int f = 0; f < sh::kCubeFaceCount; ++f)
            for (int j = 0; j < r; ++j)
                for (int i = 0; i < r; ++i) {
                    const std::size_t t = (std::size_t(f) * std::size_t(r) + std::size_t(j)) * std::size_t(r) + std::size_t(i);
                    SplitMix64 rng(streamSeed(o.seed, t));
                    for (int a = 0; a < s; ++a)
                        for (int b = 0; b < s; ++b) {
                            const double ju = (b + rng.uniform()) / s, jv = (a + rng.uniform()) / s;
                            dirs[t * perTexel + std::size_t(a * s + b)] =
                                glm::vec3(sh::cubeDirection(sh::CubeFace(f), (i + ju) / r, (j + jv) / r));
                        }
                }
    }
    tracer.intersectFrom(glm::vec3(p), dirs, hits);
    const scene::Scene& sc = tracer.scene();
    if (o.environment && o.environment->resolution != r * s)
        throw InvalidArgument("CaptureOptions::environment: prefiltered at " + std::to_string(o.environment->resolution) + ", expected the resolution times the supersampling, " + std::to_string(r * s));
    // Ray k of texel t (face f, texel (i, j)) lies in stratum (k mod s, k div s) of it: texel
    // (i·s + k mod s, j·s + k div s) of the face at resolution r·s, as the jitter above draws it.
    const auto stratum = [r, s](std::size_t t, std::size_t k) {
        const std::size_t rr = std::size_t(r) * std::size_t(r), rs = std::size_t(r) * std::size_t(s);
        const std::size_t f = t / rr, j = (t % rr) / std::size_t(r), i = t % std::size_t(r);
        return (f * rs + j * std::size_t(s) + k / std::size_t(s)) * rs + i * std::size_t(s) + k % std::size_t(s);
    };
    const bool hasEnvironment = sc.environment.type != scene::EnvironmentType::None;
    if (perTexel == 1 && !surface && !o.recordNormals) {
        // The hot path of a bake's first pass: one ray per texel, emission only.
        for (std::size_t t = 0; t < texels; ++t) {
            const scene::HitRecord& rec = hits[t];
            glm::dvec3 v(0.0);
            if (!rec.hit()) {
                if (o.environment) v = environmentTexel(*o.environment, t);
                else if (hasEnvironment) v = sc.environment.eval(glm::dvec3(dirs[t]));
                if (o.separateEnvironment) {
                    cap.skyRed[t] = float(v.x);
                    cap.skyGreen[t] = float(v.y);
                    cap.skyBlue[t] = float(v.z);
                }
            } else {
                cap.distance[t] = rec.t;
                const scene::HitClass c = tracer.classify(dirs[t], rec);
                if (c.kind == HitKind::AreaLight) {
                    v = tracer.areaLightRadiance(c.light, c.frontFace);
                    if (o.separateAreaLights) {
                        cap.lightRed[t] = float(v.x);
                        cap.lightGreen[t] = float(v.y);
                        cap.lightBlue[t] = float(v.z);
                    }
                } else if (!c.frontFace) {
                    cap.backFace[t] = 1;
                } else {
                    v = sc.materials[c.material].emission;
                }
            }
            cap.red[t] = float(v.x);
            cap.green[t] = float(v.y);
            cap.blue[t] = float(v.z);
        }
        cap.rays = rayCount;
        return cap;
    }
    const std::vector<double>& strata = stratumWeights(r, s);
    for (std::size_t t = 0; t < texels; ++t) {
        glm::dvec3 sum(0.0), lightSum(0.0), skySum(0.0);
        double dist = 0.0;
        std::size_t hitsCount = 0, back = 0;
        const double* weight = strata.data() + (t % (std::size_t(r) * std::size_t(r))) * perTexel; // the same on every face
        for (std::size_t k = t * perTexel; k < (t + 1) * perTexel; ++k) {
            const scene::HitRecord& rec = hits[k];
            const double w = weight[k - t * perTexel];
            if (!rec.hit()) {
                if (o.environment || hasEnvironment) {
                    const glm::dvec3 le = o.environment ? environmentTexel(*o.environment, stratum(t, k - t * perTexel)) : sc.environment.eval(glm::dvec3(dirs[k]));
                    sum += w * le;
                    skySum += w * le;
                }
                continue;
            }
            ++hitsCount;
            dist += double(rec.t);
            const scene::HitClass c = tracer.classify(dirs[k], rec);
            if (c.kind == HitKind::AreaLight) {
                const glm::dvec3 le = tracer.areaLightRadiance(c.light, c.frontFace);
                sum += w * le;
                lightSum += w * le;
            } else if (!c.frontFace) {
                ++back;
            } else if (surface || o.recordNormals) {
                const scene::Ray ray{glm::vec3(p), dirs[k], 0.0f, std::numeric_limits<float>::infinity()};
                const Hit h = tracer.resolve(ray, rec);
                sum += w * (surface ? (*surface)(h, -glm::dvec3(dirs[k])) : sc.materials[c.material].emission);
                if (surface && o.recordSurfaceTexels) {
                    cap.surfaceTexel.push_back(std::uint32_t(t));
                    cap.surfaceWeight.push_back(float(w));
                }
                if (o.recordNormals && k == t * perTexel)
                    for (int a = 0; a < 3; ++a) cap.normals[3 * t + std::size_t(a)] = float(h.geometricNormal[a]);
            } else {
                sum += w * sc.materials[c.material].emission;
            }
        }
        const glm::dvec3 mean = sum;
        if (o.separateAreaLights) {
            cap.lightRed[t] = float(lightSum.x);
            cap.lightGreen[t] = float(lightSum.y);
            cap.lightBlue[t] = float(lightSum.z);
        }
        if (o.separateEnvironment) {
            cap.skyRed[t] = float(skySum.x);
            cap.skyGreen[t] = float(skySum.y);
            cap.skyBlue[t] = float(skySum.z);
        }
        cap.red[t] = float(mean.x);
        cap.green[t] = float(mean.y);
        cap.blue[t] = float(mean.z);
        if (hitsCount > 0) cap.distance[t] = float(dist / double(hitsCount));
        cap.backFace[t] = 2 * back > perTexel ? 1 : 0;
    }
    cap.rays = rayCount;
    return cap;
}

} // namespace

Capture renderCubeMap(const scene::RayTracer& tracer, const glm::dvec3& p, const SurfaceRadiance& surface,
                      const CaptureOptions& o) {
    return render(tracer, p, &surface, o);
}

Capture renderCubeMap(const scene::RayTracer& tracer, const glm::dvec3& p, const CaptureOptions& o) {
    return render(tracer, p, nullptr, o);
}

sh::RadianceSH analyticLightsSH(const scene::RayTracer& tracer, const glm::dvec3& p, int order, bool runtimeLights) {
    sh::RadianceSH out(order);
    for (const Light& l : tracer.scene().lights) {
        if (!l.isDelta() || (l.runtime && !runtimeLights)) continue;
        glm::dvec3 toLight, power;
        float tfar;
        if (l.type == LightType::Directional) {
            toLight = -l.direction;
            power = l.irradiance;
            tfar = std::numeric_limits<float>::infinity();
        } else {
            const glm::dvec3 d = l.position - p;
            const double dist2 = glm::dot(d, d);
            if (!(dist2 > 0.0)) continue;
            const double dist = std::sqrt(dist2);
            toLight = d / dist;
            power = l.intensity / dist2;
            if (l.type == LightType::Spot) power *= l.spotFalloff(-toLight);
            tfar = float(dist - 4.0 * tracer.epsilon());
        }
        if (power == glm::dvec3(0.0)) continue;
        scene::Ray shadow{glm::vec3(p), glm::vec3(toLight), 0.0f, tfar};
        if (tracer.occluded(shadow)) continue;
        const std::vector<double> c = l.type == LightType::Directional ? sh::discSH(order, toLight, l.angularRadius)
                                                                        : sh::discSH(order, toLight, 0.0);
        for (std::size_t i = 0; i < out.size(); ++i) out[i] += c[i] * power;
    }
    return out;
}

namespace {
sh::RadianceSH project(const scene::RayTracer& tracer, const glm::dvec3& p, const Capture& cap, const sh::CubeProjection& table) {
    sh::RadianceSH sh(table.order());
    table.projectPlanar(cap.red, cap.green, cap.blue, sh);
    const sh::RadianceSH lights = analyticLightsSH(tracer, p, table.order());
    for (std::size_t i = 0; i < sh.size(); ++i) sh[i] += lights[i];
    return sh;
}
void requireTable(const sh::CubeProjection& table, const CaptureOptions& options) {
    if (table.resolution() != options.resolution)
        throw InvalidArgument("cubemap::probeRadianceSH: table resolution " + std::to_string(table.resolution()) +
                              " does not match the capture's " + std::to_string(options.resolution));
}
} // namespace

sh::RadianceSH probeRadianceSH(const scene::RayTracer& tracer, const glm::dvec3& p, const SurfaceRadiance& surface,
                               const CaptureOptions& options, const sh::CubeProjection& table) {
    requireTable(table, options);
    return project(tracer, p, render(tracer, p, &surface, options), table);
}

sh::RadianceSH probeRadianceSH(const scene::RayTracer& tracer, const glm::dvec3& p, const CaptureOptions& options,
                               const sh::CubeProjection& table) {
    requireTable(table, options);
    return project(tracer, p, render(tracer, p, nullptr, options), table);
}

} // namespace nimbus::cubemap
