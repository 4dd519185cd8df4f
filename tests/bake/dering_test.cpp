// bake::dering (nimbus/bake/representation.h): a probe holding a bright sun as a delta in L2
// rings to the closed-form minimum −0.0396 E facing away from it; deringed, its irradiance is
// non-negative at 10⁵ random directions (not only the ones it was checked at), no blurrier than
// the margin asks, with its sky layer and gradients windowed alike; a probe that never rings
// is left bit for bit.
#include <nimbus/bake/representation.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/random.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/windowing.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

using namespace nimbus;

namespace {
// The irradiance of probe `i`'s channel 0 at direction d (its SH convolved with the clamped cosine).
double irradianceAt(const lattice::ProbeField& f, std::size_t i, const glm::dvec3& d) {
    const std::size_t n = std::size_t(f.coefficientCount());
    std::vector<double> y(n);
    sh::evalBasis(f.order, d, y);
    double e = 0.0;
    for (std::size_t k = 0; k < n; ++k) e += sh::clampedCosineCoefficient(sh::bandOf(int(k))) * double(f.sh[(i * n + k) * 3]) * y[k];
    return e;
}
} // namespace

TEST(Dering, ASunInL2IsLiftedToNonNegativeAndNothingElseChanges) {
    const double sunE = 1e5;                 // [W/m²] facing the sun
    const glm::dvec3 sunDir = glm::normalize(glm::dvec3(0.4, 0.75, 0.53));
    lattice::ProbeField f;
    f.order = 3;
    f.layout.dims = {2, 2, 2};
    f.hasGradients = true;
    f.hasSky = true;
    f.allocate({{0, 0, 0}});
    const std::size_t n = 9;
    std::vector<double> y(n);
    sh::evalBasis(3, sunDir, y);
    for (std::size_t i = 0; i < 8; ++i) {
        f.flags[i] = lattice::kProbeValid;
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t c = 0; c < 3; ++c) {
                // Probe 0: the sun as a delta (L_lm = E Y_lm(ω_s)); the others: a uniform sky of 10.
                const double v = i == 0 ? sunE * y[k] : (k == 0 ? 10.0 * std::sqrt(4.0 * kPi) : 0.0);
                f.sh[(i * n + k) * 3 + c] = float(v);
                f.sky[(i * n + k) * 3 + c] = float(0.5 * v);
                for (std::size_t a = 0; a < 3; ++a) f.gradients[((i * n + k) * 3 + c) * 3 + a] = float(0.1 * v);
            }
    }
    const lattice::ProbeField before = f;

    // The closed form: E Σ_l Â_l (2l + 1)/(4π) P_l(cos θ) = E (0.09375 + 0.5 x + 0.46875 x²),
    // least at x = −8/15: −0.03958 E.
    SplitMix64 rng(3);
    std::vector<glm::dvec3> dirs;
    for (int k = 0; k < 100000; ++k) {
        const double z = 2.0 * rng.uniform() - 1.0, phi = 2.0 * kPi * rng.uniform(), r = std::sqrt(1.0 - z * z);
        dirs.push_back({r * std::cos(phi), r * std::sin(phi), z});
    }
    double least = 1e30;
    for (const glm::dvec3& d : dirs) least = std::min(least, irradianceAt(before, 0, d));
    EXPECT_NEAR(least / sunE, -0.03958, 2e-4) << "the delta's ringing, facing away from the sun";

    const bake::DeringReport report = bake::dering(f);
    EXPECT_EQ(report.probes, 8u);
    EXPECT_EQ(report.windowed, 1u);
    EXPECT_EQ(report.skipped, 0u);
    EXPECT_GT(report.largestLambda, 0.0);
    const double mean = 0.25 * sunE; // Â_0 L_00 Y_00 = E / 4
    least = 1e30;
    for (const glm::dvec3& d : dirs) least = std::min(least, irradianceAt(f, 0, d));
    EXPECT_GE(least, 0.0) << "non-negative between the directions it was checked at too";
    // The weakest window: at the 1,024 checked directions the least is the margin, to the
    // bisection's 1e-3 in λ (which moves it well under 1% of the mean).
    double checked = 1e30;
    for (const glm::dvec3& d : sh::fibonacciSphere(bake::kDeringDirections)) checked = std::min(checked, irradianceAt(f, 0, d));
    EXPECT_GE(checked, bake::kDeringMargin * mean * (1.0 - 1e-6));
    EXPECT_LE(checked, bake::kDeringMargin * mean + 0.01 * mean);
    // One window for all of the probe's data, w_l = exp(−λ l(l+1)); the mean kept.
    const std::vector<double> w = sh::heatKernelWeights(report.largestLambda, 3);
    for (std::size_t k = 0; k < n; ++k) {
        const double wk = w[std::size_t(sh::bandOf(int(k)))];
        EXPECT_FLOAT_EQ(f.sh[k * 3], float(double(before.sh[k * 3]) * wk)) << k;
        EXPECT_FLOAT_EQ(f.sky[k * 3 + 1], float(double(before.sky[k * 3 + 1]) * wk)) << k;
        EXPECT_FLOAT_EQ(f.gradients[(k * 3 + 2) * 3 + 1], float(double(before.gradients[(k * 3 + 2) * 3 + 1]) * wk)) << k;
    }
    EXPECT_EQ(f.sh[0], before.sh[0]) << "w_0 = 1: the mean is kept";
    // The uniform probes never ring: untouched, bit for bit.
    for (std::size_t i = n * 3; i < f.sh.size(); ++i) ASSERT_EQ(f.sh[i], before.sh[i]) << i;
    // Deringing a deringed field changes nothing more.
    const lattice::ProbeField once = f;
    EXPECT_EQ(bake::dering(f).windowed, 0u);
    EXPECT_EQ(f.sh, once.sh);
}
