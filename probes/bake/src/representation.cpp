// Cheaper representations of a baked field (nimbus/bake/representation.h).
#include <nimbus/bake/representation.h>

#include <nimbus/bake/capture_pass.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/cubemap/capture.h>
#include <nimbus/lattice/runtime_light.h>
#include <nimbus/sh/basis.h>

#include <tbb/parallel_for.h>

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

} // namespace nimbus::bake
