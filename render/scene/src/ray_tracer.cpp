#include <nimbus/scene/ray_tracer.h>

#include <nimbus/core/error.h>

#include <embree3/rtcore.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <chrono>
#include <limits>
#include <cmath>
#include <mutex>
#include <string>

namespace nimbus::scene {

namespace {

const char* errorName(RTCError e) {
    switch (e) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
    }
    return "unrecognised error";
}

RTCRay toRtc(const Ray& r) {
    RTCRay out{};
    out.org_x = r.origin.x;
    out.org_y = r.origin.y;
    out.org_z = r.origin.z;
    out.dir_x = r.direction.x;
    out.dir_y = r.direction.y;
    out.dir_z = r.direction.z;
    out.tnear = r.tnear;
    out.tfar = r.tfar;
    out.mask = 0xffffffffu;
    out.flags = 0;
    out.time = 0.0f;
    return out;
}

} // namespace

struct RayTracer::Impl {
    RTCDevice device = nullptr;
    RTCScene scene = nullptr;
    std::mutex errorMutex;
    std::string firstError;

    static void onError(void* user, RTCError code, const char* str) {
        auto* self = static_cast<Impl*>(user);
        std::lock_guard<std::mutex> lock(self->errorMutex);
        if (self->firstError.empty()) self->firstError = std::string("Embree: ") + errorName(code) + (str ? std::string(": ") + str : "");
    }
    void check(const char* what) {
        std::lock_guard<std::mutex> lock(errorMutex);
        if (!firstError.empty()) {
            const std::string msg = std::string(what) + ": " + firstError;
            firstError.clear();
            throw Error(msg);
        }
    }
    ~Impl() {
        if (scene) rtcReleaseScene(scene);
        if (device) rtcReleaseDevice(device);
    }
};

RayTracer::RayTracer(const Scene& scene, const TracerOptions& options) : mScene(scene), mImpl(std::make_unique<Impl>()) {
    const auto start = std::chrono::steady_clock::now();
    Impl& im = *mImpl;
    im.device = rtcNewDevice(nullptr);
    if (!im.device) throw Error(std::string("Embree: could not create a device: ") + errorName(rtcGetDeviceError(nullptr)));
    rtcSetDeviceErrorFunction(im.device, &Impl::onError, &im);
    im.scene = rtcNewScene(im.device);
    const RTCBuildQuality q = options.quality == BuildQuality::Low ? RTC_BUILD_QUALITY_LOW
                              : options.quality == BuildQuality::High ? RTC_BUILD_QUALITY_HIGH
                                                                      : RTC_BUILD_QUALITY_MEDIUM;
    rtcSetSceneBuildQuality(im.scene, q);
    // Robust traversal: probes sit close to walls and meet edges and vertices head-on.
    rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_ROBUST);

    auto attach = [&](RTCGeometry g, GeomInfo info) {
        rtcSetGeometryBuildQuality(g, q);
        rtcCommitGeometry(g);
        const unsigned id = rtcAttachGeometry(im.scene, g);
        rtcReleaseGeometry(g);
        if (id >= mGeoms.size()) mGeoms.resize(id + 1);
        mGeoms[id] = info;
    };
    for (std::uint32_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
        auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
        auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
        im.check("building the ray-tracing scene");
        for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
            v[3 * i] = mesh.positions[i].x;
            v[3 * i + 1] = mesh.positions[i].y;
            v[3 * i + 2] = mesh.positions[i].z;
        }
        for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
            idx[3 * t] = mesh.triangles[t].x;
            idx[3 * t + 1] = mesh.triangles[t].y;
            idx[3 * t + 2] = mesh.triangles[t].z;
        }
        attach(g, {GeomKind::Mesh, m, mesh.materials.data()});
    }
    for (std::uint32_t l = 0; l < scene.lights.size(); ++l) {
        const Light& light = scene.lights[l];
        if (light.type == LightType::Sphere) {
            RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
            auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
            im.check("building the ray-tracing scene");
            v[0] = float(light.center.x), v[1] = float(light.center.y), v[2] = float(light.center.z), v[3] = float(light.radius);
            attach(g, {GeomKind::SphereLight, l, nullptr});
        } else if (light.type == LightType::Rect) {
            RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
            auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), 4));
            auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), 2));
            im.check("building the ray-tracing scene");
            const glm::dvec3 p[4] = {light.corner, light.corner + light.edgeU, light.corner + light.edgeU + light.edgeV, light.corner + light.edgeV};
            for (int i = 0; i < 4; ++i) v[3 * i] = float(p[i].x), v[3 * i + 1] = float(p[i].y), v[3 * i + 2] = float(p[i].z);
            const unsigned tri[6] = {0, 1, 2, 0, 2, 3};
            for (int i = 0; i < 6; ++i) idx[i] = tri[i];
            attach(g, {GeomKind::RectLight, l, nullptr});
        }
    }
    rtcCommitScene(im.scene);
    im.check("building the ray-tracing scene");
    const Bounds b = scene.bounds();
    if (!b.empty()) {
        const glm::dvec3 e = b.hi - b.lo;
        // Relative to the scene's size down to a micrometre (a PRT object may be a tenth of a
        // millimetre across: a fixed floor of a millimetre there offset rays by 5e-5 of the
        // object, and moved its transfer by 7e-4); the floor keeps a point-like scene's
        // epsilon above zero.
        mEpsilon = 1e-5 * std::max({e.x, e.y, e.z, 1e-6});
    }
    mBuildSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

RayTracer::~RayTracer() = default;

void* RayTracer::embreeScene() const { return mImpl->scene; }

namespace {
HitRecord record(const RTCRayHit& rh) {
    HitRecord r;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return r;
    r.t = rh.ray.tfar;
    r.geometry = rh.hit.geomID;
    r.primitive = rh.hit.primID;
    r.u = rh.hit.u;
    r.v = rh.hit.v;
    r.ng = {rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z}; // Embree's Ng: cross(v1 − v0, v2 − v0), out of the CCW front
    return r;
}
void prepare(RTCRayHit& rh, const Ray& ray) {
    rh.ray = toRtc(ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}
} // namespace

Hit RayTracer::resolve(const Ray& ray, const HitRecord& rec) const {
    Hit h;
    if (!rec.hit()) return h;
    const GeomInfo& info = mGeoms[rec.geometry];
    const glm::dvec3 org(ray.origin), dir(ray.direction);
    h.t = rec.t;
    h.position = org + double(rec.t) * dir;
    const double u = double(rec.u), v = double(rec.v);
    if (info.kind == GeomKind::Mesh) {
        const Mesh& mesh = mScene.meshes[info.index];
        const glm::uvec3 tri = mesh.triangles[rec.primitive];
        const glm::dvec3 a(mesh.positions[tri.x]), b(mesh.positions[tri.y]), c(mesh.positions[tri.z]);
        h.kind = HitKind::Surface;
        h.mesh = info.index;
        h.triangle = rec.primitive;
        h.material = mesh.materials[rec.primitive];
        h.geometricNormal = glm::normalize(glm::cross(b - a, c - a));
        h.shadingNormal = h.geometricNormal;
        if (!mesh.normals.empty()) {
            const glm::dvec3 n = (1.0 - u - v) * glm::dvec3(mesh.normals[tri.x]) + u * glm::dvec3(mesh.normals[tri.y]) + v * glm::dvec3(mesh.normals[tri.z]);
            const double len = glm::length(n);
            if (len > 0.0) h.shadingNormal = glm::dot(n, h.geometricNormal) >= 0.0 ? n / len : -n / len;
        }
        if (!mesh.uvs.empty())
            h.uv = (1.0 - u - v) * glm::dvec2(mesh.uvs[tri.x]) + u * glm::dvec2(mesh.uvs[tri.y]) + v * glm::dvec2(mesh.uvs[tri.z]);
    } else if (info.kind == GeomKind::SphereLight) {
        const Light& l = mScene.lights[info.index];
        h.kind = HitKind::AreaLight;
        h.light = info.index;
        h.geometricNormal = glm::normalize(h.position - l.center);
        h.shadingNormal = h.geometricNormal;
    } else {
        const Light& l = mScene.lights[info.index];
        h.kind = HitKind::AreaLight;
        h.light = info.index;
        h.geometricNormal = glm::normalize(glm::cross(l.edgeU, l.edgeV));
        h.shadingNormal = h.geometricNormal;
    }
    h.frontFace = glm::dot(dir, h.geometricNormal) < 0.0;
    return h;
}

Hit RayTracer::intersect(const Ray& ray) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    prepare(rh, ray);
    rtcIntersect1(mImpl->scene, &ctx, &rh);
    return resolve(ray, record(rh));
}

namespace {
// Traces `count` rays through Embree's stream interface, `fill(i, rayHit)` setting up ray i.
// One stream call covers up to kChunk rays: Embree forms its packets from the whole stream, so
// larger streams trace faster (a 256-ray chunk measured 1.6× slower than 16k).
template <typename Fill>
void traceStream(RTCScene scene, std::size_t count, std::span<HitRecord> out, const char* who, Fill fill) {
    if (out.size() < count)
        throw InvalidArgument(std::string(who) + ": records: expected " + std::to_string(count) + " slots, got " + std::to_string(out.size()));
    constexpr std::size_t kChunk = 16384;
    thread_local std::vector<RTCRayHit> buf;
    buf.resize(std::min(kChunk, count));
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (std::size_t start = 0; start < count; start += kChunk) {
        const std::size_t n = std::min(kChunk, count - start);
        for (std::size_t i = 0; i < n; ++i) fill(start + i, buf[i]);
        rtcIntersect1M(scene, &ctx, buf.data(), unsigned(n), sizeof(RTCRayHit));
        for (std::size_t i = 0; i < n; ++i) out[start + i] = record(buf[i]);
    }
}
} // namespace

void RayTracer::intersect(std::span<const Ray> rays, std::span<HitRecord> out) const {
    traceStream(mImpl->scene, rays.size(), out, "RayTracer::intersect",
                [&](std::size_t i, RTCRayHit& rh) { prepare(rh, rays[i]); });
}

void RayTracer::intersectFrom(const glm::vec3& origin, std::span<const glm::vec3> dirs, std::span<HitRecord> out) const {
    traceStream(mImpl->scene, dirs.size(), out, "RayTracer::intersectFrom", [&](std::size_t i, RTCRayHit& rh) {
        // Field by field: measurably cheaper than building a Ray and converting it.
        rh.ray.org_x = origin.x;
        rh.ray.org_y = origin.y;
        rh.ray.org_z = origin.z;
        rh.ray.tnear = 0.0f;
        rh.ray.dir_x = dirs[i].x;
        rh.ray.dir_y = dirs[i].y;
        rh.ray.dir_z = dirs[i].z;
        rh.ray.time = 0.0f;
        rh.ray.tfar = std::numeric_limits<float>::infinity();
        rh.ray.mask = 0xffffffffu;
        rh.ray.id = 0;
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    });
}

void RayTracer::intersect(std::span<const Ray> rays, std::span<Hit> hits) const {
    if (hits.size() < rays.size())
        throw InvalidArgument("RayTracer::intersect: hits: expected " + std::to_string(rays.size()) + " slots, got " + std::to_string(hits.size()));
    std::vector<HitRecord> rec(rays.size());
    intersect(rays, rec);
    for (std::size_t i = 0; i < rays.size(); ++i) hits[i] = resolve(rays[i], rec[i]);
}

bool RayTracer::occluded(const Ray& ray) const {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay r = toRtc(ray);
    rtcOccluded1(mImpl->scene, &ctx, &r);
    return r.tfar < 0.0f; // Embree sets tfar = -inf on a hit
}

glm::dvec3 RayTracer::offsetFrom(const glm::dvec3& p, const glm::dvec3& n, const glm::dvec3& dir) const {
    return p + (glm::dot(n, dir) >= 0.0 ? mEpsilon : -mEpsilon) * n;
}

glm::dvec3 RayTracer::albedo(const Hit& hit) const { return mScene.materials[hit.material].albedoAt(hit.uv); }

glm::dvec3 RayTracer::areaLightRadiance(std::uint32_t light, bool frontFace) const {
    const Light& l = mScene.lights[light];
    if (l.type == LightType::Rect && !frontFace && !l.twoSided) return glm::dvec3(0.0);
    return l.radiance;
}

} // namespace nimbus::scene
