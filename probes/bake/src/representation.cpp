// Cheaper representations of a baked field (nimbus/bake/representation.h).
#include <nimbus/bake/representation.h>

#include <nimbus/bake/capture_pass.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/windowing.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <span>
#include <string>
#include <vector>

namespace nimbus::bake {

namespace {

// The first m of every n-coefficient block of `values` (`per` floats a coefficient).
Array<float> firstCoefficients(const Array<float>& values, std::size_t n, std::size_t m, std::size_t per) {
    if (values.empty()) return {};
    const std::size_t probes = values.size() / (n * per);
    Array<float> out(probes * m * per);
    for (std::size_t i = 0; i < probes; ++i)
        std::copy_n(values.begin() + std::ptrdiff_t(i * n * per), m * per, out.begin() + std::ptrdiff_t(i * m * per));
    return out;
}

void truncateLevel(lattice::ProbeField& f, int order) {
    const std::size_t n = std::size_t(f.coefficientCount()), m = std::size_t(order) * std::size_t(order);
    f.sh = firstCoefficients(f.sh, n, m, 3);
    f.sky = firstCoefficients(f.sky, n, m, 3);
    f.gradients = firstCoefficients(f.gradients, n, m, 9);
    f.order = order;
}

void foldLevel(const scene::RayTracer& tracer, lattice::ProbeField& f, std::size_t level, std::uint64_t seed, bool areaLights) {
    const std::size_t n = std::size_t(f.coefficientCount());
    tbb::parallel_for(std::size_t(0), f.probeCapacity(), [&](std::size_t i) {
        if (!f.inLattice(i)) return;
        const glm::dvec3 pos = probePosition(f, i);
        float* sh = f.shOf(i);
        std::vector<double> y(n);
        for (std::size_t l = 0; l < f.runtimeLights.size(); ++l) {
            const lattice::RuntimeLight& light = f.runtimeLights[l];
            if (lattice::isAreaLight(light.type)) continue;
            const lattice::Incident in = lattice::incidentLight(light, glm::vec3(pos));
            const glm::dvec3 e = double(f.visibilityOf(i)[l]) * glm::dvec3(in.irradiance);
            sh::evalBasis(f.order, glm::dvec3(in.towards), y);
            for (std::size_t k = 0; k < n; ++k)
                for (int ch = 0; ch < 3; ++ch) sh[3 * k + std::size_t(ch)] += float(y[k] * e[ch]);
        }
        if (!areaLights) return;
        SplitMix64 rng(streamSeed(streamSeed(streamSeed(seed, 0xf01dedull), level), i));
        const sh::RadianceSH area = cubemap::areaLightsSH(tracer, pos, f.order, kAreaLightSamples, rng, cubemap::LightSet::Runtime);
        for (std::size_t k = 0; k < n; ++k)
            for (int ch = 0; ch < 3; ++ch) sh[3 * k + std::size_t(ch)] += float(area[k][ch]);
    });
    f.runtimeLights.clear();
    f.visibility.clear();
    f.edgeDistance.clear();
    f.hasEdgeDistances = false;
    f.hasGradients = false;
    f.gradients.clear();
}

} // namespace

lattice::ProbeField truncatedOrder(const lattice::ProbeField& field, int order) {
    if (order < 1 || order > field.order)
        throw InvalidArgument("truncatedOrder: expected an order of 1 to the field's " + std::to_string(field.order) + ", got " + std::to_string(order));
    lattice::ProbeField out = field;
    for (std::size_t k = 0; k <= out.levels.size(); ++k) truncateLevel(out.level(k), order);
    return out;
}

lattice::ProbeField lightsInSH(const scene::RayTracer& tracer, const lattice::ProbeField& field, std::uint64_t seed) {
    bool areaLights = false;
    for (const lattice::RuntimeLight& l : field.runtimeLights) areaLights = areaLights || lattice::isAreaLight(l.type);
    lattice::ProbeField out = field;
    for (std::size_t k = 0; k <= out.levels.size(); ++k) foldLevel(tracer, out.level(k), k, seed, areaLights);
    return out;
}

namespace {

// One level's probes (Note in representation.h): `basis` is Y_k at the test directions
// (direction-major), `scale` the clamped cosine's Â_l per coefficient.
void deringLevel(lattice::ProbeField& f, const std::vector<double>& basis, const std::vector<double>& scale, DeringReport& report) {
    const std::size_t n = std::size_t(f.coefficientCount()), dirs = basis.size() / n;
    const int order = f.order;
    std::vector<double> lambdas(f.probeCapacity(), 0.0);
    std::vector<std::uint8_t> state(f.probeCapacity(), 0); // 0 untouched, 1 checked, 2 windowed, 3 skipped
    tbb::parallel_for(std::size_t(0), f.probeCapacity(), [&](std::size_t i) {
        if (f.flags[i] == 0) return; // padding or unallocated: no light to keep
        const float* sh = &f.sh[i * n * 3];
        std::array<double, 3> mean{};
        for (int c = 0; c < 3; ++c) mean[std::size_t(c)] = scale[0] * double(sh[c]) * basis[0];
        state[i] = 1;
        if (mean[0] <= 0.0 || mean[1] <= 0.0 || mean[2] <= 0.0) {
            if (mean[0] < 0.0 || mean[1] < 0.0 || mean[2] < 0.0) state[i] = 3;
            return;
        }
        // Lifted enough under the window exp(−λ l(l+1)) at every direction and channel?
        auto lifted = [&](double lambda) {
            const std::vector<double> w = sh::heatKernelWeights(lambda, order);
            std::vector<double> e(n * 3);
            for (std::size_t k = 0; k < n; ++k)
                for (std::size_t c = 0; c < 3; ++c) e[k * 3 + c] = w[std::size_t(sh::bandOf(int(k)))] * scale[k] * double(sh[k * 3 + c]);
            for (std::size_t d = 0; d < dirs; ++d) {
                const double* y = &basis[d * n];
                for (std::size_t c = 0; c < 3; ++c) {
                    double v = 0.0;
                    for (std::size_t k = 0; k < n; ++k) v += e[k * 3 + c] * y[k];
                    if (v < kDeringMargin * mean[c]) return false;
                }
            }
            return true;
        };
        if (lifted(0.0)) return;
        double lo = 0.0, hi = 1e-4;
        while (!lifted(hi)) {
            lo = hi;
            hi *= 2.0; // as λ grows only the mean is left, which is lifted: this ends
            if (hi > 1e6) break;
        }
        while (hi - lo > 1e-3 * hi) {
            const double mid = 0.5 * (lo + hi);
            (lifted(mid) ? hi : lo) = mid;
        }
        lambdas[i] = hi;
        state[i] = 2;
    });
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (state[i] == 0) continue;
        ++report.probes;
        if (state[i] == 3) ++report.skipped;
        if (state[i] != 2) continue;
        ++report.windowed;
        report.largestLambda = std::max(report.largestLambda, lambdas[i]);
        const std::vector<double> w = sh::heatKernelWeights(lambdas[i], order);
        for (std::size_t k = 0; k < n; ++k) {
            const float wk = float(w[std::size_t(sh::bandOf(int(k)))]);
            for (std::size_t c = 0; c < 3; ++c) {
                f.sh[(i * n + k) * 3 + c] *= wk;
                if (!f.sky.empty()) f.sky[(i * n + k) * 3 + c] *= wk;
                if (!f.gradients.empty())
                    for (std::size_t a = 0; a < 3; ++a) f.gradients[((i * n + k) * 3 + c) * 3 + a] *= wk;
            }
        }
    }
}

} // namespace

DeringReport dering(lattice::ProbeField& field) {
    const int order = field.order;
    const std::size_t n = std::size_t(field.coefficientCount());
    const std::vector<glm::dvec3> dirs = sh::fibonacciSphere(kDeringDirections);
    std::vector<double> basis(dirs.size() * n), scale(n);
    for (std::size_t d = 0; d < dirs.size(); ++d) sh::evalBasis(order, dirs[d], std::span<double>(&basis[d * n], n));
    for (std::size_t k = 0; k < n; ++k) scale[k] = sh::clampedCosineCoefficient(sh::bandOf(int(k)));
    DeringReport report;
    for (std::size_t k = 0; k <= field.levels.size(); ++k) deringLevel(field.level(k), basis, scale, report);
    return report;
}

} // namespace nimbus::bake
