// Rigid-object PRT (nimbus/prt/transfer.h) against closed forms: a sphere's unshadowed
// transfer is the clamped cosine's SH; a convex object shadows and reflects nothing onto
// itself; the floor of a square pit sees its opening's view factor; interreflection adds
// light, converges, and says when its cap stops it.
#include "scene_builders.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

using namespace nimbus;

namespace {

constexpr double kY00 = 0.282094791773878; // 1 / √(4π)

scene::Scene objectScene(scene::Mesh mesh, glm::dvec3 albedo) {
    scene::Scene sc;
    sc.materials.push_back(test::material("object", albedo));
    mesh.materials.assign(mesh.triangles.size(), 0);
    sc.meshes.push_back(std::move(mesh));
    return sc;
}

// A square pit: the floor [−1, 1]² at y = 0 as four triangles about a centre vertex (index 0,
// normal +Y), and four walls of height `h` facing in, each its own four vertices; open at the top.
scene::Mesh pitMesh(double h) {
    scene::Mesh m;
    m.name = "pit";
    const glm::vec3 corner[4] = {{-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}};
    m.positions.push_back({0, 0, 0});
    for (const glm::vec3& c : corner) m.positions.push_back(c);
    for (unsigned i = 0; i < 4; ++i) m.triangles.push_back({0, 1 + (i + 1) % 4, 1 + i}); // up: (c_{i+1} − 0) × (c_i − 0) points +Y
    for (unsigned i = 0; i < 4; ++i) {
        const unsigned b = unsigned(m.positions.size());
        const glm::vec3 a = corner[i], c = corner[(i + 1) % 4], up(0.0f, float(h), 0.0f);
        m.positions.insert(m.positions.end(), {a, c, c + up, a + up});
        m.triangles.push_back({b, b + 1, b + 2}); // facing the pit's inside: (c − a) × up
        m.triangles.push_back({b, b + 2, b + 3});
    }
    return m;
}

prt::TransferOptions options(int order, int directions, prt::TransferKind kind) {
    prt::TransferOptions o;
    o.order = order;
    o.directions = directions;
    o.kind = kind;
    return o;
}

// The same pit welded: 9 vertices, each floor corner and rim corner shared by its triangles
// (so its normal leans into the pit and it sits on two walls' planes).
scene::Mesh weldedPitMesh(double h) {
    scene::Mesh m;
    m.name = "welded pit";
    const float y = float(h);
    m.positions = {{0, 0, 0}, {-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}, {-1, y, -1}, {1, y, -1}, {1, y, 1}, {-1, y, 1}};
    for (unsigned i = 0; i < 4; ++i) {
        const unsigned a = 1 + i, b = 1 + (i + 1) % 4;
        m.triangles.push_back({0, b, a});           // floor, up
        m.triangles.push_back({a, b, b + 4});       // wall, facing in
        m.triangles.push_back({a, b + 4, a + 4});
    }
    return m;
}

// The view factor from a differential area to a parallel rectangle a × b at height c above
// one of its corners (Howell's catalogue, C-11).
double cornerViewFactor(double a, double b, double c) {
    const double A = a / c, B = b / c;
    return (A / std::sqrt(1 + A * A) * std::atan(B / std::sqrt(1 + A * A)) + B / std::sqrt(1 + B * B) * std::atan(A / std::sqrt(1 + B * B))) / (2 * kPi);
}

} // namespace

// Unshadowed: T_k = ρ/π Â_l Y_k(n) at every vertex of a sphere, at orders 3 and 6.
// kQuadrature: the hemisphere's 1,024 Fibonacci directions integrate the smooth cos·Y_k to
// within 2e-5 (order 3) and 7e-5 (order 6) of ρ here, measured; 1e-3 of ρ leaves margin for
// other meshes and still catches a wrong band factor (Â₁/π = 2/3 against Â₂/π = 1/4, a
// difference of 0.4 ρ Y) or a wrong normal.
TEST(Prt, SphereUnshadowedTransferIsTheClampedCosine) {
    constexpr double kQuadrature = 1e-3;
    const glm::dvec3 albedo(0.8, 0.5, 0.2);
    const scene::Scene sc = objectScene(fields::sphereMesh({0, 0, 0}, 1.0, 3), albedo);
    const scene::RayTracer tracer(sc);
    for (const int order : {3, 6}) {
        prt::TransferOptions o;
        o.order = order;
        o.kind = prt::TransferKind::Unshadowed;
        const prt::TransferField t = prt::computeTransfer(tracer, o);
        ASSERT_EQ(t.vertexCount(), sc.meshes[0].positions.size());
        const int n = order * order;
        const std::size_t coefficients = std::size_t(n);
        std::vector<double> y(coefficients);
        double worst = 0.0;
        for (std::size_t v = 0; v < t.vertexCount(); ++v) {
            sh::evalBasis(order, glm::dvec3(t.normals[v]), y);
            for (int k = 0; k < n; ++k)
                for (int c = 0; c < 3; ++c) {
                    const double want = albedo[c] / kPi * sh::clampedCosineCoefficient(sh::bandOf(k)) * y[std::size_t(k)];
                    worst = std::max(worst, std::abs(double(t.of(v)[3 * k + c]) - want) / albedo[c]);
                }
        }
        std::printf("[ measure  ] sphere, order %d, 1024 directions: largest error %.2e of the albedo\n", order, worst);
        EXPECT_LE(worst, kQuadrature) << "order " << order;
    }
}

// A convex object blocks none of a vertex's hemisphere (its normal is within its faces'
// normal cone) and sends itself no light: shadowed and interreflected transfer are the
// unshadowed one, bit for bit, and the interreflection converges in one bounce.
TEST(Prt, ConvexObjectShadowsAndReflectsNothingOntoItself) {
    const scene::Scene sc = objectScene(fields::sphereMesh({0.3, -0.2, 0.1}, 0.7, 2), {0.9, 0.9, 0.9});
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o = options(4, 256, prt::TransferKind::Unshadowed);
    const prt::TransferField u = prt::computeTransfer(tracer, o);
    o.kind = prt::TransferKind::Shadowed;
    const prt::TransferField s = prt::computeTransfer(tracer, o);
    o.kind = prt::TransferKind::Interreflected;
    const prt::TransferField r = prt::computeTransfer(tracer, o);
    EXPECT_EQ(s.transfer, u.transfer);
    EXPECT_EQ(r.transfer, u.transfer);
    EXPECT_TRUE(r.converged);
    EXPECT_EQ(r.bounces, 1);
    EXPECT_EQ(r.lastChange, 0.0);
}

// The centre of a square pit's floor sees the sky through its opening only: shadowed
// T₀₀ = ρ Y₀₀ F, F the opening's view factor (four corner rectangles 1 × 1 at height h), and
// by symmetry the x and z L1 terms vanish. kQuadrature: the visibility's edge makes the
// quadrature error grow as the opening shrinks (fewer of the 16,384 directions see it: 12%
// of them at h = 3); measured 2e-5, 6e-4 and 3e-3 of T₀₀ at h = 0.25, 1, 3. 1e-2 leaves margin
// and still separates h = 1 from h = 1.05 (F 2.6% apart).
TEST(Prt, PitFloorSeesItsOpeningsViewFactor) {
    constexpr double kQuadrature = 1e-2;
    for (const double h : {0.25, 1.0, 3.0}) {
        const double rho = 0.6;
        const scene::Scene sc = objectScene(pitMesh(h), {rho, rho, rho});
        const scene::RayTracer tracer(sc);
        prt::TransferOptions o;
        o.order = 3;
        o.directions = 16384;
        const prt::TransferField t = prt::computeTransfer(tracer, o);
        ASSERT_NEAR(double(t.normals[0].y), 1.0, 1e-6);
        const double F = 4 * cornerViewFactor(1.0, 1.0, h), want = rho * kY00 * F;
        const double got = t.of(0)[0];
        std::printf("[ measure  ] pit h = %.2f: T00 %.6f, closed form %.6f (F = %.4f), error %.2e\n", h, got, want, F, std::abs(got - want) / want);
        EXPECT_NEAR(got, want, kQuadrature * want) << "h " << h;
        for (const int k : {2, 3}) EXPECT_NEAR(double(t.of(0)[3 * k]), 0.0, kQuadrature * want) << "the z or x L1 term, h " << h;
        // Unshadowed it would see the whole sky: T₀₀ = ρ Y₀₀.
        o.kind = prt::TransferKind::Unshadowed;
        EXPECT_NEAR(double(prt::computeTransfer(tracer, o).of(0)[0]), rho * kY00, kQuadrature * rho * kY00);
    }
}

// Interreflection in the pit adds the walls' light to the floor (every L0 transfer grows, at
// the welded pit's shared corners too), converges under its tolerance in a bounded number of
// bounces, gives the same bytes on one and two threads, and with an albedo near 1 and a low
// cap stops there and says so.
TEST(Prt, InterreflectionAddsLightConvergesAndReportsItsCap) {
    for (const bool welded : {false, true}) {
    const scene::Scene sc = objectScene(welded ? weldedPitMesh(1.0) : pitMesh(1.0), {0.5, 0.7, 0.99});
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o = options(3, 512, prt::TransferKind::Shadowed);
    const prt::TransferField s = prt::computeTransfer(tracer, o);
    o.kind = prt::TransferKind::Interreflected;
    o.tolerance = 1e-5;
    const prt::TransferField r = prt::computeTransfer(tracer, o);
    EXPECT_TRUE(r.converged);
    EXPECT_GT(r.bounces, 2);
    EXPECT_LE(r.lastChange, o.tolerance);
    for (std::size_t v = 0; v < r.vertexCount(); ++v)
        for (int c = 0; c < 3; ++c) EXPECT_GT(r.of(v)[c], s.of(v)[c]) << "vertex " << v << " channel " << c << (welded ? ", welded" : "");
    // The floor's centre: a bounce off walls of albedo ρ adds at most ρ / (1 − ρ) of what the
    // whole wall area could send; the red channel (ρ = 0.5) gains less than the blue (0.99).
    EXPECT_LT(r.of(0)[0] / s.of(0)[0], r.of(0)[2] / s.of(0)[2]);
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        EXPECT_EQ(prt::computeTransfer(tracer, o).transfer, r.transfer) << "the same bytes on one thread";
    }
    o.maxBounces = 2;
    const prt::TransferField capped = prt::computeTransfer(tracer, o);
    EXPECT_FALSE(capped.converged);
    EXPECT_EQ(capped.bounces, 2);
    EXPECT_GT(capped.lastChange, o.tolerance);
    if (welded) { // a rim corner sees more of the sky than a floor corner; the centre, the view factor
        EXPECT_GT(s.of(5)[0], s.of(1)[0]);
        EXPECT_NEAR(double(s.of(0)[0]), 0.5 * kY00 * 4 * cornerViewFactor(1.0, 1.0, 1.0), 0.05 * 0.5 * kY00);
    }
    }
}

// A spherical cavity lit through its opening: every wall point of a sphere sees any patch of
// it in proportion to the patch's area, so under a uniform sky of radiance L a wall with an
// opening of area fraction f receives E = π L f directly (the shadowed transfer shades to
// ρ L f) and, with its own bounces, radiance L_w = ρ L f / (1 − ρ (1 − f)) everywhere (the
// interreflected transfer): here ρ = 0.8 and f ≈ 0.25, 0.2 and 0.5 — the bounces are 60%.
// kDirect: 1,024 directions resolve the opening's edge from the far wall (0.6 sr, about 100
// directions inside it) to a few per cent: 3.6% at the worst vertex, measured. kBounced: the
// bounces average that over the walls (0.7% at the worst vertex, measured, with the 5,120
// facets' departure from a sphere).
TEST(Prt, SphericalCavityMatchesItsClosedForm) {
    constexpr double kDirect = 0.05, kBounced = 0.01, rho = 0.8;
    scene::Mesh sphere = fields::sphereMesh({0, 0, 0}, 1.0, 4), cavity = sphere;
    cavity.triangles.clear();
    cavity.normals.clear();
    double total = 0.0, kept = 0.0;
    for (const glm::uvec3& t : sphere.triangles) {
        const glm::dvec3 a(sphere.positions[t.x]), b(sphere.positions[t.y]), c(sphere.positions[t.z]);
        const double area = 0.5 * glm::length(glm::cross(b - a, c - a));
        total += area;
        if ((a.y + b.y + c.y) / 3.0 > 0.5) continue; // the opening: a cap of half-angle 60°
        kept += area;
        cavity.triangles.push_back({t.x, t.z, t.y}); // facing in
    }
    const double f = 1.0 - kept / total;
    ASSERT_NEAR(f, 0.25, 0.01);
    const scene::Scene sc = objectScene(cavity, glm::dvec3(rho));
    const scene::RayTracer tracer(sc);
    prt::TransferOptions o = options(3, 1024, prt::TransferKind::Shadowed);
    const prt::TransferField s = prt::computeTransfer(tracer, o);
    o.kind = prt::TransferKind::Interreflected;
    o.tolerance = 1e-5;
    const prt::TransferField r = prt::computeTransfer(tracer, o);
    ASSERT_TRUE(r.converged);
    // Shaded under L = 1: the L0 transfer times √(4π); the walls below the equator, far from the rim.
    const double direct = rho * f, bounced = rho * f / (1.0 - rho * (1.0 - f));
    double worstDirect = 0.0, worstBounced = 0.0;
    for (std::size_t v = 0; v < s.vertexCount(); ++v) {
        if (s.positions[v].y > 0.0f) continue;
        const double gotDirect = double(s.of(v)[0]) / kY00, gotBounced = double(r.of(v)[0]) / kY00;
        worstDirect = std::max(worstDirect, std::abs(gotDirect - direct) / direct);
        worstBounced = std::max(worstBounced, std::abs(gotBounced - bounced) / bounced);
    }
    std::printf("[ measure  ] cavity f = %.4f: direct %.4f, largest error %.2e; with bounces %.4f, largest error %.2e (%d bounces)\n", f, direct, worstDirect,
                bounced, worstBounced, r.bounces);
    EXPECT_LT(worstDirect, kDirect);
    EXPECT_LT(worstBounced, kBounced);
}

// A transfer is dimensionless: the welded pit's interreflected transfer is the same at a tenth
// of a millimetre and at ten kilometres (the rays' offsets scale with the object), and an
// object of one triangle gets its unoccluded hemisphere's transfer at every vertex.
// kScale: the pit's coordinates are rounded to float at each scale (2⁻²⁴ relative), and a
// ray that grazes a wall may land either side; 1e-4 of the largest L0 transfer.
TEST(Prt, TransferDoesNotDependOnScaleAndOneTriangleWorks) {
    constexpr double kScale = 1e-4;
    const prt::TransferOptions o = options(3, 512, prt::TransferKind::Interreflected);
    const scene::Mesh unit = weldedPitMesh(1.0);
    const scene::Scene sc = objectScene(unit, glm::dvec3(0.7));
    const scene::RayTracer tracer(sc);
    const prt::TransferField want = prt::computeTransfer(tracer, o);
    double largest = 0.0;
    for (std::size_t v = 0; v < want.vertexCount(); ++v) largest = std::max(largest, double(want.of(v)[0]));
    for (const double scale : {1e-4, 1e4}) {
        scene::Mesh m = unit;
        for (glm::vec3& p : m.positions) p *= float(scale);
        const scene::Scene scaled = objectScene(m, glm::dvec3(0.7));
        const scene::RayTracer t(scaled);
        const prt::TransferField got = prt::computeTransfer(t, o);
        EXPECT_EQ(got.bounces, want.bounces) << "scale " << scale;
        for (std::size_t i = 0; i < got.transfer.size(); ++i)
            ASSERT_NEAR(got.transfer[i], want.transfer[i], kScale * largest) << "value " << i << " at scale " << scale;
    }
    scene::Mesh one;
    one.name = "one triangle";
    one.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, -1}};
    one.triangles = {{0, 1, 2}}; // facing +Y
    const scene::Scene lone = objectScene(one, glm::dvec3(0.5));
    const scene::RayTracer t1(lone);
    const prt::TransferField f = prt::computeTransfer(t1, o);
    ASSERT_EQ(f.vertexCount(), 3u);
    EXPECT_TRUE(f.converged);
    for (std::size_t v = 0; v < 3; ++v) {
        EXPECT_EQ(f.normals[v], glm::vec3(0, 1, 0));
        EXPECT_NEAR(double(f.of(v)[0]), 0.5 * kY00, 1e-4) << "ρ Y₀₀: the whole hemisphere, nothing blocks it";
    }
    // Order 8 with 2¹⁸ directions: a basis table of 128 MiB, above the precompute's 64 MiB, so
    // each direction's basis is evaluated where it is needed. The lone triangle's vertices see
    // their whole hemisphere: the clamped cosine's SH about +Y, ρ/π Â_l Y_k(+Y), to the
    // quadrature of 2¹⁸ directions (kFine: 1e-5 of ρ).
    constexpr double kFine = 1e-5;
    const prt::TransferField fine = prt::computeTransfer(t1, options(8, 1 << 18, prt::TransferKind::Shadowed));
    const std::vector<double> y = sh::evalBasis(8, glm::dvec3(0.0, 1.0, 0.0));
    for (std::size_t v = 0; v < 3; ++v)
        for (int k = 0; k < 64; ++k)
            ASSERT_NEAR(double(fine.of(v)[3 * k]), 0.5 / kPi * sh::clampedCosineCoefficient(sh::bandOf(k)) * y[std::size_t(k)], kFine * 0.5)
                << "vertex " << v << ", coefficient " << k;
}

// Options out of range and an object without triangles are refused by name.
TEST(Prt, BadOptionsAreRefusedByName) {
    const scene::Scene sc = objectScene(pitMesh(1.0), {0.5, 0.5, 0.5});
    const scene::RayTracer tracer(sc);
    const auto message = [&](prt::TransferOptions o) {
        try {
            prt::computeTransfer(tracer, o);
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    prt::TransferOptions o;
    o.order = 9;
    EXPECT_NE(message(o).find("TransferOptions::order: expected 1 to 8, got 9"), std::string::npos);
    o = {};
    o.directions = 8;
    EXPECT_NE(message(o).find("TransferOptions::directions"), std::string::npos);
    o = {};
    o.tolerance = -1;
    EXPECT_NE(message(o).find("TransferOptions::tolerance"), std::string::npos);
    scene::Scene empty;
    empty.materials.push_back(test::material("object", {0.5, 0.5, 0.5}));
    const scene::RayTracer nothing(empty);
    EXPECT_THROW(prt::computeTransfer(nothing, {}), InvalidArgument);
}
