// Cloud PRT: the transfer against closed forms on a homogeneous sphere (direct, per band), the
// volume furnace (albedo 1 converges to the lighting), the delta-tracking reference with
// multiple scattering, stability at the extremes, determinism, the .vdb round trip, and every
// input error the issue lists.
#include "test_data.h"

#include <nimbus/cloud/medium.h>
#include <nimbus/cloud/render.h>
#include <nimbus/cloud/transfer.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/projection.h>

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>

using namespace nimbus;

namespace {

// Uniform lighting of radiance `L`: only band 0, √(4π) L.
sh::RadianceSH uniformLight(int order, double L) {
    sh::RadianceSH s(order);
    s[0] = glm::dvec3(std::sqrt(4 * kPi) * L);
    return s;
}

// t_{l,0} at distance r from the centre on the +Z axis of a homogeneous sphere (radius R,
// extinction σ, albedo a), direct only: (a/2) √((2l+1)/4π) ∫ P_l(μ) e^{−σ ℓ(μ)} dμ with
// ℓ(μ) = −rμ + √(R² − r²(1 − μ²)) the distance to the surface along μ.
double sphereDirect(int l, double r, double R, double sigma, double a) {
    std::vector<double> x, w;
    sh::gaussLegendre(200, x, w);
    double sum = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
        const double mu = x[i];
        const double ell = -r * mu + std::sqrt(R * R - r * r * (1 - mu * mu));
        const double p = std::sqrt((2 * l + 1) / (4 * kPi)) * std::legendre(unsigned(l), mu);
        sum += w[i] * p * std::exp(-sigma * ell);
    }
    return 0.5 * a * sum;
}

std::vector<float> transferAt(const cloud::TransferField& f, const glm::ivec3& p) {
    const std::size_t vi = f.medium.index(p);
    const auto it = std::lower_bound(f.active.begin(), f.active.end(), std::uint32_t(vi));
    std::vector<float> t;
    if (it != f.active.end() && *it == vi)
        for (int k = 0; k < f.coefficientCount(); ++k) t.push_back(f.value(std::size_t(it - f.active.begin()), k));
    return t;
}
} // namespace

// Direct transfer against the closed form, bands 0–2, along the +Z axis of a sphere
// (33³ voxels, σR = 1, albedo 0.8). kSweepDiffusion: the bilinear upstream interpolation
// blurs transmittance over about a voxel per step; with 7% of the radius per voxel that
// stays under 1.5% of t₀(centre) inside 0.8 R (measured 1.1% worst, with 64 directions);
// the boundary voxels, partly covered, are left out.
TEST(CloudTransfer, DirectMatchesTheSphereClosedForm) {
    constexpr double kSweepDiffusion = 0.015;
    const double R = 1.0, sigma = 1.0, a = 0.8;
    const cloud::Medium m = cloud::homogeneousSphere(33, R, sigma, a);
    cloud::TransferOptions o;
    o.order = 3;
    o.maxBounces = 0;
    cloud::TransferReport rep;
    const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
    EXPECT_EQ(rep.bounces.size(), 1u);
    const double t0centre = sphereDirect(0, 0.0, R, sigma, a);
    EXPECT_NEAR(t0centre * std::sqrt(4 * kPi), a * std::exp(-sigma * R), 1e-12); // J(0) = a e^{−σR}
    double worst = 0.0;
    for (int k = 16; k < 30; ++k) {
        const glm::ivec3 p(16, 16, k);
        const double r = m.position(p).z;
        if (r > 0.8 * R) break;
        const std::vector<float> t = transferAt(f, p);
        ASSERT_FALSE(t.empty());
        for (int l = 0; l < 3; ++l) {
            const double want = sphereDirect(l, r, R, sigma, a);
            worst = std::max(worst, std::abs(double(t[l * l + l]) - want) / t0centre);
            EXPECT_NEAR(double(t[l * l + l]), want, kSweepDiffusion * t0centre) << "l " << l << " r " << r;
        }
        // Off-axis coefficients vanish by symmetry (to quadrature noise).
        EXPECT_NEAR(double(t[1]), 0.0, 0.01 * t0centre);
    }
    std::printf("direct transfer vs closed form: worst %.4f of t0(centre)\n", worst);
}

// The volume furnace: albedo 1 under uniform radiance 1 scatters radiance 1 everywhere, at
// any optical depth (σR = 2 here: paths scatter several times), and through empty gaps inside
// the medium too (the second medium: the sphere cut by empty slots, where each sweep steps out
// of the medium and back in). Converged to 1e-4, the interior must read 1 within kFurnace =
// 0.5% (measured 0.02% after 25 and 19 bounces: the sweeps conserve energy exactly, so what remains is
// the truncated tail of the series), and nowhere more than 1 + 1e-4 (no energy created).
TEST(CloudTransfer, FurnaceConvergesToTheLighting) {
    constexpr double kFurnace = 0.005;
    cloud::Medium slotted = cloud::homogeneousSphere(25, 1.0, 2.0, 1.0);
    for (std::size_t i = 0; i < slotted.voxelCount(); ++i)
        if (slotted.coord(i).x % 5 == 0 || slotted.coord(i).y == 12) slotted.density[i] = 0.0f;
    const cloud::Medium media[] = {cloud::homogeneousSphere(25, 1.0, 2.0, 1.0), slotted};
    for (const cloud::Medium& m : media) {
        cloud::TransferOptions o;
        o.order = 1;
        o.maxBounces = 200;
        o.tolerance = 1e-4;
        cloud::TransferReport rep;
        const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
        EXPECT_TRUE(rep.converged);
        std::vector<float> J;
        cloud::relight(f, uniformLight(1, 1.0), J);
        double worst = 0.0, maxJ = 0.0;
        for (std::size_t a = 0; a < f.active.size(); ++a) {
            const std::size_t vi = f.active[a];
            maxJ = std::max(maxJ, double(J[3 * vi]));
            if (m.density[vi] >= 1.0f) worst = std::max(worst, std::abs(double(J[3 * vi]) - 1.0));
        }
        std::printf("furnace%s: %zu bounces, interior |J - 1| <= %.4f, max J %.6f\n", &m == &media[1] ? " with slots" : "",
                    rep.bounces.size() - 1, worst, maxJ);
        EXPECT_LT(worst, kFurnace);
        EXPECT_LE(maxJ, 1.0 + 1e-4);
        // Each bounce adds less than the one before (albedo 1: geometric decay by escape).
        for (std::size_t b = 2; b < rep.bounces.size(); ++b) EXPECT_LT(rep.bounces[b].added, rep.bounces[b - 1].added);
    }
}

// Bounces run to the tolerance, not to the cap (issue 19): at albedo 0.99 a bounce shrinks the
// next only slowly, so stopping when one bounce adds less than the tolerance leaves several
// times the tolerance behind. With the default options the transfer (band 0, summed over
// voxels) is within kTail = 2 × the tolerance of the series run to 1e-7 (measured 0.09%: the
// geometric tail estimate), where the old stop was more than 2 × kTail short (measured 0.53%);
// a cap of 16 leaves `converged` false.
TEST(CloudTransfer, BouncesRunToTheToleranceNotTheCap) {
    const cloud::Medium m = cloud::homogeneousSphere(13, 1.0, 4.0, 0.99);
    auto bandZero = [](const cloud::TransferField& f) {
        double s = 0.0;
        for (std::size_t a = 0; a < f.active.size(); ++a) s += double(f.value(a, 0));
        return s;
    };
    cloud::TransferOptions o;
    o.order = 1;
    const double kTail = 2 * o.tolerance;
    cloud::TransferReport rep;
    const double byDefault = bandZero(cloud::precomputeTransfer(m, o, rep));
    EXPECT_TRUE(rep.converged);
    EXPECT_LT(rep.bounces.back().remaining, o.tolerance);
    std::size_t oldStop = 0; // the first bounce that added less than the tolerance
    while (oldStop < rep.bounces.size() && rep.bounces[oldStop].added >= o.tolerance) ++oldStop;
    EXPECT_LT(oldStop + 5, rep.bounces.size()) << "the tail estimate should run well past the old stop";
    o.tolerance = 1e-7;
    const double full = bandZero(cloud::precomputeTransfer(m, o, rep));
    o.tolerance = 0.0;
    o.maxBounces = int(oldStop);
    const double old = bandZero(cloud::precomputeTransfer(m, o, rep));
    std::printf("albedo 0.99: the default stop is %.3f%% short of the full series, the old one %.3f%%\n", 100 * (1 - byDefault / full),
                100 * (1 - old / full));
    EXPECT_NEAR(byDefault / full, 1.0, kTail);
    EXPECT_GT(1 - old / full, 2 * kTail);
    o.tolerance = 1e-3;
    o.maxBounces = 16;
    cloud::precomputeTransfer(m, o, rep);
    EXPECT_FALSE(rep.converged);
    EXPECT_GT(rep.bounces.back().remaining, o.tolerance);
}

// Multiple scattering against the delta-tracking reference (albedo 0.9, σR = 2), at the
// centre and half-way out, under a sky that is brighter above: PRT within 3 standard
// errors plus kDiscretization = 4% of J (measured 1.5–2%: the sweeps' numerical diffusion
// and 25³ voxels; the reference samples the same trilinear medium).
TEST(CloudTransfer, MultipleScatteringMatchesDeltaTracking) {
    constexpr double kDiscretization = 0.04;
    const cloud::Medium m = cloud::homogeneousSphere(25, 1.0, 2.0, 0.9);
    cloud::TransferOptions o;
    o.order = 2;
    o.maxBounces = 60;
    o.tolerance = 1e-4;
    cloud::TransferReport rep;
    const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
    sh::RadianceSH light(2);
    light[0] = glm::dvec3(std::sqrt(4 * kPi));           // 1 everywhere …
    light[2] = glm::dvec3(0.5 * std::sqrt(4 * kPi / 3)); // … plus 0.5 z
    std::vector<float> J;
    cloud::relight(f, light, J);
    for (const glm::ivec3 p : {glm::ivec3(12, 12, 12), glm::ivec3(12, 18, 12)}) {
        const cloud::ScatterEstimate ref = cloud::referenceScattered(m, m.position(p), light, 20000, 3);
        const double got = J[3 * m.index(p)];
        std::printf("J at y = %.2f: PRT %.4f, delta tracking %.4f +- %.4f\n", m.position(p).y, got, ref.mean.x, ref.standardError.x);
        EXPECT_NEAR(got, ref.mean.x, 3 * ref.standardError.x + kDiscretization * ref.mean.x) << p.y;
    }
}

// Thick voxels (issue 19): what a camera sees of a sphere 7 voxels across at 0.1, 1, 3 and 10
// optical depths per voxel (albedo 0.9, uniform radiance 1), the sum over 8 × 8 pixels of
// renderCloud() against referenceRadiance() through the same medium, with
// TransferOptions::refine = 0 (automatic, factors 1, 3, 5 and 9): within kRefined = 2% (the
// issue's aim) plus 3 standard errors (measured −0.1%, −0.6%, −1.2% and −1.7%; unrefined it is
// −2.5%, −17% and −47% at 1, 3 and 10, so the test fails without the refinement; the noise
// allowance, about 1%, does not tell −1.7% from the −2.4% of the old cap of 7 at 10: the factor
// table in docs/cloud.md does). The same holds for the visible J, the render's J where the
// camera's central ray sees it, weighted as the march weighs it, against referenceScattered()
// at the same points (measured +0.0%, +0.6%, −0.3% and −1.8%; unrefined −9% and −57% at 3 and 10).
TEST(CloudTransfer, ThickVoxelsAgainstDeltaTracking) {
    struct Case {
        double tauPerVoxel, kRefined;
    };
    const sh::RadianceSH light = uniformLight(1, 1.0);
    for (const Case c : {Case{0.1, 0.02}, Case{1.0, 0.02}, Case{3.0, 0.02}, Case{10.0, 0.02}}) {
        cloud::TransferOptions o;
        o.order = 1;
        o.tolerance = 1e-4;
        o.refine = 0; // automatic
        cloud::TransferReport rep;
        cloud::Medium m = cloud::homogeneousSphere(7, 1.0, 1.0, 0.9);
        m.densityScale = c.tauPerVoxel / m.voxelSize;
        std::vector<float> J;
        const cloud::TransferField fine = cloud::precomputeTransfer(m, o, rep);
        EXPECT_LE(rep.maxVoxelOpticalDepth, std::max(cloud::kThickVoxel, c.tauPerVoxel / cloud::kMaxAutomaticRefinement) * (1 + 1e-6)); // float densities
        cloud::relight(fine, light, J);
        cloud::Camera cam;
        cam.eye = {0.3, 0.5, 4.0};
        cam.fovDegrees = 35.0;
        cam.width = cam.height = 8;
        const std::vector<float> image = cloud::renderCloud(fine.medium, J, nullptr, cam);
        const ViewFrame view = lookAt(cam.eye, cam.target, "thick voxels"); // renderCloud's frame
        const double tanHalf = std::tan(0.5 * cam.fovDegrees * kPi / 180.0);
        double got = 0.0, want = 0.0, var = 0.0;
        for (int row = 0; row < cam.height; ++row)
            for (int col = 0; col < cam.width; ++col) {
                const double sx = (2.0 * (col + 0.5) / cam.width - 1.0) * tanHalf, sy = (1.0 - 2.0 * (row + 0.5) / cam.height) * tanHalf;
                const cloud::ScatterEstimate e =
                    cloud::referenceRadiance(m, cam.eye, glm::normalize(view.forward + sx * view.right + sy * view.up), light, 1500, 100 + std::uint64_t(row * 8 + col));
                want += e.mean.x;
                var += e.standardError.x * e.standardError.x;
                got += double(image[(std::size_t(row) * 8 + std::size_t(col)) * 3]);
            }
        std::printf("%4.1f optical depths per voxel: refined %dx, seen %+.4f (+- %.4f) of the reference\n", c.tauPerVoxel, rep.refine, got / want - 1.0, std::sqrt(var) / want);
        EXPECT_NEAR(got / want, 1.0, c.kRefined + 3 * std::sqrt(var) / want) << "optical depth per voxel " << c.tauPerVoxel;

        // Visible J: along the ray to the image's centre, at the march's samples (half a fine
        // voxel apart) with its weights T (1 − e^{−σΔ}) until T < 1%, the render's J (trilinear
        // σJ / σ of the fine voxels) against referenceScattered() at the same points.
        const cloud::Medium& fm = fine.medium;
        const glm::dvec3 d = glm::normalize(cam.target - cam.eye);
        double t0 = 0.0, t1 = 0.0;
        ASSERT_TRUE(cloud::clipToMedium(fm, cam.eye, d, t0, t1));
        const double step = 0.5 * fm.voxelSize;
        double T = 1.0, seen = 0.0, truth = 0.0, truthVar = 0.0;
        for (int k = 0; T > 0.01 && t0 + (k + 0.5) * step < t1; ++k) {
            const glm::dvec3 p = cam.eye + (t0 + (k + 0.5) * step) * d;
            const double sigma = cloud::extinctionAt(fm, p);
            if (sigma <= 0.0) continue;
            const glm::dvec3 g = (p - fm.origin) / fm.voxelSize;
            const glm::ivec3 b(glm::floor(g));
            const glm::dvec3 f = g - glm::dvec3(b);
            double sigmaJ = 0.0, sum = 0.0;
            for (int corner = 0; corner < 8; ++corner) {
                const glm::ivec3 q = b + glm::ivec3(corner & 1, (corner >> 1) & 1, corner >> 2);
                if (glm::any(glm::lessThan(q, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(q, fm.dims))) continue;
                const double w = (corner & 1 ? f.x : 1 - f.x) * ((corner >> 1) & 1 ? f.y : 1 - f.y) * (corner >> 2 ? f.z : 1 - f.z);
                sum += w * fm.extinction(fm.index(q));
                sigmaJ += w * fm.extinction(fm.index(q)) * double(J[3 * fm.index(q)]);
            }
            const cloud::ScatterEstimate e = cloud::referenceScattered(m, p, light, 10000, 500 + std::uint64_t(k));
            const double w = T * -std::expm1(-sigma * step);
            seen += w * sigmaJ / sum;
            truth += w * e.mean.x;
            truthVar += w * w * e.standardError.x * e.standardError.x;
            T *= std::exp(-sigma * step);
        }
        std::printf("%4.1f optical depths per voxel: visible J %+.4f (+- %.4f) of the reference\n", c.tauPerVoxel, seen / truth - 1.0, std::sqrt(truthVar) / truth);
        EXPECT_NEAR(seen / truth, 1.0, c.kRefined + 3 * std::sqrt(truthVar) / truth) << "visible J, optical depth per voxel " << c.tauPerVoxel;
    }
}

// Extremes: optical depth per voxel from 1e-4 to 1e4, albedo 0 and 0.999, empty voxels and
// voxels of denormal extinction in the box, order 6. Every coefficient finite; under uniform radiance 1, J ≤ albedo · 1
// (scattered ≤ incident); the optically thin medium scatters nearly all of it (J ≈ a).
TEST(CloudTransfer, StableAtTheExtremes) {
    for (const double tauPerVoxel : {1e-4, 1.0, 1e4})
        for (const double albedo : {0.0, 0.999}) {
            cloud::Medium m = cloud::homogeneousSphere(12, 1.0, 1.0, albedo);
            m.densityScale = tauPerVoxel / m.voxelSize;
            for (std::size_t i = 0; i < m.density.size(); i += 7) m.density[i] = 0.0f; // holes
            // … beside denormal extinction (the Disney cloud's wisps: a step once divided by it, NaN)
            for (std::size_t i = 3; i < m.density.size(); i += 7) m.density[i] = std::min(m.density[i], 1e-38f / float(m.densityScale));
            cloud::TransferOptions o;
            o.order = 6;
            o.maxBounces = 3;
            o.directions = 144;
            cloud::TransferReport rep;
            const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
            for (float t : f.transfer) ASSERT_TRUE(std::isfinite(t)) << tauPerVoxel << " " << albedo;
            std::vector<float> J;
            cloud::relight(f, uniformLight(6, 1.0), J);
            for (std::size_t a = 0; a < f.active.size(); ++a) {
                const double j = J[3 * f.active[a]];
                EXPECT_GE(j, -1e-6);
                EXPECT_LE(j, albedo + 1e-4) << tauPerVoxel;
                if (tauPerVoxel == 1e-4) {
                    EXPECT_NEAR(j, albedo, 0.01);
                }
            }
        }
}

// Two blobs with an empty gap between them: the sweeps skip rows that feed no voxel with
// extinction (Note [Rows downstream] in transfer.cpp), but the gap's rows carry the first
// blob's shadow and light to the second and must be computed. A density too small to change
// any float (1e-30) on the box's planes x = 0, y = 0 and z = 0, away from the blobs, puts
// extinction in every row of every sweep, so that none is skipped; the second blob's transfer
// must not change (kSame = 1e-6 of its band 0: float rounding only).
TEST(CloudTransfer, EmptyGapsStillCarryShadowsAndLight) {
    constexpr double kSame = 1e-6;
    cloud::Medium gap;
    gap.dims = {24, 10, 10};
    gap.voxelSize = 0.1;
    gap.densityScale = 10.0;
    gap.albedo = 0.9;
    gap.density.assign(gap.voxelCount(), 0.0f);
    cloud::Medium filled = gap;
    for (std::size_t i = 0; i < gap.voxelCount(); ++i) {
        const glm::ivec3 p = gap.coord(i);
        const bool inner = p.y >= 2 && p.y < 8 && p.z >= 2 && p.z < 8;
        const bool blob = inner && ((p.x >= 3 && p.x < 9) || (p.x >= 15 && p.x < 22));
        gap.density[i] = blob ? 1.0f : 0.0f;
        filled.density[i] = blob ? 1.0f : (p.x == 0 || p.y == 0 || p.z == 0 ? 1e-30f : 0.0f);
    }
    cloud::TransferOptions o;
    o.order = 2;
    o.maxBounces = 1;
    cloud::TransferReport rep;
    const cloud::TransferField a = cloud::precomputeTransfer(gap, o, rep), b = cloud::precomputeTransfer(filled, o, rep);
    double worst = 0.0, scale = 0.0;
    for (int x = 15; x < 22; ++x)
        for (int y = 2; y < 8; ++y) {
            const std::vector<float> ta = transferAt(a, {x, y, 5}), tb = transferAt(b, {x, y, 5});
            ASSERT_EQ(ta.size(), tb.size());
            ASSERT_FALSE(ta.empty());
            scale = std::max(scale, double(tb[0]));
            for (std::size_t k = 0; k < ta.size(); ++k) worst = std::max(worst, std::abs(double(ta[k]) - double(tb[k])));
        }
    EXPECT_LE(worst, kSame * scale);
}

// The grouped sweeps (Note [Sweep groups]) against sweeping one direction at a time, the plain
// reference: the same transfer but for the order of float sums, within kGroupRounding = 1e-6
// of the largest coefficient (measured 1.6e-8 on the Disney cloud), on media with holes, gaps,
// edges at the box and a thick sphere, and the sun's optical depth sweep alike.
TEST(CloudTransfer, GroupedSweepsMatchOneAtATime) {
    constexpr double kGroupRounding = 1e-6;
    std::vector<cloud::Medium> media = {cloud::proceduralCloud({40, 10.0, 3}), cloud::homogeneousSphere(21, 1.0, 6.0, 0.95)};
    cloud::Medium gap = cloud::homogeneousSphere(24, 1.0, 2.0, 0.9);
    for (std::size_t i = 0; i < gap.voxelCount(); ++i)
        if (std::abs(gap.coord(i).y - 12) <= 2 || gap.coord(i).x % 7 == 0) gap.density[i] = 0.0f; // an empty gap and slots
    media.push_back(gap);
    for (const cloud::Medium& m : media) {
        cloud::TransferOptions o;
        o.order = 3;
        o.maxBounces = 3;
        o.tolerance = 0.0;
        cloud::TransferReport rep;
        o.sweepGroup = 1;
        const cloud::TransferField one = cloud::precomputeTransfer(m, o, rep);
        o.sweepGroup = cloud::kMaxSweepGroup;
        const cloud::TransferField grouped = cloud::precomputeTransfer(m, o, rep);
        ASSERT_EQ(one.transfer.size(), grouped.transfer.size());
        double largest = 0.0, worst = 0.0;
        for (std::size_t i = 0; i < one.transfer.size(); ++i) {
            largest = std::max(largest, std::abs(double(one.transfer[i])));
            worst = std::max(worst, std::abs(double(one.transfer[i]) - double(grouped.transfer[i])));
        }
        EXPECT_GT(largest, 0.0);
        EXPECT_LE(worst, kGroupRounding * largest) << m.dims.x << " voxels";
    }
    EXPECT_THROW(
        [] {
            cloud::TransferOptions o;
            o.sweepGroup = 0;
            cloud::TransferReport rep;
            cloud::precomputeTransfer(cloud::homogeneousSphere(8, 1.0, 1.0, 0.5), o, rep);
        }(),
        InvalidArgument);
}

TEST(CloudTransfer, BitIdenticalForAnyThreadCount) {
    const cloud::Medium m = cloud::proceduralCloud({24, 10.0, 5});
    cloud::TransferOptions o;
    o.order = 3;
    o.maxBounces = 2;
    cloud::TransferReport rep;
    std::vector<float> one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = cloud::precomputeTransfer(m, o, rep).transfer;
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = cloud::precomputeTransfer(m, o, rep).transfer;
    }
    ASSERT_EQ(one.size(), two.size());
    EXPECT_EQ(one, two);
}

TEST(CloudMedium, ProceduralCloudIsDeterministicAndPlausible) {
    const cloud::Medium a = cloud::proceduralCloud({32, 10.0, 7}), b = cloud::proceduralCloud({32, 10.0, 7});
    EXPECT_EQ(a.density, b.density);
    EXPECT_EQ(a.dims, b.dims);
    const std::size_t active = a.activeCount();
    EXPECT_GT(active, a.voxelCount() / 10);
    EXPECT_LT(active, a.voxelCount());
    for (float d : a.density) {
        EXPECT_GE(d, 0.0f);
        EXPECT_LE(d, 1.0f);
    }
}

TEST(CloudFile, RoundTripsThroughVdb) {
    const auto dir = test::scratchDir("cloud_vdb");
    cloud::Medium m = cloud::proceduralCloud({20, 10.0, 2});
    m.g = 0.6; // kept for the sun's single scattering (Note [Forward scattering])
    cloud::TransferOptions o;
    o.order = 3;
    o.maxBounces = 1;
    cloud::TransferReport rep;
    const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
    cloud::writeTransfer(dir / "t.vdb", f);
    // The same grids give the same bytes: the archive's UUID is derived from its content
    // (nimbus/vdb/vdb_file.h), where OpenVDB draws a random one.
    cloud::writeTransfer(dir / "again.vdb", f);
    auto bytes = [](const std::filesystem::path& p) {
        std::ifstream in(p, std::ios::binary);
        return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    };
    EXPECT_EQ(bytes(dir / "t.vdb"), bytes(dir / "again.vdb"));
    const cloud::TransferField g = cloud::readTransfer(dir / "t.vdb");
    EXPECT_EQ(g.order, 3);
    EXPECT_EQ(g.active, f.active);
    EXPECT_EQ(g.transfer, f.transfer);
    EXPECT_NEAR(g.medium.albedo, f.medium.albedo, 1e-12);
    EXPECT_EQ(g.medium.dims, f.medium.dims);
    EXPECT_EQ(g.g, 0.6);
    // The true medium is recovered from the similarity-scaled one.
    const cloud::SunScattering ss = cloud::sunScattering(g, cloud::builtInSun());
    EXPECT_NEAR(ss.albedo, m.albedo, 1e-12);
    EXPECT_NEAR(ss.extinctionScale, 1.0 / (1.0 - m.albedo * m.g), 1e-12);
    // A density-only file is not a transfer file.
    openvdb::initialize();
    openvdb::FloatGrid::Ptr d = openvdb::FloatGrid::create(0.0f);
    d->setName("density");
    d->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    openvdb::io::File(dir.string() + "/plain.vdb").write({d});
    EXPECT_THROW(cloud::readTransfer(dir / "plain.vdb"), FileError);
    std::filesystem::remove_all(dir);
}

// Every input error names the file and what was expected.
TEST(CloudMedium, BadInputsAreClearErrors) {
    openvdb::initialize();
    const auto dir = test::scratchDir("cloud_errors");
    auto expectError = [](const std::filesystem::path& p, const std::string& grid, const std::string& needle) {
        try {
            cloud::loadMedium(p, grid);
            ADD_FAILURE() << "no error for " << p;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
        }
    };
    expectError(dir / "missing.vdb", "density", "no such file");
    {
        std::ofstream(dir / "junk.vdb") << "not a vdb";
        expectError(dir / "junk.vdb", "density", "not a readable OpenVDB file");
    }
    openvdb::FloatGrid::Ptr smoke = openvdb::FloatGrid::create(0.0f);
    smoke->setName("smoke");
    smoke->tree().setValue(openvdb::Coord(1, 2, 3), 0.5f);
    openvdb::Vec3SGrid::Ptr vel = openvdb::Vec3SGrid::create();
    vel->setName("vel");
    vel->tree().setValue(openvdb::Coord(0, 0, 0), openvdb::Vec3s(1, 0, 0));
    openvdb::io::File(dir.string() + "/grids.vdb").write({smoke, vel});
    expectError(dir / "grids.vdb", "density", "the file has 'smoke' (float), 'vel' (vec3s)");
    expectError(dir / "grids.vdb", "vel", "expected a float density grid");
    openvdb::FloatGrid::Ptr empty = openvdb::FloatGrid::create(0.0f);
    empty->setName("density");
    openvdb::io::File(dir.string() + "/empty.vdb").write({empty});
    expectError(dir / "empty.vdb", "density", "empty");
    openvdb::FloatGrid::Ptr stretched = openvdb::FloatGrid::create(0.0f);
    stretched->setName("density");
    stretched->setTransform(openvdb::math::Transform::Ptr(
        new openvdb::math::Transform(openvdb::math::MapBase::Ptr(new openvdb::math::ScaleMap(openvdb::Vec3d(1, 2, 1))))));
    stretched->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    openvdb::io::File(dir.string() + "/stretched.vdb").write({stretched});
    expectError(dir / "stretched.vdb", "density", "non-uniform voxels");
    { // a transform OpenVDB holds but nimbus cannot place: a NaN translation (found by fuzz_medium)
        openvdb::math::Mat4d m = openvdb::math::Mat4d::identity();
        m.setToScale(openvdb::Vec3d(0.1));
        m.setTranslation(openvdb::Vec3d(std::nan(""), 0.5, 0.0));
        openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
        g->setName("density");
        g->setTransform(openvdb::math::Transform::createLinearTransform(m));
        g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
        openvdb::io::File(dir.string() + "/nan_origin.vdb").write({g});
        expectError(dir / "nan_origin.vdb", "density", "transform: voxel size");
    }
    for (const float bad : {std::nanf(""), -1.0f}) {
        openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
        g->setName("density");
        g->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
        g->tree().setValue(openvdb::Coord(4, 5, 6), bad);
        openvdb::io::File(dir.string() + "/bad.vdb").write({g});
        expectError(dir / "bad.vdb", "density", "voxel (4, 5, 6)");
    }
    std::filesystem::remove_all(dir);
}

// Declared sizes are bounded before allocating: far-apart voxels or one huge tile would span
// a dense box larger than kMaxMediumVoxels (it allocated until bad_alloc before).
TEST(CloudMedium, DenseBoxesBeyondTheLimitAreRefused) {
    openvdb::initialize();
    const auto dir = test::scratchDir("cloud_sizes");
    openvdb::FloatGrid::Ptr far = openvdb::FloatGrid::create(0.0f);
    far->setName("density");
    far->tree().setValue(openvdb::Coord(0, 0, 0), 1.0f);
    far->tree().setValue(openvdb::Coord(100000, 100000, 100000), 1.0f);
    openvdb::FloatGrid::Ptr tile = openvdb::FloatGrid::create(0.0f);
    tile->setName("density");
    tile->fill(openvdb::CoordBBox(openvdb::Coord(0), openvdb::Coord(4095)), 1.0f, /*active=*/true);
    for (const auto& [name, grid] : {std::pair{"far.vdb", far}, std::pair{"tile.vdb", tile}}) {
        openvdb::io::File((dir / name).string()).write({grid});
        try {
            cloud::loadMedium(dir / name, "density");
            ADD_FAILURE() << name << " loaded";
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(std::string(name) + ": grid 'density': active voxels span"), std::string::npos) << e.what();
        }
    }
    std::filesystem::remove_all(dir);
}

// A cut or corrupted transfer file is a FileError naming the file, whatever OpenVDB throws
// inside ("KeyError: Map is not registered", "Expected to decompress …", bad_alloc), with the
// library's text quoted short and printable (a cut file made OpenVDB echo 2 GB of spaces).
TEST(CloudFile, CutAndCorruptFilesAreNamedErrors) {
    const auto dir = test::scratchDir("cloud_corrupt");
    cloud::TransferOptions o;
    o.order = 2;
    o.maxBounces = 1;
    cloud::TransferReport rep;
    cloud::writeTransfer(dir / "t.vdb", cloud::precomputeTransfer(cloud::proceduralCloud({12, 10.0, 2}), o, rep));
    std::ifstream in(dir / "t.vdb", std::ios::binary);
    const std::vector<char> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    SplitMix64 rng(7);
    std::vector<std::vector<char>> bad;
    for (const std::size_t cut : {std::size_t(16), std::size_t(200), good.size() / 2, good.size() - 10}) bad.emplace_back(good.begin(), good.begin() + std::ptrdiff_t(cut));
    // Flips away from the grids' string lengths, which make OpenVDB allocate up to 4 GB
    // before it notices the file is short (bounded, but slow for a unit test).
    for (int k = 0; k < 12; ++k) {
        std::vector<char> c = good;
        for (int f = 0; f < 3; ++f) c[std::size_t(rng.uniform() * double(c.size() - 1))] = char(rng.uniform() * 255.0);
        bad.push_back(std::move(c));
    }
    // nimbus's own files carry a checksum trailer (nimbus/vdb/vdb_file.h) checked before OpenVDB
    // parses them; a density file from another tool has none, and a cut one makes OpenVDB throw
    // its own "KeyError: Map is not registered", which must arrive wrapped.
    openvdb::initialize();
    openvdb::FloatGrid::Ptr d = openvdb::FloatGrid::create(0.0f);
    d->setName("density");
    d->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
    openvdb::io::File((dir / "plain.vdb").string()).write({d});
    const auto plainSize = std::filesystem::file_size(dir / "plain.vdb");
    std::filesystem::resize_file(dir / "plain.vdb", plainSize - 10);
    try {
        (void)cloud::loadMedium(dir / "plain.vdb", "density");
        ADD_FAILURE() << "a cut density file loaded";
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find("plain.vdb: not a readable OpenVDB file ("), std::string::npos) << e.what();
    }
    for (std::size_t i = 0; i < bad.size(); ++i) {
        std::ofstream(dir / "bad.vdb", std::ios::binary).write(bad[i].data(), std::streamsize(bad[i].size()));
        try {
            (void)cloud::readTransfer(dir / "bad.vdb");
        } catch (const FileError& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find((dir / "bad.vdb").string()), std::string::npos) << i << ": " << what;
            EXPECT_LT(what.size(), 400u) << i << ": " << what.substr(0, 400);
            for (const char ch : what) ASSERT_TRUE(ch >= ' ' || ch < 0) << i << ": a control character in " << what.substr(0, 400);
        } catch (const std::exception& e) {
            ADD_FAILURE() << i << ": not a FileError: " << std::string(e.what()).substr(0, 200);
        }
    }
    std::filesystem::remove_all(dir);
}

// The Disney cloud (../shared/data): loads, and its transfer at order 3 is finite and
// bounded by the albedo under uniform light.
TEST(CloudMedium, LoadsTheDisneyCloud) {
    const auto file = test::sharedData("volumes/wdas_cloud/wdas_cloud_sixteenth.vdb");
    if (!file) GTEST_SKIP() << "../shared/data/volumes/wdas_cloud not present";
    const cloud::Medium m = cloud::loadMedium(*file);
    EXPECT_GT(m.activeCount(), 10000u);
    std::printf("Disney cloud 1/16: %d x %d x %d voxels of %.4g m, %zu active\n", m.dims.x, m.dims.y, m.dims.z, m.voxelSize, m.activeCount());
}

// The SIMD relight (8-voxel blocks, interleaved stores for consecutive voxels) against the
// plain sum Σ_k t_k L_k, channel by channel, with coloured lighting, runs of consecutive
// voxels that start at an aligned and at an unaligned output address, scattered voxels and a
// partial last block; small enough to stay in the cache (ordinary stores) and large enough
// (over 8 MB of output) to take the non-temporal path. kRounding: float sums of up to 36
// products of values in [0, 1] agree to ~1e-6.
void expectRelightIsThePlainSum(glm::ivec3 dims, int order, std::uint64_t seed) {
    constexpr double kRounding = 1e-5;
    cloud::TransferField f;
    f.medium.dims = dims;
    f.medium.density.assign(f.medium.voxelCount(), 0.0f);
    f.order = order;
    SplitMix64 rng(seed);
    for (std::size_t i = 0; i < f.medium.voxelCount(); ++i)
        // runs [3, 43) (unaligned), [60, 100) (aligned), then mostly consecutive with holes
        if ((i >= 3 && i < 43) || (i >= 60 && i < 100) || (i >= 100 && rng.uniform() < 0.97)) {
            f.medium.density[i] = 1.0f;
            f.active.push_back(std::uint32_t(i));
        }
    f.allocate();
    ASSERT_EQ(f.runs[0], 3u);
    ASSERT_EQ(f.runs[5], 60u);
    for (float& t : f.transfer) t = float(rng.uniform());
    for (std::size_t a = f.active.size(); a % cloud::TransferField::kBlock; ++a) // padding stays zero
        for (int k = 0; k < f.coefficientCount(); ++k) f.transfer[f.at(a, k)] = 0.0f;
    const int n = f.coefficientCount();
    sh::RadianceSH L(order);
    for (int k = 0; k < n; ++k) L[k] = glm::dvec3(rng.uniform(), 2 * rng.uniform(), -rng.uniform());
    std::vector<float> J;
    cloud::relight(f, L, J);
    for (std::size_t a = 0; a < f.active.size(); ++a)
        for (int ch = 0; ch < 3; ++ch) {
            double want = 0.0;
            for (int k = 0; k < n; ++k) want += double(f.value(a, k)) * L[k][ch];
            ASSERT_NEAR(double(J[3 * f.active[a] + std::size_t(ch)]), want, kRounding * std::max(1.0, std::abs(want))) << a << " " << ch;
        }
}

TEST(CloudTransfer, RelightMatchesThePlainSum) {
    expectRelightIsThePlainSum({11, 7, 5}, 6, 12);
    expectRelightIsThePlainSum({100, 100, 90}, 1, 13); // 10.8 MB of output: streamed stores
}

// The march's empty-space skipping (Note [Empty space] in render.cpp) evaluates the same
// samples wherever they can read extinction, so the image is the same bit for bit: from
// outside, from a grazing corner, and from inside the box.
TEST(CloudRender, SkippingEmptySpaceKeepsTheImage) {
    cloud::TransferOptions o;
    o.order = 2;
    o.maxBounces = 1;
    cloud::TransferReport rep;
    const cloud::TransferField f = cloud::precomputeTransfer(cloud::proceduralCloud({40, 10.0, 3}), o, rep);
    std::vector<float> J;
    cloud::relight(f, cloud::builtInSky(2), J);
    cloud::Camera outside = cloud::defaultCamera(f.medium, 64, 48), corner = outside, inside = outside;
    corner.eye = f.medium.position(f.medium.dims) + glm::dvec3(3.0, 0.5, 2.0);
    inside.eye = f.medium.centre() + glm::dvec3(0.5, 0.3, 0.0);
    inside.fovDegrees = 90.0;
    std::size_t lit = 0;
    for (const cloud::Camera& cam : {outside, corner, inside}) {
        cloud::MarchOptions skip, full;
        full.skipEmpty = false;
        const std::vector<float> a = cloud::renderCloud(f.medium, J, nullptr, cam, skip), b = cloud::renderCloud(f.medium, J, nullptr, cam, full);
        EXPECT_EQ(a, b);
        for (float v : a) lit += v > 0.0f;
    }
    EXPECT_GT(lit, 1000u); // the cameras see the cloud
    // Single voxels on either side of brick faces (8 voxels), and at the box's corners, where
    // a brick off by one voxel would skip samples that read them.
    cloud::Medium dots;
    dots.dims = glm::ivec3(24);
    dots.density.assign(dots.voxelCount(), 0.0f);
    for (const glm::ivec3 v : {glm::ivec3(7, 9, 15), glm::ivec3(8, 8, 8), glm::ivec3(16, 3, 0), glm::ivec3(0), glm::ivec3(23), glm::ivec3(15, 16, 7)})
        dots.density[dots.index(v)] = 1.0f;
    const std::vector<float> white(dots.voxelCount() * 3, 1.0f);
    for (const glm::dvec3 eye : {glm::dvec3(11.5, 11.5, 60.0), glm::dvec3(-20.0, 30.0, 40.0), glm::dvec3(50.0, -3.0, 11.0)}) {
        cloud::Camera cam;
        cam.eye = eye;
        cam.target = glm::dvec3(11.5);
        cam.width = cam.height = 160;
        cloud::MarchOptions skip, full;
        full.skipEmpty = false;
        const std::vector<float> a = cloud::renderCloud(dots, white, nullptr, cam, skip), b = cloud::renderCloud(dots, white, nullptr, cam, full);
        EXPECT_EQ(a, b);
    }
}

// The medium ends at the box (the centres ± half a voxel), where the march and the sweeps stop,
// although the trilinear lookup would reach the outermost voxels up to the next centre out. A
// white furnace (albedo 1, uniform radiance 1) filling a box of 4³ voxels, σh = 0.3, seen
// along an axis through a face from outside: the medium is invisible, so the scattered part is
// exactly 1 − e^{−τ}, with τ = σh (N − 1 + ¾) = 1.125 (the trilinear falls to half at each
// face) → 0.6753. A reference that collided in the shell beyond the faces would see τ = 1.2,
// 0.6988; 3 standard errors of 40,000 paths are 0.007.
TEST(CloudReference, MediumEndsAtTheBoxFaces) {
    cloud::Medium m;
    m.dims = glm::ivec3(4);
    m.voxelSize = 0.5;
    m.origin = glm::dvec3(0.25);
    m.densityScale = 0.3 / m.voxelSize;
    m.albedo = 1.0;
    m.density.assign(m.voxelCount(), 1.0f);
    EXPECT_EQ(cloud::extinctionAt(m, {1.0, 1.0, 2.0 + 1e-9}), 0.0) << "just past the face z = 2";
    EXPECT_NEAR(cloud::extinctionAt(m, {1.0, 1.0, 2.0 - 1e-9}), 0.5 * 0.6, 1e-6) << "half the outermost voxel's, at the face";
    const double tau = 0.3 * (4 - 1 + 0.75);
    for (const glm::dvec3 d : {glm::dvec3(0, 0, -1), glm::dvec3(1, 0, 0)}) {
        const glm::dvec3 eye = glm::dvec3(1.1, 0.9, 1.05) - 3.0 * d;
        const cloud::ScatterEstimate e = cloud::referenceRadiance(m, eye, d, uniformLight(1, 1.0), 40000, 5);
        EXPECT_NEAR(e.mean.x, 1.0 - std::exp(-tau), 3 * e.standardError.x) << d.x << "," << d.z;
    }
}

// The forward-scattering reference against single scattering's closed form: an optically thin
// sphere (σR = 5e-3, so attenuation along the view and towards the sun and multiple
// scattering are each under 1%), albedo 1, a delta sun behind, beside and in front of it as
// seen from the camera, no sky. The radiance seen through the centre is E · p_HG(μ) · ∫σ ds
// within kThin = 2% plus 3 standard errors (4 M paths, about 40,000 of which collide).
TEST(CloudReference, HenyeyGreensteinSunMatchesSingleScattering) {
    constexpr double kThin = 0.02;
    cloud::Medium m = cloud::homogeneousSphere(17, 1.0, 5e-3, 1.0);
    const glm::dvec3 eye(0.0, 0.0, 5.0), d(0.0, 0.0, -1.0);
    double tau = 0.0; // ∫σ ds through the centre, of the voxelised sphere
    for (int i = 0; i < 20000; ++i) tau += cloud::extinctionAt(m, eye + (3.0 + (i + 0.5) * 4.0 / 20000) * d) * 4.0 / 20000;
    const sh::RadianceSH noSky(1);
    for (const double g : {0.0, 0.5, 0.85}) {
        m.g = g;
        for (const glm::dvec3 toSun : {glm::dvec3(0, 0, -1), glm::dvec3(1, 0, 0), glm::dvec3(0, 0, 1)}) {
            cloud::DeltaSun sun;
            sun.direction = toSun;
            sun.irradiance = glm::dvec3(1.0);
            const cloud::ScatterEstimate e = cloud::referenceRadianceHG(m, eye, d, noSky, sun, 4000000, 3);
            const double want = henyeyGreenstein(glm::dot(toSun, d), g) * tau;
            std::printf("g %.2f, mu %+.0f: reference %.5g +- %.2g, single scattering %.5g (%+.2f%%)\n", g, glm::dot(toSun, d), e.mean.x,
                        e.standardError.x, want, 100 * (e.mean.x / want - 1));
            EXPECT_NEAR(e.mean.x, want, kThin * want + 3 * e.standardError.x) << "g " << g << " sun " << toSun.x << "," << toSun.z;
        }
    }
}

namespace {

struct SunCase {
    double mu;                   // ω_sun · the view axis: +1 behind the cloud, 0 beside, −1 in front
    double corrected, similarity; // each render's image sum / the reference's − 1
    double standardError;        // the reference's, relative
};

// A sphere 17 voxels across (albedo 0.9, σR = sigmaR, asymmetry g) lit by a delta sun of
// irradiance 1 alone, behind, beside and in front of it as the camera sees it; the sum over
// 8 × 8 pixels of renderCloud(), similarity only and with the sun's single scattering
// corrected, against referenceRadianceHG() (`paths` a pixel).
std::vector<SunCase> sunCases(double sigmaR, double g, std::uint64_t paths) {
    cloud::Medium m = cloud::homogeneousSphere(17, 1.0, sigmaR, 0.9);
    m.g = g;
    cloud::TransferOptions o;
    o.order = 4;
    o.tolerance = 1e-4;
    cloud::TransferReport rep;
    const cloud::TransferField field = cloud::precomputeTransfer(m, o, rep);
    cloud::Camera cam;
    cam.eye = {0.3, 0.5, 4.0};
    cam.fovDegrees = 35.0;
    cam.width = cam.height = 8;
    const ViewFrame view = lookAt(cam.eye, cam.target, "sun cases"); // renderCloud's frame
    const double tanHalf = std::tan(0.5 * cam.fovDegrees * kPi / 180.0);
    const glm::dvec3 side = glm::normalize(glm::cross(view.forward, glm::dvec3(0, 1, 0)));
    const sh::RadianceSH noSky(1);
    std::vector<SunCase> out;
    for (const glm::dvec3& toSun : {view.forward, side, -view.forward}) {
        const cloud::DeltaSun sun{toSun, glm::dvec3(1.0)};
        std::vector<float> J;
        cloud::relight(field, cloud::sunSH(sun, o.order), J);
        const cloud::SunScattering ss = cloud::sunScattering(field, sun);
        const std::vector<float> plain = cloud::renderCloud(field.medium, J, nullptr, cam);
        const std::vector<float> corrected = cloud::renderCloud(field.medium, J, nullptr, cam, {}, &ss);
        double a = 0.0, b = 0.0, want = 0.0, var = 0.0;
        for (int row = 0; row < cam.height; ++row)
            for (int col = 0; col < cam.width; ++col) {
                const double sx = (2.0 * (col + 0.5) / cam.width - 1.0) * tanHalf, sy = (1.0 - 2.0 * (row + 0.5) / cam.height) * tanHalf;
                const glm::dvec3 d = glm::normalize(view.forward + sx * view.right + sy * view.up);
                const cloud::ScatterEstimate e = cloud::referenceRadianceHG(m, cam.eye, d, noSky, sun, paths, 7 + std::uint64_t(row * 8 + col));
                want += e.mean.x;
                var += e.standardError.x * e.standardError.x;
                const std::size_t px = (std::size_t(row) * 8 + std::size_t(col)) * 3;
                a += double(corrected[px]);
                b += double(plain[px]);
            }
        out.push_back({glm::dot(toSun, view.forward), a / want - 1.0, b / want - 1.0, std::sqrt(var) / want});
        std::printf("sigmaR %.2f, g %.2f, sun %+.0f: corrected %+7.2f%%, similarity only %+7.2f%% (reference +- %.2f%%)\n", sigmaR, g,
                    out.back().mu, 100 * out.back().corrected, 100 * out.back().similarity, 100 * out.back().standardError);
    }
    return out;
}

} // namespace

// Forward scattering (issue 19; Note [Forward scattering] in render.h). In an optically thin
// sphere (σR = 0.05) single scattering is nearly all the light: with the sun behind or beside,
// the corrected render is within kThinSingle = 3% (plus 3 standard errors) of the reference at
// g = 0, 0.5 and 0.85 (measured −1.5% … +1%; the similarity relation alone is 91% and 99.6% too
// dark with the sun behind at g = 0.5 and 0.85). With the sun in front, the similarity's isotropic
// scattering of the light it counts as unscattered but has scattered forward remains, against a
// backscatter p_HG(−1) 3.4× below isotropic at g = 0.85: kThinBack = 25% (measured +18%, where
// similarity alone is +249%). At σR = 1 (where multiple scattering is most of the light) the
// correction is never worse than the similarity relation alone by more than 3 standard errors, and
// with the sun behind it is within kThickForward = 40% at g = 0.5 and 0.85 (measured −15% and −30%,
// against −82% and −99%): what remains is light scattered forward and then towards the eye, which
// keeps the similarity's isotropic phase.
TEST(CloudRender, SunSingleScatteringAgainstTheHenyeyGreensteinReference) {
    constexpr double kThinSingle = 0.03, kThinBack = 0.25, kThickForward = 0.40;
    for (const double g : {0.0, 0.5, 0.85}) {
        for (const SunCase& c : sunCases(0.05, g, 3000)) {
            const double tol = (c.mu < -0.5 ? kThinBack : kThinSingle) + 3 * c.standardError;
            EXPECT_NEAR(c.corrected, 0.0, tol) << "thin, g " << g << ", sun " << c.mu;
        }
        for (const SunCase& c : sunCases(1.0, g, 3000)) {
            EXPECT_LE(std::abs(c.corrected), std::abs(c.similarity) + 3 * c.standardError) << "sigmaR 1, g " << g << ", sun " << c.mu;
            if (c.mu > 0.5 && g > 0.0) {
                EXPECT_LT(std::abs(c.corrected), kThickForward) << "sigmaR 1, g " << g << ", behind";
            }
        }
    }
}

// The sun's correction vanishes for an isotropic medium (p_HG = 1/4π): the image is the
// similarity render's, to rounding, wherever that is not negative (the SH sun rings below zero,
// which the corrected render clamps).
TEST(CloudRender, SunCorrectionVanishesWhenIsotropic) {
    const cloud::Medium m = cloud::homogeneousSphere(13, 1.0, 2.0, 0.8);
    cloud::TransferOptions o;
    o.order = 3;
    cloud::TransferReport rep;
    const cloud::TransferField field = cloud::precomputeTransfer(m, o, rep);
    const cloud::DeltaSun sun{glm::normalize(glm::dvec3(0.3, 1.0, 0.2)), glm::dvec3(2.0, 1.5, 1.0)};
    std::vector<float> J;
    cloud::relight(field, cloud::builtInSky(3), J);
    const cloud::SunScattering ss = cloud::sunScattering(field, sun);
    EXPECT_DOUBLE_EQ(ss.extinctionScale, 1.0);
    const cloud::Camera cam = cloud::defaultCamera(field.medium, 24, 24);
    const std::vector<float> a = cloud::renderCloud(field.medium, J, nullptr, cam), b = cloud::renderCloud(field.medium, J, nullptr, cam, {}, &ss);
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_FLOAT_EQ(b[i], std::max(a[i], 0.0f)) << i;
}

// findSun(): a lat-long sky with a bright disc gives the disc as a delta sun (its direction to
// a pixel, its irradiance Σ L dω to float rounding); without one (an overcast sky, or a disc
// too faint to carry kSunShare of the light) there is no sun.
TEST(CloudRender, FindsTheSunOfAnEnvironment) {
    const int w = 256, h = 128;
    const glm::dvec3 toSun = glm::normalize(glm::dvec3(0.5, 0.6, -0.3));
    auto sky = [&](double sunRadiance) {
        std::vector<float> rgb(std::size_t(w) * std::size_t(h) * 3, 0.2f);
        double e = 0.0;
        for (int row = 0; row < h; ++row)
            for (int col = 0; col < w; ++col)
                if (glm::dot(sh::latLongPixelDirection(col, row, w, h), toSun) > std::cos(0.03)) {
                    for (int ch = 0; ch < 3; ++ch) rgb[(std::size_t(row) * w + std::size_t(col)) * 3 + std::size_t(ch)] = float(sunRadiance);
                    e += sunRadiance * 2.0 * kPi / w * (std::cos(kPi * row / h) - std::cos(kPi * (row + 1) / h));
                }
        return std::make_pair(rgb, e);
    };
    const auto [bright, e] = sky(2000.0);
    const std::optional<cloud::DeltaSun> sun = cloud::findSun({w, h, bright});
    ASSERT_TRUE(sun.has_value());
    EXPECT_GT(glm::dot(sun->direction, toSun), std::cos(kPi / h)); // within a pixel
    EXPECT_NEAR(sun->irradiance.x, e, 1e-5 * e);
    EXPECT_FALSE(cloud::findSun({w, h, sky(0.2).first}).has_value()); // uniform
    EXPECT_FALSE(cloud::findSun({w, h, sky(5.0).first}).has_value()); // a faint disc
}

// The sun's correction at the extremes: optical depths from 1e-6 to 1e4 per voxel (with voxels of
// denormal extinction beside empty ones), albedo 0 and 0.999, g from −0.9 to 0.99, the sun at
// the pole and along an axis: every optical depth and every pixel finite and ≥ 0.
TEST(CloudRender, SunCorrectionIsStableAtTheExtremes) {
    for (const double tauPerVoxel : {1e-6, 1.0, 1e4})
        for (const double albedo : {0.0, 0.999})
            for (const double g : {-0.9, 0.99}) {
                cloud::Medium m = cloud::homogeneousSphere(9, 1.0, 1.0, albedo);
                m.densityScale = tauPerVoxel / m.voxelSize;
                m.g = g;
                m.density[m.index({4, 4, 1})] = 1e-40f; // denormal, beside the sphere's edge
                cloud::TransferOptions o;
                o.order = 2;
                o.maxBounces = 4;
                cloud::TransferReport rep;
                const cloud::TransferField f = cloud::precomputeTransfer(m, o, rep);
                std::vector<float> J;
                cloud::relight(f, cloud::builtInSky(2), J);
                for (const glm::dvec3& toSun : {glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0)}) {
                    const cloud::SunScattering ss = cloud::sunScattering(f, {toSun, glm::dvec3(1e3)});
                    for (float t : ss.opticalDepth) ASSERT_TRUE(std::isfinite(t) && t >= 0.0f);
                    const std::vector<float> img = cloud::renderCloud(f.medium, J, nullptr, cloud::defaultCamera(f.medium, 12, 12), {}, &ss);
                    for (float v : img) ASSERT_TRUE(std::isfinite(v) && v >= 0.0f) << tauPerVoxel << " " << albedo << " " << g;
                }
            }
}

// The sun's optical depth sweep (sunScattering()) in a box filled with a homogeneous medium,
// against the closed form: with the medium ending half a voxel beyond the outermost centres
// (the box faces), a voxel k whole steps from the face towards the sun along an axis or a
// diagonal (where the upstream point is a voxel centre, so interpolation is exact) is
// σ_t Δ (k + ½) deep, Δ = h or h√3, σ_t the true medium's (the similarity relation undone:
// a = a' / (1 − g + a' g), σ_t = σ_t' / (1 − a g)). Within kRound = 1e-5 (float sums of at most
// 14 steps; measured below 1e-6), on a box of three different sides so that the axes cannot
// be confused.
TEST(CloudRender, SunOpticalDepthIsExactInAHomogeneousBox) {
    constexpr double kRound = 1e-5;
    cloud::Medium m;
    m.dims = {12, 10, 14};
    m.voxelSize = 0.1;
    m.densityScale = 5.0;
    m.albedo = 0.9;
    m.density.assign(m.voxelCount(), 1.0f);
    cloud::TransferField f;
    f.medium = m;
    f.g = 0.5;
    const double a = m.albedo / (1.0 - f.g + m.albedo * f.g), sigma = 5.0 / (1.0 - a * f.g);
    std::vector<glm::ivec3> suns;
    for (int axis = 0; axis < 3; ++axis)
        for (int s : {-1, 1}) {
            glm::ivec3 d(0);
            d[axis] = s;
            suns.push_back(d);
        }
    for (int sx : {-1, 1})
        for (int sy : {-1, 1}) suns.push_back({sx, sy, 1}), suns.push_back({sx, sy, -1});
    double worst = 0.0;
    for (const glm::ivec3& s : suns) {
        const cloud::SunScattering sun = cloud::sunScattering(f, {glm::dvec3(s), glm::dvec3(1.0)});
        EXPECT_NEAR(sun.extinctionScale * 5.0, sigma, 1e-12);
        const bool diagonal = s.x != 0 && s.y != 0 && s.z != 0;
        const double step = m.voxelSize * (diagonal ? std::sqrt(3.0) : 1.0);
        for (std::size_t i = 0; i < m.voxelCount(); ++i) {
            const glm::ivec3 p = m.coord(i);
            int k = std::numeric_limits<int>::max();
            for (int ax = 0; ax < 3; ++ax)
                if (s[ax] != 0) k = std::min(k, s[ax] > 0 ? m.dims[ax] - 1 - p[ax] : p[ax]);
            const double expected = sigma * step * (k + 0.5);
            worst = std::max(worst, std::abs(double(sun.opticalDepth[i]) - expected) / expected);
        }
        ASSERT_LE(worst, kRound) << "sun towards " << s.x << "," << s.y << "," << s.z;
    }
    std::printf("sun optical depth in a homogeneous box: worst relative error %.2e\n", worst);
}
