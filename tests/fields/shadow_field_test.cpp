// Shadow fields: the shells' interpolation, a sphere's occlusion field against the closed-form
// SH of its cap, exp* against its algebra, lights against their closed forms, soft shadows
// against the ray-traced reference (both paths), the extremes (inside a blocker, at the
// influence radius, grazing normals, 100 blockers), determinism and the file.
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/fields/shadow_field.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/reference/path_tracer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>

using namespace nimbus;

namespace {

const double kUnitDC = 2.0 * std::sqrt(kPi);

std::vector<double> capSH(int order, const glm::dvec3& axis, double alpha) {
    std::vector<double> c = sh::discSH(order, axis, alpha);
    const double s = std::sin(alpha);
    for (double& v : c) v *= kPi * s * s; // disc of irradiance 1 → indicator of the cap
    return c;
}

double l2(std::span<const double> a, std::span<const double> b) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
    return std::sqrt(s);
}

const fields::OcclusionField& unitSphereField(int order) {
    static std::map<int, fields::OcclusionField> cache;
    auto it = cache.find(order);
    if (it != cache.end()) return it->second;
    fields::OcclusionFieldOptions o;
    o.order = order;
    o.shells = 16;
    o.resolution = 8;
    o.rays = 1024;
    return cache[order] = fields::OcclusionField::bake(fields::sphereMesh(glm::dvec3(0.0), 1.0, 4), o);
}

scene::Light sphereLight(const glm::dvec3& c, double radius, const glm::dvec3& radiance) {
    scene::Light l;
    l.type = scene::LightType::Sphere;
    l.name = "lamp";
    l.center = c;
    l.radius = radius;
    l.radiance = radiance;
    return l;
}

} // namespace

// Taps: weights sum to one between and inside the shells; past the outermost shell the OOF
// fades linearly to zero at the influence radius and the SRF falls off as 1/r².
TEST(ShellLayout, TapsInterpolateAndFade) {
    fields::ShellLayout L;
    L.resolution = 4;
    L.radii = fields::ShellLayout::geometricRadii(5, 0.5, 8.0);
    const glm::dvec3 dir = glm::normalize(glm::dvec3(0.3, -0.8, 0.52));
    auto sum = [](const fields::ShellLayout::Taps& t) {
        double s = 0.0;
        for (int k = 0; k < t.count; ++k) s += t.weight[std::size_t(k)];
        return s;
    };
    for (double r : {0.1, 0.5, 0.7, 1.0, 2.9, 7.99})
        EXPECT_NEAR(sum(L.taps(r * dir, true)), 1.0, 1e-12) << r;
    const double infl = L.influenceRadius();
    EXPECT_NEAR(infl, 16.0, 1e-12); // ratio 2 between shells
    EXPECT_NEAR(L.radii[1], 1.0, 1e-12);
    EXPECT_NEAR(sum(L.taps(12.0 * dir, true)), 0.5, 1e-12);
    EXPECT_EQ(L.taps(16.5 * dir, true).count, 0);
    EXPECT_NEAR(sum(L.taps(16.0 * dir, false)), 0.25, 1e-12);
    // A sample point itself has weight one.
    const std::size_t s = L.index(2, 3, 1, 2);
    const fields::ShellLayout::Taps t = L.taps(L.samplePoint(s), true);
    double at = 0.0;
    for (int k = 0; k < t.count; ++k)
        if (t.sample[std::size_t(k)] == s) at = t.weight[std::size_t(k)];
    EXPECT_NEAR(at, 1.0, 1e-9);
}

// A sphere of radius 1 seen from distance d occludes the cap of half-angle asin(1/d), whose
// SH is closed-form. The field's error has three sources: the icosphere is inscribed (its
// faces sit up to 1.2e-3 inside the sphere at 4 subdivisions), the 1024 rays of each sample,
// and the interpolation between shells and texels. kCapSH bounds the measured L2 error of
// the coefficient vector relative to that of the cap at every order.
TEST(OcclusionField, SphereIsItsCap) {
    for (int order : {4, 6}) {
        const fields::OcclusionField& f = unitSphereField(order);
        SplitMix64 rng(7);
        double worst = 0.0;
        for (int k = 0; k < 40; ++k) {
            const glm::dvec3 dir = uniformSphereDirection(rng);
            const double d = 1.1 + 6.0 * rng.uniform();
            std::vector<double> o(std::size_t(order * order));
            f.occlusion(d * dir, o);
            const std::vector<double> want = capSH(order, -dir, std::asin(1.0 / d));
            double norm = 0.0;
            for (double v : want) norm += v * v;
            worst = std::max(worst, l2(o, want) / std::sqrt(norm));
        }
        std::printf("order %d: worst relative L2 %.4f\n", order, worst);
        EXPECT_LT(worst, 0.05) << order;
    }
}

// A sphere light's SRF against the closed form between its sample points, and the light's
// irradiance on a surface facing it, π L sin²α, up to the truncation of the clamped cosine
// at the order (kTruncation: 3.1% at order 6 for a small disc, measured 2.8%).
TEST(SourceField, SphereLightMatchesClosedForm) {
    const scene::Light light = sphereLight({0, 3, 0}, 0.5, {10, 20, 30});
    const fields::SourceField f = fields::SourceField::bake(light, 6, 12, 8, 20.0);
    SplitMix64 rng(3);
    double worst = 0.0;
    for (int k = 0; k < 30; ++k) {
        const glm::dvec3 p = light.center + (0.7 + 12.0 * rng.uniform()) * uniformSphereDirection(rng);
        const sh::RadianceSH a = f.radiance(p), b = fields::localLightSH(light, p, 6);
        double err = 0.0, norm = 0.0;
        for (std::size_t i = 0; i < a.size(); ++i) {
            err += glm::dot(a[i] - b[i], a[i] - b[i]);
            norm += glm::dot(b[i], b[i]);
        }
        worst = std::max(worst, std::sqrt(err / norm));
    }
    std::printf("SRF worst relative %.4f\n", worst);
    EXPECT_LT(worst, 0.05);
    const fields::ShadowScene none(6, {}, {{&f, glm::dvec3(0.0)}}, sh::RadianceSH(6));
    const glm::dvec3 x(0.0, 0.0, 0.0);
    const double sinA = 0.5 / 3.0;
    const glm::dvec3 want = light.radiance * (kPi * sinA * sinA);
    const glm::dvec3 got = none.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Product);
    std::printf("facing %.5f vs %.5f\n", got.x, want.x);
    EXPECT_NEAR(got.x / want.x, 1.0, 0.05);
}

// Nothing to block: a uniform sky L gives E = π L (the clamped cosine's DC is exact), and a
// blocker beyond its influence radius changes nothing.
TEST(ShadowScene, UniformSkyGivesPiL) {
    sh::RadianceSH sky(4);
    sky[0] = glm::dvec3(2.0) * kUnitDC;
    const fields::OcclusionField& f = unitSphereField(4);
    fields::Placement far;
    far.translation = {100, 0, 0};
    const fields::ShadowScene s(4, {{&f, far}}, {}, sky);
    for (auto method : {fields::ShadowMethod::Product, fields::ShadowMethod::Exponentiation}) {
        const glm::dvec3 e = s.irradiance({0, 0, 0}, glm::normalize(glm::dvec3(0.3, 1, 0.2)), method);
        EXPECT_NEAR(e.x, 2.0 * kPi, 1e-12);
    }
}

namespace {

// A sphere blocker (radius 0.6 at height 1.6) over the plane y = 0, a sphere light and a
// uniform sky; the scene the reference integrator ray-traces (blocker black, direct light).
struct SphereShadowCase {
    int order;
    scene::Light light;
    fields::Placement at;
    scene::Scene ref;
    fields::SourceField srf;
    explicit SphereShadowCase(int n, double lightRadius) : order(n), light(sphereLight({0.5, 5.0, 0.0}, lightRadius, glm::dvec3(30.0 * 0.36 / (lightRadius * lightRadius)))) {
        at.translation = {0, 1.6, 0};
        at.scale = 0.6;
        ref.materials.push_back(scene::Material{"black", glm::dvec3(0.0), glm::dvec3(0.0), nullptr, ""});
        ref.meshes.push_back(fields::placeMesh(fields::sphereMesh(glm::dvec3(0.0), 1.0, 4), at));
        ref.meshes.back().materials.assign(ref.meshes.back().triangles.size(), 0);
        ref.lights.push_back(light);
        ref.environment.type = scene::EnvironmentType::Constant;
        ref.environment.radiance = glm::dvec3(1.0);
        srf = fields::SourceField::bake(light, n, 12, 8, 30.0);
    }
    fields::ShadowScene shadows() const {
        return fields::ShadowScene(order, {{&unitSphereField(order), at}}, {{&srf, glm::dvec3(0.0)}}, fields::distantLightSH(ref, order));
    }
};

} // namespace

// The fields against the ideal order-n answer: the same triple products applied to the SH of
// the ray-traced visibility at the receiver (a 64-node product rule, 8,192 rays), so that SH
// truncation, common to both, cancels and what is left is the fields' own error (sampling,
// the shells, interpolation, rotation). kFieldError: the sphere's OOF is within 4% of its cap
// (SphereIsItsCap) and the shadow is a fraction of the light; measured 0.9% of the
// unshadowed irradiance at order 6.
TEST(ShadowScene, FieldsMatchTheIdealProduct) {
    constexpr double kFieldError = 0.02;
    const int n = 6;
    const SphereShadowCase c(n, 0.6);
    const fields::ShadowScene s = c.shadows();
    const scene::RayTracer tracer(c.ref);
    const sh::TripleProduct P(n);
    const sh::SphereQuadrature q = sh::sphereQuadrature(64);
    std::vector<glm::vec3> dirs;
    for (const glm::dvec3& d : q.dirs) dirs.emplace_back(d);
    std::vector<scene::HitRecord> hits(dirs.size());
    double worst = 0.0, unshadowed = 0.0;
    for (int k = 0; k <= 20; ++k) {
        const glm::dvec3 x(-3.0 + 0.3 * k, 0.0, 0.2), up(0, 1, 0);
        tracer.intersectFrom(glm::vec3(x), dirs, hits);
        std::vector<double> V(36, 0.0), y(36), w(36);
        for (std::size_t r = 0; r < dirs.size(); ++r) {
            if (hits[r].hit() && tracer.classify(dirs[r], hits[r]).kind == scene::HitKind::Surface) continue;
            sh::evalBasis(n, q.dirs[r], y);
            for (int i = 0; i < 36; ++i) V[std::size_t(i)] += q.weights[r] * y[std::size_t(i)];
        }
        P.multiply(V, fields::cosineTransfer(n, up), w);
        sh::RadianceSH L = fields::localLightSH(c.light, x, n);
        const sh::RadianceSH D = fields::distantLightSH(c.ref, n);
        double ideal = 0.0;
        for (int i = 0; i < 36; ++i) ideal += (L[std::size_t(i)].x + D[std::size_t(i)].x) * w[std::size_t(i)];
        const double got = s.irradiance(x, up, fields::ShadowMethod::Product).x;
        if (k == 0) unshadowed = ideal;
        worst = std::max(worst, std::abs(got - ideal));
    }
    std::printf("fields vs ideal order-%d product: worst %.4f of %.4f\n", n, worst / unshadowed, unshadowed);
    EXPECT_LT(worst / unshadowed, kFieldError);
}

// Soft shadows against the reference integrator (direct light only, ray-traced visibility of
// the same icosphere; 32k paths, standard error < 0.3%), for the lamp alone and for the sky
// alone (a sphere light in the reference also hides the sky behind it, which shadow fields
// do not model, so the two are compared apart). Here SH truncation shows: an order-n product
// cannot resolve a shadow edge sharper than about π/n — at order 6 a lamp of angular radius
// 24° misses its umbra by 20% of the brightest irradiance — so shadow fields are for large,
// low-frequency lights, and the lamp here is one (radius 3 at 5 m, 37°). kTruncation, 8% of
// the brightest irradiance on the line at order 6, bounds the worst point (measured 4.4%
// product, 5.5% exponentiation for the lamp; 0.2% and 0.5% for the sky).
TEST(ShadowScene, SoftShadowAgainstReference) {
    constexpr double kTruncation = 0.08;
    for (int which = 0; which < 2; ++which) {
        SphereShadowCase c(6, 3.0);
        if (which == 0) c.ref.environment.type = scene::EnvironmentType::None;
        const fields::ShadowScene s = which == 0 ? c.shadows()
                                                 : fields::ShadowScene(6, {{&unitSphereField(6), c.at}}, {}, fields::distantLightSH(c.ref, 6));
        if (which == 1) c.ref.lights.clear();
        const scene::RayTracer tracer(c.ref);
        reference::ReferenceOptions ro;
        ro.samples = 1 << 15;
        ro.maxBounces = 0;
        double worstP = 0.0, worstE = 0.0, brightest = 0.0, darkest = 1e300;
        for (int k = 0; k <= 20; ++k) {
            const glm::dvec3 x(-3.0 + 0.3 * k, 0.0, 0.2);
            const double e = reference::irradiance(tracer, x, {0, 1, 0}, ro).mean.x;
            const double p = s.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Product).x;
            const double q = s.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Exponentiation).x;
            brightest = std::max(brightest, e);
            darkest = std::min(darkest, e);
            worstP = std::max(worstP, std::abs(p - e));
            worstE = std::max(worstE, std::abs(q - e));
        }
        std::printf("%s vs reference: worst product %.4f exp %.4f of %.4f (darkest %.4f)\n", which == 0 ? "lamp" : "sky", worstP / brightest,
                    worstE / brightest, brightest, darkest);
        EXPECT_LT(darkest, 0.9 * brightest) << which; // there is a shadow to get right
        EXPECT_LT(worstP / brightest, kTruncation) << which;
        EXPECT_LT(worstE / brightest, kTruncation) << which;
    }
}

// The extremes: a receiver at the centre of a blocker and inside its bounding sphere, at
// grazing normals, across the influence radius, and under 100 overlapping blockers (tori and
// spheres, rotated and scaled) — no NaN, no light created (E ≤ the unshadowed E, up to the
// ringing of the truncated products, kRinging), no negative light before the clamp beyond
// kRinging, and no step at the influence radius beyond kStep.
TEST(ShadowScene, ExtremesStayBounded) {
    constexpr double kRinging = 0.05; // of the unshadowed irradiance; order-4 products ring by a few percent
    constexpr double kStep = 0.01;    // the OOF fades linearly over its last shell step
    const int n = 4;
    const fields::OcclusionField& sphere = unitSphereField(n);
    fields::OcclusionFieldOptions o;
    o.order = n;
    o.shells = 8;
    o.resolution = 6;
    o.rays = 256;
    const fields::OcclusionField torus = fields::OcclusionField::bake(fields::torusMesh(glm::dvec3(0.0), 0.7, 0.3, 32, 12), o);
    const scene::Light light = sphereLight({0.0, 6.0, 0.0}, 2.0, glm::dvec3(5.0));
    const fields::SourceField srf = fields::SourceField::bake(light, n, 12, 8, 40.0);
    scene::Scene sky;
    sky.environment.type = scene::EnvironmentType::Constant;
    sky.environment.radiance = glm::dvec3(1.0);
    const sh::RadianceSH distant = fields::distantLightSH(sky, n);
    const fields::ShadowScene open(n, {}, {{&srf, glm::dvec3(0.0)}}, distant);

    std::vector<fields::ShadowBlocker> many;
    SplitMix64 rng(11);
    for (int b = 0; b < 100; ++b) {
        fields::Placement p;
        p.rotation = sh::rotationAboutAxis(uniformSphereDirection(rng), 6.0 * rng.uniform());
        p.scale = 0.15 + 0.35 * rng.uniform();
        p.translation = {-3.0 + 6.0 * rng.uniform(), 0.2 + 2.0 * rng.uniform(), -3.0 + 6.0 * rng.uniform()};
        many.push_back({b % 2 ? &sphere : &torus, p});
    }
    const fields::ShadowScene crowd(n, many, {{&srf, glm::dvec3(0.0)}}, distant);
    fields::Placement one;
    one.translation = {0.0, 1.0, 0.0};
    const fields::ShadowScene single(n, {{&sphere, one}}, {{&srf, glm::dvec3(0.0)}}, distant);

    double lowest = 1e300, highest = -1e300;
    auto check = [&](const fields::ShadowScene& s, const glm::dvec3& x, const glm::dvec3& nrm, const char* what) {
        const double e0 = open.irradiance(x, nrm, fields::ShadowMethod::Product).x;
        for (auto m : {fields::ShadowMethod::Product, fields::ShadowMethod::Exponentiation}) {
            glm::dvec3 raw;
            const glm::dvec3 e = s.irradiance(x, nrm, m, &raw);
            ASSERT_TRUE(std::isfinite(raw.x) && std::isfinite(raw.y) && std::isfinite(raw.z)) << what;
            EXPECT_GE(e.x, 0.0) << what;
            EXPECT_GE(raw.x, -kRinging * e0) << what << " at " << x.x << "," << x.y << "," << x.z;
            lowest = std::min(lowest, raw.x / e0);
            highest = std::max(highest, raw.x / e0);
            EXPECT_LE(raw.x, e0 * (1.0 + kRinging) + 1e-9) << what << " at " << x.x << "," << x.y << "," << x.z;
        }
    };
    check(single, {0.0, 1.0, 0.0}, {0, 1, 0}, "centre of the blocker");
    check(single, {0.3, 1.2, -0.2}, {1, 0, 0}, "inside the blocker");
    check(single, {0.9, 1.4, 0.0}, glm::normalize(glm::dvec3(1, 0.1, 0)), "inside the bounding sphere");
    for (double grazing : {0.0, 1e-6, 1e-3})
        check(single, {0.4, 0.0, 0.1}, glm::normalize(glm::dvec3(1.0, grazing, 0.0)), "grazing normal");
    for (int k = 0; k < 200; ++k) {
        const glm::dvec3 x(-3.0 + 6.0 * rng.uniform(), 0.0, -3.0 + 6.0 * rng.uniform());
        check(crowd, x, {0, 1, 0}, "100 blockers");
    }
    std::printf("raw E / unshadowed E: %.4f to %.4f\n", lowest, highest);
    EXPECT_GT(crowd.blockersNear({0.0, 0.0, 0.0}), 30); // the crowd does overlap
    // Across the influence radius: continuous to within kStep.
    const double infl = sphere.layout().influenceRadius();
    for (auto m : {fields::ShadowMethod::Product, fields::ShadowMethod::Exponentiation}) {
        const glm::dvec3 dir = glm::normalize(glm::dvec3(1.0, -0.3, 0.4));
        const double in = single.irradiance(one.translation + (infl - 1e-6) * dir, {0, 1, 0}, m).x;
        const double out = single.irradiance(one.translation + (infl + 1e-6) * dir, {0, 1, 0}, m).x;
        EXPECT_LT(std::abs(in - out), kStep * out);
        std::printf("step at the influence radius %.2e\n", std::abs(in - out) / out);
    }
    // Exponentiation against the products under the crowd: the two paths differ (truncation
    // compounds differently), but stay close (measured, printed; kPaths).
    constexpr double kPaths = 0.1;
    double worst = 0.0;
    for (int k = 0; k < 50; ++k) {
        const glm::dvec3 x(-2.0 + 4.0 * rng.uniform(), 0.0, -2.0 + 4.0 * rng.uniform());
        const double p = crowd.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Product).x;
        const double q = crowd.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Exponentiation).x;
        worst = std::max(worst, std::abs(p - q) / open.irradiance(x, {0, 1, 0}, fields::ShadowMethod::Product).x);
    }
    std::printf("100 blockers: product vs exponentiation worst %.4f of the unshadowed\n", worst);
    EXPECT_LT(worst, kPaths);
}

// Same inputs, same field bit for bit, whatever the thread count; and the file round trip.
TEST(OcclusionField, DeterministicAndFileRoundTrip) {
    fields::OcclusionFieldOptions o;
    o.order = 4;
    o.shells = 6;
    o.resolution = 4;
    o.rays = 128;
    const scene::Mesh mesh = fields::torusMesh(glm::dvec3(0.1, 0.2, 0.3), 0.7, 0.3, 24, 12);
    fields::OcclusionField a, b;
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        a = fields::OcclusionField::bake(mesh, o);
    }
    b = fields::OcclusionField::bake(mesh, o);
    ASSERT_EQ(a.occlusionSamples().size(), b.occlusionSamples().size());
    EXPECT_EQ(std::memcmp(a.occlusionSamples().data(), b.occlusionSamples().data(), a.occlusionSamples().size() * sizeof(float)), 0);
    EXPECT_EQ(std::memcmp(a.logSamples().data(), b.logSamples().data(), a.logSamples().size() * sizeof(float)), 0);

    const auto dir = test::scratchDir("shadow_field_file");
    const auto file = dir / "torus.nsof";
    a.write(file);
    const fields::OcclusionField c = fields::OcclusionField::read(file);
    EXPECT_EQ(c.order(), 4);
    EXPECT_EQ(c.layout().radii, a.layout().radii);
    EXPECT_EQ(c.occlusionSamples(), a.occlusionSamples());
    EXPECT_EQ(c.logSamples(), a.logSamples());
    std::vector<double> x(16), y(16);
    a.occlusion({0.5, 1.0, -0.4}, x);
    c.occlusion({0.5, 1.0, -0.4}, y);
    EXPECT_EQ(x, y);

    auto expectError = [&](const std::filesystem::path& f, const std::string& needle) {
        try {
            (void)fields::OcclusionField::read(f);
            ADD_FAILURE() << "no error for " << f;
        } catch (const FileError& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find(f.filename().string()), std::string::npos) << m;
            EXPECT_NE(m.find(needle), std::string::npos) << m;
        }
    };
    expectError(dir / "missing.nsof", "cannot open");
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(dir / "short.nsof", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    expectError(dir / "short.nsof", "size");
    std::string flipped = bytes;
    flipped[bytes.size() / 2] = char(flipped[bytes.size() / 2] ^ 0x40);
    std::ofstream(dir / "flipped.nsof", std::ios::binary) << flipped;
    expectError(dir / "flipped.nsof", "checksum");
    std::string magic = bytes;
    magic[0] = 'X';
    std::ofstream(dir / "magic.nsof", std::ios::binary) << magic;
    expectError(dir / "magic.nsof", "magic");
}

// Bad options and mismatched orders are refused with the field named.
TEST(ShadowScene, RefusesBadInput) {
    fields::OcclusionFieldOptions o;
    o.order = 9;
    const scene::Mesh mesh = fields::sphereMesh(glm::dvec3(0.0), 1.0, 1);
    EXPECT_THROW((void)fields::OcclusionField::bake(mesh, o), InvalidArgument);
    o.order = 4;
    o.shells = 0;
    EXPECT_THROW((void)fields::OcclusionField::bake(mesh, o), InvalidArgument);
    o.shells = 4;
    EXPECT_THROW((void)fields::OcclusionField::bake(scene::Mesh{}, o), InvalidArgument);
    scene::Light sun;
    sun.type = scene::LightType::Directional;
    EXPECT_THROW((void)fields::SourceField::bake(sun, 4, 4, 4, 10.0), InvalidArgument);
    const fields::OcclusionField& f6 = unitSphereField(6);
    EXPECT_THROW(fields::ShadowScene(4, {{&f6, fields::Placement{}}}, {}, sh::RadianceSH(4)), InvalidArgument);
    fields::Placement mirrored;
    mirrored.rotation = glm::dmat3(-1.0, 0, 0, 0, 1, 0, 0, 0, 1);
    EXPECT_THROW(fields::ShadowScene(6, {{&f6, mirrored}}, {}, sh::RadianceSH(6)), InvalidArgument);
}
