// nimbus::prt_runtime alone, as engines build it (the runtime-only builds: GCC, clang, without
// exceptions or RTTI, aarch64 under qemu; and the full build): the .nprt file read without
// exceptions, the packed kernel against the per-vertex reference, an object lit by a probe
// volume, and LDPRT lobes turned with their frames. Nothing here needs Embree: the transfer is
// a sphere's unshadowed closed form, T_k = ρ/π Â_l Y_k(n).
#include "probe_builders.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>
#include <nimbus/prt/lobes.h>
#include <nimbus/prt/probe_lighting.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <vector>

using namespace nimbus;

namespace {

// A sphere of `vertices` random directions with its unshadowed transfer in closed form.
prt::TransferField closedFormSphere(int order, std::size_t vertices, const glm::vec3& albedo) {
    SplitMix64 rng{std::uint64_t(order) * 1000 + vertices};
    prt::TransferField f;
    f.order = order;
    f.kind = prt::TransferKind::Unshadowed;
    std::vector<double> y(std::size_t(order * order), 0.0);
    for (std::size_t v = 0; v < vertices; ++v) {
        const glm::vec3 n = test::randomDirection(rng);
        f.positions.push_back(n);
        f.normals.push_back(n);
        f.albedo.push_back(albedo);
        sh::evalBasis(order, glm::dvec3(n), y);
        for (int l = 0; l < order; ++l)
            for (int m = -l; m <= l; ++m)
                for (int c = 0; c < 3; ++c)
                    f.transfer.push_back(float(double(albedo[c]) / kPi * sh::clampedCosineCoefficient(l) * y[std::size_t(l * (l + 1) + m)]));
    }
    for (std::uint32_t v = 0; v + 2 < vertices; v += 3) f.triangles.push_back({v, v + 1, v + 2});
    return f;
}

std::vector<glm::vec3> someLighting(int order) {
    std::vector<glm::vec3> l(std::size_t(order * order));
    for (std::size_t k = 0; k < l.size(); ++k) l[k] = glm::vec3(1.0f / float(k + 1), 0.5f - 0.05f * float(k % 9), 0.3f);
    l[0] += glm::vec3(2.0f);
    return l;
}

} // namespace

// The file round-trips, and a broken one gives its message through the exception-free reader.
TEST(PrtRuntime, TheFileReadsWithoutExceptions) {
    const prt::TransferField f = closedFormSphere(4, 101, {0.8f, 0.6f, 0.4f});
    const std::vector<std::uint8_t> bytes = prt::serializeTransferFile(f);
    const prt::TransferParseResult ok = prt::tryParseTransferFile(bytes, "sphere.nprt");
    ASSERT_TRUE(ok) << ok.error;
    EXPECT_EQ(ok.field->transfer, f.transfer);
    EXPECT_EQ(ok.field->triangles, f.triangles);
    std::vector<std::uint8_t> cut(bytes.begin(), bytes.end() - 9);
    const prt::TransferParseResult bad = prt::tryParseTransferFile(cut, "cut.nprt");
    EXPECT_FALSE(bad);
    EXPECT_EQ(bad.error.rfind("cut.nprt: size: expected", 0), 0u) << bad.error;
    std::vector<std::uint8_t> magic = bytes;
    magic[0] = 'X';
    EXPECT_EQ(prt::tryParseTransferFile(magic, "m.nprt").error, "m.nprt: magic: expected NIMBUSPT (a nimbus PRT transfer file, .nprt)");
}

// The packed kernel (whatever this build compiled it to: AVX-512, AVX2, SSE2, NEON) shades as
// the per-vertex reference. kRounding: the same 3n² products summed in another order, in float.
TEST(PrtRuntime, PackedKernelMatchesTheReference) {
    constexpr double kRounding = 2e-6;
    for (const int order : {1, 3, 6, 8}) {
        const prt::TransferField f = closedFormSphere(order, 1000 + std::size_t(order), {0.7f, 0.5f, 0.3f});
        const std::vector<glm::vec3> l = someLighting(order);
        std::vector<glm::vec3> want(f.vertexCount()), got(f.vertexCount());
        prt::shade(f, l, want);
        prt::shade(prt::packTransfer(f), l, got);
        for (std::size_t v = 0; v < want.size(); ++v)
            for (int c = 0; c < 3; ++c) ASSERT_NEAR(got[v][c], want[v][c], kRounding * std::max(1.0, std::abs(double(want[v][c])))) << "order " << order;
    }
}

// Under a probe volume of uniform sky radiance L, an unshadowed object shades to ρ L, from its
// packed transfer at 1 and 8 points. kClosedForm: the order-3 clamped cosine integrates a
// constant exactly (only L0 is set): float rounding.
TEST(PrtRuntime, AProbeSkyLightsAnObject) {
    constexpr double kClosedForm = 1e-5;
    lattice::ProbeField field = test::syntheticField(3, {6, 6, 6}, 5, {0.0, 0.0, 0.0});
    const glm::vec3 L(2.0f, 1.0f, 0.5f);
    std::fill(field.sh.begin(), field.sh.end(), 0.0f);
    std::fill(field.gradients.begin(), field.gradients.end(), 0.0f);
    for (std::size_t i = 0; i < field.probeCapacity(); ++i)
        for (int c = 0; c < 3; ++c) field.sh[i * 27 + std::size_t(c)] = L[c] * float(std::sqrt(4.0 * kPi));
    const runtime::ProbeVolume probes(std::move(field));
    const glm::vec3 albedo(0.8f, 0.5f, 0.3f);
    const prt::PackedTransfer packed = prt::packTransfer(closedFormSphere(3, 333, albedo));
    prt::ObjectPose pose;
    pose.translation = {0.0, 1.3, 3.0};
    pose.scale = 0.2;
    pose.rotation = sh::rotationAboutAxis(glm::dvec3(0.0, 1.0, 0.0), 0.5);
    for (const int points : {1, 8}) {
        prt::ProbeLightingOptions o;
        o.samplePoints = points;
        o.sample.leakAware = false;
        std::vector<glm::vec3> out(packed.vertices);
        prt::shade(packed, prt::lightObject(probes, packed, pose, o), out);
        for (const glm::vec3& e : out)
            for (int c = 0; c < 3; ++c) ASSERT_NEAR(e[c], albedo[c] * L[c], kClosedForm * 2.0) << points << " points";
    }
}

// LDPRT lobes turned with every vertex's frame by R shade as the rest pose under the lighting
// turned by Rᵀ. kRounding: float frames and basis polynomials at other directions.
TEST(PrtRuntime, LobesTurnWithTheirFrames) {
    constexpr double kRounding = 1e-5;
    SplitMix64 rng{9};
    prt::LobeTransfer t;
    t.order = 4;
    t.lobes = 3;
    for (int v = 0; v < 200; ++v) {
        t.normals.push_back(test::randomDirection(rng));
        for (int j = 0; j < t.lobes; ++j) t.axes.push_back(test::randomDirection(rng));
    }
    t.coefficients.resize(200 * std::size_t(t.lobes * t.order) * 3);
    for (float& g : t.coefficients) g = float(rng.uniform() - 0.4);
    const glm::dmat3 R = sh::rotationAboutAxis(glm::normalize(glm::dvec3(0.2, 0.9, -0.4)), 2.2);
    std::vector<glm::mat3> frames;
    for (const glm::vec3& n : t.normals) frames.push_back(glm::mat3(R * Frame::fromZ(glm::normalize(glm::dvec3(n))).matrix()));
    const std::vector<glm::vec3> l = someLighting(4);
    std::vector<glm::vec3> turned(200), rest(200);
    prt::shadeLobes(t, frames, l, turned);
    prt::shadeLobes(t, {}, prt::lightingInObjectFrame(l, R), rest);
    for (std::size_t v = 0; v < turned.size(); ++v)
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(turned[v][c], rest[v][c], kRounding * std::max(1.0, std::abs(double(rest[v][c])))) << "vertex " << v;
}
