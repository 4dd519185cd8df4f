// Cube maps: solid angles, the direction ↔ (face, s, t) round trip, seamless crosses, the
// table projection against the reference, and 6×16² against 6×256² on real environments.
#include "sh_test_util.h"
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/image/image.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>
#include <nimbus/sh/windowing.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>

using namespace nimbus;
using namespace nimbus::sh;

namespace {

CubeMapImage makeCube(int r, const std::function<glm::dvec3(const glm::dvec3&)>& f) {
    CubeMapImage cube{r, std::vector<float>(std::size_t(6) * r * r * 3)};
    for (int face = 0; face < 6; ++face)
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) {
                const glm::dvec3 v = f(cubeTexelDirection(CubeFace(face), i, j, r));
                float* t = cube.texel(CubeFace(face), i, j);
                t[0] = float(v.x);
                t[1] = float(v.y);
                t[2] = float(v.z);
            }
    return cube;
}
} // namespace

TEST(CubeMap, TexelSolidAnglesSumTo4Pi) {
    // Each texel is exact; the sum of 6R² terms carries only rounding.
    constexpr double kTol = 1e-12;
    for (int r : {1, 2, 7, 16, 256}) {
        double sum = 0.0;
        for (int j = 0; j < r; ++j)
            for (int i = 0; i < r; ++i) sum += cubeTexelSolidAngle(i, j, r);
        EXPECT_NEAR(6.0 * sum, 4.0 * kPi, kTol) << "R=" << r;
    }
    // A 1×1 face subtends 4π/6 exactly.
    EXPECT_NEAR(cubeTexelSolidAngle(0, 0, 1), 4.0 * kPi / 6.0, 1e-15);
}

TEST(CubeMap, FaceFramesAreRightHandedAndMatchTheTable) {
    for (int f = 0; f < 6; ++f) {
        const CubeFaceFrame& fr = cubeFaceFrame(CubeFace(f));
        // right = forward × up for a viewer inside a right-handed world.
        const glm::dvec3 r = glm::cross(fr.forward, fr.up);
        EXPECT_EQ(r, fr.right) << "face " << f;
        // The face centre looks along forward.
        EXPECT_NEAR(glm::distance(cubeDirection(CubeFace(f), 0.5, 0.5), fr.forward), 0.0, 1e-15);
        // (s, t) = (1, 0.5) is the right edge; (0.5, 0) the top edge.
        EXPECT_NEAR(glm::dot(cubeDirection(CubeFace(f), 1.0, 0.5), fr.right), std::sqrt(0.5), 1e-15);
        EXPECT_NEAR(glm::dot(cubeDirection(CubeFace(f), 0.5, 0.0), fr.up), std::sqrt(0.5), 1e-15);
    }
}

TEST(CubeMap, DirectionRoundTrip) {
    constexpr double kTol = 1e-12;
    std::vector<glm::dvec3> dirs = uniformSphereDirections(2000, 21);
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) dirs.push_back(cubeTexelDirection(CubeFace(f), i, j, 8));
    for (const auto& d : dirs) {
        const CubeCoord c = cubeCoord(d);
        EXPECT_GE(c.s, 0.0);
        EXPECT_LE(c.s, 1.0);
        EXPECT_GE(c.t, 0.0);
        EXPECT_LE(c.t, 1.0);
        EXPECT_NEAR(glm::distance(cubeDirection(c.face, c.s, c.t), glm::normalize(d)), 0.0, kTol);
    }
    // Texel centres map back to their own face and texel.
    for (int f = 0; f < 6; ++f)
        for (int j = 0; j < 8; ++j)
            for (int i = 0; i < 8; ++i) {
                const CubeCoord c = cubeCoord(cubeTexelDirection(CubeFace(f), i, j, 8));
                EXPECT_EQ(int(c.face), f);
                EXPECT_EQ(int(c.s * 8), i);
                EXPECT_EQ(int(c.t * 8), j);
            }
}

// Unfold a cube whose texels hold their own direction; every pair of neighbouring pixels
// inside the cross must be about one texel apart (≤ 2 texel angles), so no face is placed
// or oriented wrongly. Then the cross must fold back to the same cube.
TEST(CubeMap, CrossLayoutsAreSeamlessAndRoundTrip) {
    const int r = 16;
    const CubeMapImage cube = makeCube(r, [](const glm::dvec3& d) { return d; });
    const double maxStep = 2.0 * (kPi / 2.0) / r;
    for (CrossLayout layout : {CrossLayout::Horizontal, CrossLayout::Vertical}) {
        int w = 0, h = 0;
        const std::vector<float> cross = crossFromCube(cube.view(), layout, w, h);
        auto at = [&](int x, int y) {
            const float* p = &cross[(std::size_t(y) * std::size_t(w) + std::size_t(x)) * 3];
            return glm::dvec3(p[0], p[1], p[2]);
        };
        int pairs = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const glm::dvec3 a = at(x, y);
                if (glm::length(a) < 0.5) continue; // outside the cross
                for (auto [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}}) {
                    if (x + dx >= w || y + dy >= h) continue;
                    const glm::dvec3 b = at(x + dx, y + dy);
                    if (glm::length(b) < 0.5) continue;
                    const double angle = std::acos(std::clamp(glm::dot(a, b), -1.0, 1.0));
                    ASSERT_LE(angle, maxStep) << (layout == CrossLayout::Horizontal ? "horizontal" : "vertical")
                                              << " cross seam at pixel (" << x << ", " << y << ")+(" << dx << ", " << dy << ")";
                    ++pairs;
                }
            }
        EXPECT_GT(pairs, 6 * r * r);
        const CubeMapImage back = cubeFromCross({w, h, cross}, layout);
        EXPECT_EQ(back.rgb, cube.rgb);
    }
    std::vector<float> bad(10 * 10 * 3, 0.0f);
    EXPECT_THROW(cubeFromCross({10, 10, bad}, CrossLayout::Horizontal), InvalidArgument);
}

TEST(CubeMap, TableProjectionMatchesReference) {
    // Float weights and float accumulation over 6R² texels: ≤ 1e-5 relative to the largest
    // coefficient for R ≤ 64 (kTableVsReference, Note [Projection table]).
    constexpr double kTableVsReference = 1e-5;
    for (int order : {1, 3, 5, 8}) {
        for (int r : {8, 16, 64}) {
            const auto c = test::randomCoefficients(order, 3);
            const CubeMapImage cube = makeCube(r, [&](const glm::dvec3& d) {
                return glm::dvec3(evalSum(order, c, d), 1.0 + d.x * d.y, std::max(0.0, d.z));
            });
            const RadianceSH ref = projectCubeMapReference(order, cube.view());
            const RadianceSH fast = CubeProjection(order, r).project(cube.view());
            double scale = 0.0;
            for (std::size_t i = 0; i < ref.size(); ++i) scale = std::max(scale, glm::length(ref[i]));
            for (std::size_t i = 0; i < ref.size(); ++i)
                for (int ch = 0; ch < 3; ++ch)
                    EXPECT_NEAR(fast[i][ch], ref[i][ch], kTableVsReference * scale) << order << " R=" << r << " i=" << i;
        }
    }
    const RadianceSH dc = CubeProjection(1, 16).project(makeCube(16, [](const glm::dvec3&) { return glm::dvec3(1); }).view());
    EXPECT_NEAR(dc[0].x, std::sqrt(4 * kPi), 1e-5);
}

// Note [Constant-preserving weights]: a constant map gives exactly its DC term at every
// order, although the plain midpoint rule errs by ~1% in band 4 (the cube's first invariant).
TEST(CubeMap, ConstantProjectsExactlyAtEveryOrder) {
    constexpr double kFloatRounding = 2e-6; // float weights, R-term float partial sums
    for (int r : {1, 4, 16}) {
        const CubeMapImage one = makeCube(r, [](const glm::dvec3&) { return glm::dvec3(1.0); });
        for (int order : {1, 3, 5, 8, 12}) {
            const RadianceSH fast = CubeProjection(order, r).project(one.view());
            const RadianceSH ref = projectCubeMapReference(order, one.view());
            EXPECT_NEAR(fast[0].x, std::sqrt(4 * kPi), 4e-6) << "R=" << r;
            EXPECT_NEAR(ref[0].x, std::sqrt(4 * kPi), 1e-12) << "R=" << r;
            for (std::size_t i = 1; i < fast.size(); ++i) {
                EXPECT_NEAR(fast[i].x, 0.0, kFloatRounding) << "R=" << r << " order " << order << " i=" << i;
                EXPECT_NEAR(ref[i].x, 0.0, 1e-12) << "R=" << r << " order " << order << " i=" << i;
            }
        }
    }
}

// Sloan, Kautz & Snyder (2002) project a 6×16×16 cube map and report 0.2% mean and 0.5%
// worst relative irradiance error. We measure the same: each real HDR environment is
// resampled into 6×256² and box-filtered into 6×16² and 6×32² (each coarse texel is the
// solid-angle-weighted mean of the 256² texels it covers, so all see the same signal), all
// are projected at order 3, and the irradiance is compared at 2000 normals.
TEST(CubeMap, SixteenSquaredAgainstTwoFiftySixSquaredOnRealEnvironments) {
    const auto files = test::studioLightEnvironments();
    if (files.empty()) GTEST_SKIP() << "no HDR environments: neither ../shared/data/probes/blender_studiolights "
                                       "nor Debian's blender-data (/usr/share/blender/datafiles/studiolights/world)";
    // Measured (docs/benchmarks.md): the environments without a small dominant source
    // (courtyard, forest, sunset) meet Sloan's figures, 0.14–0.18% mean and 0.55–0.78%
    // worst. A small very bright source (city's and sunrise's sun, night's lamps, interior's
    // windows) loses its sub-texel position at 16² (a texel spans 5.6°, so its band-1 weight
    // moves by up to sin 2.8° ≈ 5%): 1.1–2.6% mean, up to 23% worst, the worst facing away
    // from the source where irradiance is small. The bounds sit above the worst measured;
    // a wrong face, cross or weight errs by tens of percent in the mean. The stronger check
    // is convergence: doubling the resolution must cut the mean error by at least 1.6×.
    constexpr double kMeanRel = 0.03;
    constexpr double kWorstRel = 0.25;
    constexpr double kConvergence = 1.0 / 1.6;
    const auto normals = fibonacciSphere(2000);
    for (const auto& file : files) {
        const image::Image img = image::readImage(file);
        const RgbImageView view{img.width, img.height, img.rgb};
        const CubeMapImage fine = cubeFromLatLong(view, 256, 1);
        const IrradianceSH eFine = irradianceFromRadiance(CubeProjection(3, 256).project(fine.view()));
        // Relative to E_256(n), floored at 10% of the mean irradiance: facing away from a
        // sun, L2 irradiance rings to near zero (or below), where a ratio means nothing.
        double meanE = 0.0;
        for (const auto& n : normals) {
            const glm::dvec3 a = evalIrradiance(eFine, n);
            meanE += (a.x + a.y + a.z) / 3.0 / double(normals.size());
        }
        auto errors = [&](int r) {
            const CubeMapImage coarse = cubeFromLatLong(view, r, 256 / r);
            const IrradianceSH eCoarse = irradianceFromRadiance(CubeProjection(3, r).project(coarse.view()));
            double sum = 0.0, worst = 0.0;
            for (const auto& n : normals) {
                const glm::dvec3 a = evalIrradiance(eFine, n);
                const glm::dvec3 b = evalIrradiance(eCoarse, n);
                const double lum = std::max((a.x + a.y + a.z) / 3.0, 0.1 * meanE);
                const double rel = glm::length(b - a) / std::sqrt(3.0) / lum;
                sum += rel;
                worst = std::max(worst, rel);
            }
            return std::pair{sum / double(normals.size()), worst};
        };
        const auto [mean, worst] = errors(16);
        const auto [mean32, worst32] = errors(32);
        std::printf("[ measure  ] %-14s order 3 vs 6x256x256: 6x16x16 mean %.3f%% worst %.3f%% | 6x32x32 mean %.3f%% worst %.3f%%\n",
                    file.filename().string().c_str(), 100 * mean, 100 * worst, 100 * mean32, 100 * worst32);
        EXPECT_LE(mean, kMeanRel) << file;
        EXPECT_LE(mean32, kConvergence * mean) << file;
        EXPECT_LE(worst, kWorstRel) << file;
    }
}
