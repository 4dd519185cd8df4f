// Local, deformable PRT (nimbus/prt/lobes.h): zonal lobes fitted to each vertex's transfer,
// against the closed form of a zonal transfer, the full transfer, and a rigid rotation.
#include "sphere_transfer.h"

#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/prt/lobe_fit.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <vector>

using namespace nimbus;

namespace {

// A lighting with every coefficient set, per channel a little different.
std::vector<glm::vec3> someLighting(int order) {
    std::vector<glm::vec3> l(std::size_t(order * order));
    for (std::size_t k = 0; k < l.size(); ++k) l[k] = glm::vec3(1.0f / float(k + 1), 0.6f - 0.07f * float(k % 9), 0.2f + 0.05f * float(k % 4));
    l[0] += glm::vec3(3.0f);
    return l;
}

} // namespace

// A sphere's unshadowed transfer is zonal about each normal (ρ/π Â_l Y_lm(n)): one lobe holds
// it, along the normal, and shades as the full transfer does.
// kQuadrature: the transfer's own departure from the zonal closed form (7e-5 of ρ a
// coefficient at order 6, transfer_test), which no lobe can fit: 1e-3 of its norm.
TEST(PrtLobes, OneLobeHoldsAZonalTransferAlongTheNormal) {
    constexpr double kQuadrature = 1e-3;
    const prt::TransferField f = test::sphereTransfer(6, prt::TransferKind::Unshadowed, glm::dvec3(0.8, 0.5, 0.3));
    prt::LobeFitReport rep;
    const prt::LobeTransfer t = prt::fitLobes(f, 1, &rep);
    std::printf("[ measure  ] zonal transfer, one lobe: fit error %.2e mean, %.2e max\n", rep.meanError, rep.maxError);
    EXPECT_LT(rep.maxError, kQuadrature);
    for (std::size_t v = 0; v < t.vertexCount(); ++v) EXPECT_GT(double(t.axes[v].z), 1.0 - 1e-4) << "vertex " << v << ": the axis is the normal";
    const std::vector<glm::vec3> l = someLighting(6);
    std::vector<glm::vec3> full(f.vertexCount()), lobes(f.vertexCount());
    prt::shade(f, l, full);
    prt::shadeLobes(t, {}, l, lobes);
    for (std::size_t v = 0; v < full.size(); ++v)
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(lobes[v][c], full[v][c], 2 * kQuadrature * std::abs(double(full[v][c])) + 1e-5) << "vertex " << v;
}

// On a concave object more lobes fit better (the error never grows with the count), the report
// is the error of what lobeTransferSH gives back, and shading with the lobes is within the fit
// error of shading with the full transfer.
TEST(PrtLobes, MoreLobesFitAConcaveTransferBetter) {
    scene::Scene sc;
    sc.materials.push_back(test::material("object", glm::dvec3(0.6)));
    scene::Mesh bowl = fields::sphereMesh({0, 0, 0}, 1.0, 3), cavity = bowl;
    cavity.triangles.clear();
    cavity.normals.clear();
    for (const glm::uvec3& tri : bowl.triangles) {
        const double y = (double(bowl.positions[tri.x].y) + double(bowl.positions[tri.y].y) + double(bowl.positions[tri.z].y)) / 3.0;
        if (y < 0.3) cavity.triangles.push_back({tri.x, tri.z, tri.y}); // a bowl, facing in
    }
    cavity.materials.assign(cavity.triangles.size(), 0);
    sc.meshes.push_back(cavity);
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o;
    o.order = 4;
    o.kind = prt::TransferKind::Interreflected;
    o.directions = 512;
    const prt::TransferField f = prt::computeTransfer(tracer, o);
    double previous = 1.0;
    for (const int k : {1, 2, 4}) {
        prt::LobeFitReport rep;
        const prt::LobeTransfer t = prt::fitLobes(f, k, &rep);
        std::printf("[ measure  ] bowl, order 4, %d lobes: fit error %.3f mean, %.3f p95, %.3f max (%.2f s)\n", k, rep.meanError, rep.p95Error, rep.maxError,
                    rep.seconds);
        EXPECT_LE(rep.meanError, previous + 1e-9) << k << " lobes";
        EXPECT_LT(rep.meanError, 0.5);
        previous = rep.meanError;
        // The report's error is that of the lobes' SH, measured here on the luminance.
        double meanError = 0.0;
        int counted = 0;
        std::vector<float> sh(16 * 3);
        for (std::size_t v = 0; v < f.vertexCount(); ++v) {
            if (f.normals[v] == glm::vec3(0.0f)) continue;
            prt::lobeTransferSH(t, v, nullptr, sh);
            double r2 = 0.0, n2 = 0.0;
            for (int c = 0; c < 16; ++c) {
                const auto lum = [&](const float* x) { return 0.2126 * double(x[3 * c]) + 0.7152 * double(x[3 * c + 1]) + 0.0722 * double(x[3 * c + 2]); };
                const double want = lum(f.of(v)), got = lum(sh.data());
                r2 += (got - want) * (got - want);
                n2 += want * want;
            }
            meanError += std::sqrt(r2 / n2);
            ++counted;
        }
        EXPECT_NEAR(meanError / counted, rep.meanError, 1e-4) << k << " lobes";
    }
    EXPECT_LT(previous, 0.1) << "four lobes hold a bowl's order-4 transfer to 10%";
}

// A rigid motion is a deformation too: every vertex's frame turned by R, under a lighting L,
// shades as the rest pose under L turned by Rᵀ.
// kRounding: float frames and basis evaluations at different directions: 1e-5 relative.
TEST(PrtLobes, TurnedFramesShadeAsTheLightingTurnedBack) {
    constexpr double kRounding = 1e-5;
    const prt::TransferField f = test::sphereTransfer(4, prt::TransferKind::Unshadowed, glm::dvec3(0.7));
    const prt::LobeTransfer t = prt::fitLobes(f, 2);
    const glm::dmat3 R = sh::rotationAboutAxis(glm::normalize(glm::dvec3(0.4, -0.2, 0.9)), 1.3);
    std::vector<glm::mat3> frames;
    for (const glm::vec3& n : t.normals) frames.push_back(glm::mat3(R * Frame::fromZ(glm::normalize(glm::dvec3(n))).matrix()));
    const std::vector<glm::vec3> l = someLighting(4);
    std::vector<glm::vec3> turned(t.vertexCount()), rest(t.vertexCount());
    prt::shadeLobes(t, frames, l, turned);
    prt::shadeLobes(t, {}, prt::lightingInObjectFrame(l, R), rest);
    for (std::size_t v = 0; v < turned.size(); ++v)
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(turned[v][c], rest[v][c], kRounding * std::max(1.0, std::abs(double(rest[v][c])))) << "vertex " << v;
    EXPECT_THROW(prt::fitLobes(f, 0), InvalidArgument);
    EXPECT_THROW(prt::fitLobes(f, prt::kMaxLobes + 1), InvalidArgument);
    frames.pop_back();
    EXPECT_THROW(prt::shadeLobes(t, frames, l, turned), InvalidArgument);
}

// A real deformation: a corrugated sheet (ridges 0.25 apart, slopes up to 2, so each furrow is
// shadowed by its ridges) bent smoothly over a cylinder through 90°. LDPRT shades the bent
// sheet from its rest-pose lobes turned by each vertex's frame (the bend's local rotation);
// the truth is the transfer recomputed on the bent mesh. The lobes turned with the frames must
// stay within the fit's own error of that truth, and do far better than the rest-pose lobes
// left unturned (what an object without LDPRT shows when it bends).
// kBend: bending a convex sheet changes what a furrow sees only at the far ends of its view
// (the next ridges tilt a little away): measured 0.6% of the mean radiance on top of the fit
// error (1.2%; 2 lobes, order 4, shadowed, 256 directions), against 15.8% for the unturned
// lobes; 2% leaves room for the direction pattern, which turns with the frames differently from
// the recomputed one's.
TEST(PrtLobes, LobesTurnedWithABendFollowTheBentSheetsTransfer) {
    constexpr double kBend = 0.02;
    constexpr int kNx = 96, kNz = 12;
    constexpr double kHalfLength = 2.0, kHalfWidth = 0.3, kBendRadius = 2.0 * kHalfLength / (0.5 * kPi);
    const auto height = [](double x) { return 0.08 * std::sin(2.0 * kPi * x / 0.25); };
    const auto bendAngle = [&](double x) { return x / kBendRadius; };
    // The bend: (x, y, z) → radius R + y at angle x / R about the axis (0, −R, z); its local
    // rotation turns +Y to the radial direction.
    const auto bend = [&](const glm::vec3& p) {
        const double a = bendAngle(double(p.x)), r = kBendRadius + double(p.y);
        return glm::vec3(float(r * std::sin(a)), float(r * std::cos(a) - kBendRadius), p.z);
    };
    const auto bendRotation = [&](double x) {
        const double a = bendAngle(x), c = std::cos(a), s = std::sin(a);
        return glm::dmat3(glm::dvec3(c, -s, 0.0), glm::dvec3(s, c, 0.0), glm::dvec3(0.0, 0.0, 1.0)); // columns: x, y, z turned
    };
    scene::Mesh sheet;
    sheet.name = "sheet";
    for (int i = 0; i <= kNx; ++i)
        for (int k = 0; k <= kNz; ++k) {
            const double x = -kHalfLength + 2.0 * kHalfLength * i / kNx, z = -kHalfWidth + 2.0 * kHalfWidth * k / kNz;
            sheet.positions.push_back(glm::vec3(float(x), float(height(x)), float(z)));
        }
    const auto at = [](int i, int k) { return std::uint32_t(i * (kNz + 1) + k); };
    for (int i = 0; i < kNx; ++i)
        for (int k = 0; k < kNz; ++k) { // facing +Y
            sheet.triangles.push_back({at(i, k), at(i, k + 1), at(i + 1, k)});
            sheet.triangles.push_back({at(i + 1, k), at(i, k + 1), at(i + 1, k + 1)});
        }
    sheet.materials.assign(sheet.triangles.size(), 0);
    scene::Mesh bent = sheet;
    for (glm::vec3& p : bent.positions) p = bend(p);

    prt::TransferOptions o;
    o.order = 4;
    o.kind = prt::TransferKind::Shadowed;
    o.directions = 256;
    const auto transferOf = [&](const scene::Mesh& m) {
        scene::Scene sc;
        sc.materials.push_back(test::material("object", glm::dvec3(0.7)));
        sc.meshes.push_back(m);
        return prt::computeTransfer(scene::RayTracer(sc), o);
    };
    const prt::TransferField rest = transferOf(sheet), truth = transferOf(bent);
    prt::LobeFitReport rep;
    const prt::LobeTransfer lobes = prt::fitLobes(rest, 2, &rep);
    std::vector<glm::mat3> frames;
    for (std::size_t v = 0; v < lobes.vertexCount(); ++v)
        frames.push_back(glm::mat3(bendRotation(double(sheet.positions[v].x)) * Frame::fromZ(glm::normalize(glm::dvec3(lobes.normals[v]))).matrix()));

    // A sky lit from one side (a cosine lobe about (1, 1, 0)/√2, a tenth of it as ambient):
    // where the bend turns a vertex matters.
    std::vector<glm::vec3> l(16);
    const std::vector<double> y = sh::evalBasis(4, glm::normalize(glm::dvec3(1.0, 1.0, 0.0)));
    for (int band = 0, k = 0; band < 4; ++band)
        for (int m = -band; m <= band; ++m, ++k) l[std::size_t(k)] = glm::vec3(float(sh::clampedCosineCoefficient(band) / kPi * y[std::size_t(k)]));
    l[0] += glm::vec3(float(0.1 * std::sqrt(4.0 * kPi)));
    const std::size_t n = rest.vertexCount();
    std::vector<glm::vec3> restFull(n), restLobes(n), truthFull(n), turned(n), unturned(n);
    prt::shade(rest, l, restFull);
    prt::shadeLobes(lobes, {}, l, restLobes);
    prt::shade(truth, l, truthFull);
    prt::shadeLobes(lobes, frames, l, turned);
    prt::shadeLobes(lobes, {}, l, unturned);
    // Mean absolute difference of the luminance, of the mean luminance of the reference.
    const auto error = [&](const std::vector<glm::vec3>& got, const std::vector<glm::vec3>& want) {
        double diff = 0.0, sum = 0.0;
        for (std::size_t v = 0; v < n; ++v) {
            const auto lum = [](const glm::vec3& c) { return 0.2126 * double(c.x) + 0.7152 * double(c.y) + 0.0722 * double(c.z); };
            diff += std::abs(lum(got[v]) - lum(want[v]));
            sum += std::abs(lum(want[v]));
        }
        return diff / sum;
    };
    const double fit = error(restLobes, restFull), followed = error(turned, truthFull), ignored = error(unturned, truthFull);
    std::printf("[ measure  ] bent sheet, 2 lobes, order 4: fit %.4f at rest; bent: lobes turned %.4f, unturned %.4f (of the mean radiance)\n", fit,
                followed, ignored);
    EXPECT_LT(fit, 0.1) << "two lobes hold a furrow's shadowed transfer";
    EXPECT_LT(followed, fit + kBend);
    EXPECT_LT(followed, 0.25 * ignored) << "turning the lobes with the bend is what LDPRT is for";
}

// The packed layout shades as the per-vertex reference: at rest and under turned frames, at
// orders with the hard-coded basis (3, 5) and the lanes' recurrence (6, 8), with a last block that is
// not full and a vertex without a normal (which gives zero).
// kFloat: both sum the same float products in a different order (and the reference turns the
// axis in a different association): 1e-5 of the radiance's scale.
TEST(PrtLobes, PackedLobesShadeAsTheReference) {
    constexpr double kFloat = 1e-5;
    for (const int order : {3, 5, 6, 8}) {
        prt::TransferField f = test::sphereTransfer(order, prt::TransferKind::Unshadowed, glm::dvec3(0.7, 0.5, 0.3), 1); // 42 vertices
        prt::LobeTransfer t = prt::fitLobes(f, 3);
        t.normals[5] = glm::vec3(0.0f);
        const prt::PackedLobes p = prt::packLobes(t);
        ASSERT_EQ(p.vertices, f.vertexCount());
        const glm::dmat3 R = sh::rotationAboutAxis(glm::normalize(glm::dvec3(-0.3, 0.8, 0.2)), 0.9);
        std::vector<glm::mat3> frames;
        for (std::size_t v = 0; v < t.vertexCount(); ++v)
            frames.push_back(glm::mat3(R * Frame::fromZ(glm::normalize(glm::dvec3(f.normals[v]))).matrix()));
        const std::vector<glm::vec3> l = someLighting(order);
        for (const bool turned : {false, true}) {
            std::vector<glm::vec3> want(t.vertexCount()), got(t.vertexCount(), glm::vec3(-1.0f));
            prt::shadeLobes(t, turned ? std::span<const glm::mat3>(frames) : std::span<const glm::mat3>(), l, want);
            prt::shadeLobes(p, turned ? std::span<const glm::mat3>(frames) : std::span<const glm::mat3>(), l, got);
            double scale = 0.0;
            for (const glm::vec3& w : want) scale = std::max(scale, double(std::abs(w.x)));
            for (std::size_t v = 0; v < want.size(); ++v)
                for (int c = 0; c < 3; ++c)
                    ASSERT_NEAR(got[v][c], want[v][c], kFloat * scale) << "order " << order << (turned ? ", turned" : ", at rest") << ", vertex " << v;
            EXPECT_EQ(got[5], glm::vec3(0.0f)) << "no normal: no light";
        }
    }
    prt::LobeTransfer bad = prt::fitLobes(test::sphereTransfer(3, prt::TransferKind::Unshadowed, glm::dvec3(0.5), 0), 1);
    bad.axes.pop_back();
    EXPECT_THROW(prt::packLobes(bad), InvalidArgument);
}
