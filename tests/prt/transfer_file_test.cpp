// The .nprt file (round trip, bad input refused by name, atomic write) and shading a transfer
// under a lighting, rotated with its object (nimbus/prt/transfer_field.h).
#include "file_edits.h"
#include "sphere_transfer.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/core/binary_io.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/fields/shapes.h>
#include <nimbus/prt/lobe_fit.h>
#include <nimbus/prt/neighbourhood_bake.h>
#include <nimbus/prt/transfer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/rotation.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <bit>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

using namespace nimbus;
using test::rechecksum;
using test::sphereTransfer;

namespace {

std::string error(const std::vector<std::uint8_t>& bytes) {
    try {
        (void)prt::parseTransferFile(bytes, "bad.nprt");
    } catch (const FileError& e) {
        return e.what();
    }
    return "";
}


} // namespace

// A field writes and reads back bit for bit (atomically, through writeTransferFile), and every
// header field, size and value a reader checks is refused by name.
TEST(PrtFile, RoundTripsAndRefusesBadInputByName) {
    prt::TransferField f = sphereTransfer(3, prt::TransferKind::Interreflected, {0.5, 0.6, 0.7});
    const auto dir = test::scratchDir("nprt");
    prt::writeTransferFile(dir / "sphere.nprt", f);
    const prt::TransferField g = prt::parseTransferFile(readFileBytes(dir / "sphere.nprt", "a PRT transfer"), "sphere.nprt");
    EXPECT_EQ(g.order, f.order);
    EXPECT_EQ(g.kind, f.kind);
    EXPECT_EQ(g.positions, f.positions);
    EXPECT_EQ(g.normals, f.normals);
    EXPECT_EQ(g.albedo, f.albedo);
    EXPECT_EQ(g.transfer, f.transfer);
    ASSERT_FALSE(f.triangles.empty());
    EXPECT_EQ(g.triangles, f.triangles);
    EXPECT_EQ(g.bounces, f.bounces);
    EXPECT_EQ(g.converged, f.converged);
    EXPECT_EQ(g.lastChange, f.lastChange);
    for (const auto& e : std::filesystem::directory_iterator(dir)) EXPECT_EQ(e.path().filename(), "sphere.nprt") << "no temporary left";

    const std::vector<std::uint8_t> good = prt::serializeTransferFile(f);
    const auto with = [&](std::size_t at, std::uint32_t value) {
        std::vector<std::uint8_t> b = good;
        for (int k = 0; k < 4; ++k) b[at + std::size_t(k)] = std::uint8_t(value >> (8 * k));
        rechecksum(b);
        return error(b);
    };
    std::vector<std::uint8_t> magic = good;
    magic[0] = 'X';
    EXPECT_NE(error(magic).find("bad.nprt: magic: expected NIMBUSPT"), std::string::npos) << error(magic);
    EXPECT_NE(with(8, 3).find("header: version: expected 1 or 2, got 3"), std::string::npos);
    EXPECT_NE(with(12, 48).find("header: size: expected 56 for version 2, got 48"), std::string::npos);
    EXPECT_NE(with(16, 9).find("header: order: expected 1 to 8, got 9"), std::string::npos);
    EXPECT_NE(with(20, 3).find("header: kind: expected 0 (unshadowed), 1 (shadowed) or 2 (interreflected), got 3"), std::string::npos);
    EXPECT_NE(with(36, 17).find("header: flags: unknown bits 16"), std::string::npos);
    EXPECT_NE(with(36, 9).find("header: flags: a ground coupling (bit 3) needs the neighbourhood transfer (bit 2)"), std::string::npos);
    EXPECT_NE(with(36, 4).find("with a neighbourhood transfer"), std::string::npos) << "the neighbourhood flag without its section";
    EXPECT_NE(with(36, 2).find("size: expected at least"), std::string::npos) << "the lobe flag without a lobe section";
    EXPECT_NE(with(16, 4).find("size: expected"), std::string::npos) << "order 4 wants more bytes";
    std::vector<std::uint8_t> truncated(good.begin(), good.end() - 9);
    EXPECT_NE(error(truncated).find("bad.nprt: size: expected"), std::string::npos) << error(truncated);
    std::vector<std::uint8_t> corrupted = good;
    corrupted[100] ^= 1;
    EXPECT_NE(error(corrupted).find("checksum: mismatch"), std::string::npos) << error(corrupted);
    constexpr std::size_t kHeader = 56;
    const std::size_t firstTriangle = kHeader + 9 * 4 * f.vertexCount(), firstTransfer = firstTriangle + 12 * f.triangles.size();
    EXPECT_NE(with(firstTriangle + 4, std::uint32_t(f.vertexCount())).find("triangles: triangle 0: vertex " + std::to_string(f.vertexCount()) + ": expected less than"),
              std::string::npos);
    EXPECT_NE(with(firstTransfer, std::bit_cast<std::uint32_t>(std::numeric_limits<float>::quiet_NaN())).find("transfer: value 0: expected a finite number"),
              std::string::npos);
    EXPECT_NE(with(firstTransfer, std::bit_cast<std::uint32_t>(2e6f)).find("transfer: value 0: expected a finite number of magnitude at most 1e6"),
              std::string::npos) << "a finite value no precompute writes, whose shading would overflow (fuzz_prt)";
    EXPECT_NE(with(kHeader + 6 * 4 * f.vertexCount(), std::bit_cast<std::uint32_t>(2.0f)).find("albedo: vertex 0: expected values from 0 to 1"), std::string::npos);
    EXPECT_NE(with(kHeader + 3 * 4 * f.vertexCount(), std::bit_cast<std::uint32_t>(2.0f)).find("normals: vertex 0: expected a unit vector or zero"), std::string::npos);

    // A version 1 file (last wave's: a 48-byte header, no triangles) still reads, without them.
    std::vector<std::uint8_t> v1(good.begin(), good.begin() + 48);
    v1[8] = 1;
    v1[12] = 48;
    v1.insert(v1.end(), good.begin() + kHeader, good.begin() + std::ptrdiff_t(firstTriangle));
    v1.insert(v1.end(), good.begin() + std::ptrdiff_t(firstTransfer), good.end());
    rechecksum(v1);
    const prt::TransferField old = prt::parseTransferFile(v1, "old.nprt");
    EXPECT_TRUE(old.triangles.empty());
    EXPECT_EQ(old.transfer, f.transfer);
    EXPECT_EQ(old.normals, f.normals);

    // Lobes (LDPRT) round trip, and their count and axes are checked.
    prt::TransferField withLobes = f;
    withLobes.lobes = prt::fitLobes(f, 3);
    const std::vector<std::uint8_t> lobed = prt::serializeTransferFile(withLobes);
    EXPECT_EQ(lobed.size(), good.size() + 4 + 12 * 3 * f.vertexCount() * (1 + std::size_t(f.order)));
    const prt::TransferField back = prt::parseTransferFile(lobed, "lobes.nprt");
    EXPECT_EQ(back.lobes.lobes, 3);
    EXPECT_EQ(back.lobes.axes, withLobes.lobes.axes);
    EXPECT_EQ(back.lobes.coefficients, withLobes.lobes.coefficients);
    EXPECT_EQ(back.lobes.normals, f.normals);
    EXPECT_EQ(back.transfer, f.transfer);
    const std::size_t lobeAt = good.size() - 8;
    const auto lobedWith = [&](std::size_t at, std::uint32_t value) {
        std::vector<std::uint8_t> b = lobed;
        for (int k = 0; k < 4; ++k) b[at + std::size_t(k)] = std::uint8_t(value >> (8 * k));
        rechecksum(b);
        return error(b);
    };
    EXPECT_NE(lobedWith(lobeAt, 9).find("lobes: count: expected 1 to 8, got 9"), std::string::npos) << lobedWith(lobeAt, 9);
    EXPECT_NE(lobedWith(lobeAt, 2).find("with 2 lobes"), std::string::npos) << "two lobes want fewer bytes";
    EXPECT_NE(lobedWith(lobeAt + 4, std::bit_cast<std::uint32_t>(2.0f)).find("lobes: axes: axis 0: expected a unit vector"), std::string::npos);
    EXPECT_NE(lobedWith(lobed.size() - 12, std::bit_cast<std::uint32_t>(std::numeric_limits<float>::infinity())).find("lobes: coefficients: value"),
              std::string::npos);
    withLobes.lobes.axes.pop_back();
    EXPECT_THROW(prt::serializeTransferFile(withLobes), InvalidArgument);

    // A neighbourhood transfer round-trips after the lobes, and its fields are checked.
    prt::TransferField both = f;
    both.lobes = prt::fitLobes(f, 2);
    prt::NeighbourhoodOptions no;
    no.resolution = 4;
    no.directions = 64;
    both.neighbourhood = prt::computeNeighbourhood(f, no);
    const std::vector<std::uint8_t> nbBytes = prt::serializeTransferFile(both);
    const prt::TransferField nb = prt::parseTransferFile(nbBytes, "nb.nprt");
    EXPECT_EQ(nb.neighbourhood.resolution, 4);
    EXPECT_EQ(nb.neighbourhood.transfer, both.neighbourhood.transfer);
    EXPECT_EQ(nb.neighbourhood.size, both.neighbourhood.size);
    EXPECT_EQ(nb.neighbourhood.planeY, both.neighbourhood.planeY);
    EXPECT_EQ(nb.lobes.coefficients, both.lobes.coefficients);
    const std::size_t nbAt = nbBytes.size() - 8 - 4 * 16 * 9 * 3 - 20;
    const auto nbWith = [&](std::size_t at, std::uint32_t value) {
        std::vector<std::uint8_t> b = nbBytes;
        for (int k = 0; k < 4; ++k) b[at + std::size_t(k)] = std::uint8_t(value >> (8 * k));
        rechecksum(b);
        return error(b);
    };
    EXPECT_NE(nbWith(nbAt, 1).find("neighbourhood: resolution: expected 2 to 1024, got 1"), std::string::npos) << nbWith(nbAt, 1);
    EXPECT_NE(nbWith(nbAt + 16, std::bit_cast<std::uint32_t>(-1.0f)).find("neighbourhood: size: expected a finite number > 0"), std::string::npos);
    EXPECT_NE(nbWith(nbAt + 20, std::bit_cast<std::uint32_t>(3e6f)).find("neighbourhood: transfer: value 0"), std::string::npos);
    // Its ground coupling round-trips after it, checked the same way.
    prt::TransferField coupled = both;
    no.groundCoupling = true;
    coupled.neighbourhood = prt::computeNeighbourhood(f, no);
    const std::vector<std::uint8_t> gBytes = prt::serializeTransferFile(coupled);
    EXPECT_EQ(gBytes.size(), nbBytes.size() + 12 * 9 * f.vertexCount()) << "12 n² V bytes more";
    const prt::TransferField gf = prt::parseTransferFile(gBytes, "ground.nprt");
    EXPECT_EQ(gf.neighbourhood.ground, coupled.neighbourhood.ground);
    EXPECT_EQ(gf.neighbourhood.transfer, coupled.neighbourhood.transfer);
    std::vector<std::uint8_t> badGround = gBytes;
    const std::uint32_t inf = std::bit_cast<std::uint32_t>(std::numeric_limits<float>::infinity());
    for (int k = 0; k < 4; ++k) badGround[badGround.size() - 12 + std::size_t(k)] = std::uint8_t(inf >> (8 * k));
    rechecksum(badGround);
    EXPECT_NE(error(badGround).find("neighbourhood: ground coupling: value"), std::string::npos) << error(badGround);
    std::vector<std::uint8_t> cut(gBytes.begin(), gBytes.end() - 12);
    rechecksum(cut);
    EXPECT_NE(error(cut).find("and its ground coupling"), std::string::npos) << error(cut);
    coupled.neighbourhood.ground.pop_back();
    EXPECT_THROW(prt::serializeTransferFile(coupled), InvalidArgument);
    both.neighbourhood.transfer.pop_back();
    EXPECT_THROW(prt::serializeTransferFile(both), InvalidArgument);

    f.triangles.front().y = std::uint32_t(f.vertexCount());
    EXPECT_THROW(prt::serializeTransferFile(f), InvalidArgument);
    f.triangles.front().y = 0;
    f.transfer.pop_back();
    EXPECT_THROW(prt::serializeTransferFile(f), InvalidArgument);
    std::filesystem::remove_all(dir);
}

// Shading a sphere's unshadowed transfer gives ρ/π times the lighting's irradiance at each
// vertex's normal, in the world, whatever the object's rotation (the lighting turned into its
// frame by lightingInObjectFrame); under a uniform sky of radiance L it is ρ L everywhere.
// kQuadrature: the transfer's error (7e-5 of ρ a coefficient, nine coefficients) against
// lighting coefficients of order 1: 2e-3 of the exit radiance's scale.
TEST(PrtFile, ShadingIsTheIrradianceWhateverTheRotation) {
    constexpr double kQuadrature = 2e-3;
    const glm::dvec3 albedo(0.8, 0.5, 0.3);
    const prt::TransferField f = sphereTransfer(3, prt::TransferKind::Unshadowed, albedo);
    // A sky of 1 plus a disc lobe from an oblique direction, per channel a little different.
    std::vector<glm::vec3> world(9, glm::vec3(0.0f));
    const std::vector<double> lobe = sh::discSH(3, glm::normalize(glm::dvec3(0.3, 0.8, -0.5)), 0.3);
    world[0] = glm::vec3(float(std::sqrt(4 * kPi)));
    for (int k = 0; k < 9; ++k) world[std::size_t(k)] += glm::vec3(float(2 * lobe[std::size_t(k)]), float(1.5 * lobe[std::size_t(k)]), float(lobe[std::size_t(k)]));
    std::vector<glm::vec3> out(f.vertexCount());
    std::vector<double> y(9);
    for (const double angle : {0.0, 0.7, 2.5}) {
        const glm::dmat3 R = sh::rotationAboutAxis(glm::normalize(glm::dvec3(1, 2, 0.5)), angle);
        prt::shade(f, prt::lightingInObjectFrame(world, R), out);
        double worst = 0.0;
        for (std::size_t v = 0; v < f.vertexCount(); ++v) {
            sh::evalBasis(3, R * glm::dvec3(f.normals[v]), y);
            for (int c = 0; c < 3; ++c) {
                double e = 0.0;
                for (int k = 0; k < 9; ++k) e += sh::clampedCosineCoefficient(sh::bandOf(k)) * y[std::size_t(k)] * double(world[std::size_t(k)][c]);
                worst = std::max(worst, std::abs(double(out[v][c]) - albedo[c] / kPi * e) / albedo[c]);
            }
        }
        EXPECT_LE(worst, kQuadrature) << "rotation " << angle;
    }
    std::vector<glm::vec3> sky(9, glm::vec3(0.0f));
    sky[0] = glm::vec3(float(std::sqrt(4 * kPi)) * 2.0f); // radiance 2
    prt::shade(f, prt::lightingInObjectFrame(sky, sh::rotationAboutAxis({0, 0, 1}, 1.0)), out);
    for (std::size_t v = 0; v < f.vertexCount(); ++v)
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(double(out[v][c]), 2 * albedo[c], 2 * kQuadrature) << "ρ L, vertex " << v;
    EXPECT_THROW(prt::shade(f, std::span<const glm::vec3>(sky.data(), 4), out), InvalidArgument);
}
