// OpenVDB fog volumes in a scene (`"type": "vdb"`, docs/scene-format.md "media"): the grid's
// voxels become σ_t per voxel, placed by the grid's own transform, and a bad file or field is
// named by the scene file, the JSON pointer and what was expected.
#include "test_data.h"

#include <nimbus/core/error.h>
#include <nimbus/scene/medium.h>
#include <nimbus/scene/scene.h>
#include <nimbus/vdb/vdb_file.h>

#include <gtest/gtest.h>

#include <openvdb/openvdb.h>

#include <filesystem>
#include <fstream>
#include <string>

using namespace nimbus;

namespace {

class VdbMedia : public ::testing::Test {
protected:
    void SetUp() override {
        openvdb::initialize();
        dir = test::scratchDir("vdb_media");
        // Voxels (0..3, 0..1, 0..2) of 0.5 m, translated by (1, 0, -1): density x + 1 at (x, y, z),
        // 0 at (3, 1, 2).
        openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
        g->setName("density");
        openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(0.5);
        xf->postTranslate(openvdb::Vec3d(1.0, 0.0, -1.0));
        g->setTransform(xf);
        auto acc = g->getAccessor();
        for (int z = 0; z < 3; ++z)
            for (int y = 0; y < 2; ++y)
                for (int x = 0; x < 4; ++x) acc.setValue(openvdb::Coord(x, y, z), float(x + 1));
        vdb::writeVdbFile(dir / "fog.vdb", {g});
    }
    void TearDown() override { std::filesystem::remove_all(dir); }

    std::filesystem::path write(const std::string& medium) {
        const auto p = dir / "level.json";
        std::ofstream(p) << R"({"environment": {"type": "constant", "radiance": [1, 1, 1]}, "media": [)" << medium << "]}";
        return p;
    }
    std::string error(const std::string& medium) {
        try {
            scene::loadScene(write(medium));
        } catch (const FileError& e) {
            return e.what();
        }
        return "";
    }
    std::filesystem::path dir;
};

} // namespace

TEST_F(VdbMedia, AGridLoadsAsExtinctionPerVoxel) {
    const scene::Scene s = scene::loadScene(write(R"({"type": "vdb", "file": "fog.vdb", "density_scale": 0.2, "albedo": 0.9, "g": 0.4})"));
    ASSERT_EQ(s.media.size(), 1u);
    const scene::Medium& m = s.media[0];
    ASSERT_TRUE(m.grid);
    EXPECT_EQ(m.grid->dims, glm::ivec3(4, 2, 3));
    // Voxel (0, 0, 0) is centred on the translation: its box starts half a voxel before it.
    EXPECT_NEAR(m.lo.x, 0.75, 1e-12);
    EXPECT_NEAR(m.lo.z, -1.25, 1e-12);
    EXPECT_NEAR(m.hi.x, 0.75 + 4 * 0.5, 1e-12);
    EXPECT_NEAR(m.density, 0.2 * 4.0, 1e-6) << "the largest extinction";
    EXPECT_NEAR(m.extinctionAt({1.0 + 0.5 * 2, 0.5, -1.0 + 0.5 * 1}), 0.2 * 3.0, 1e-6) << "voxel (2, 1, 1)";
    EXPECT_EQ(m.extinctionAt({0.7, 0.0, -1.0}), 0.0) << "outside the grid";
    EXPECT_EQ(m.g, 0.4);
    // Along +x through voxel row (y, z) = (0, 0): 0.5 m of each of 0.2, 0.4, 0.6, 0.8.
    const scene::MediumRay ray(s.media, {0.0, 0.0, -1.0}, {1.0, 0.0, 0.0});
    EXPECT_NEAR(ray.opticalDepth(), 0.5 * (0.2 + 0.4 + 0.6 + 0.8), 1e-6);
}

// A `transform` places the grid in the level on top of its own: here scaled 2×, turned 90°
// about +y and moved by (5, 1, 0). σ_t stays per metre of the world, so the voxel row that
// the unplaced test crosses in 2 m (τ = 1) is 4 m long and τ = 2. An oblique ray's optical
// depth from the DDA in the grid's frame matches a midpoint quadrature of extinctionAt in the
// world within kQuadrature: each of the at most 12 voxel faces it crosses costs the quadrature
// at most one step (1e-4 m here) of the largest extinction (0.8 /m), 1e-3 in all.
TEST_F(VdbMedia, ATransformPlacesTheGrid) {
    constexpr double kQuadrature = 1e-3;
    const scene::Scene s = scene::loadScene(write(R"({"type": "vdb", "file": "fog.vdb", "density_scale": 0.2, "albedo": 0.9,
        "transform": {"translate": [5, 1, 0], "rotate": {"axis": [0, 1, 0], "degrees": 90}, "scale": 2}})"));
    const scene::Medium& m = s.media[0];
    ASSERT_TRUE(m.placed);
    auto world = [&](const glm::dvec3& local) { return glm::dvec3(m.localToWorld * glm::dvec4(local, 1.0)); };
    // Voxel (2, 1, 1)'s centre in the grid's frame is (2, 0.5, -0.5); rotating +x to -z.
    const glm::dvec3 c = world({2.0, 0.5, -0.5});
    EXPECT_NEAR(c.x, 5.0 - 1.0, 1e-12);
    EXPECT_NEAR(c.y, 1.0 + 1.0, 1e-12);
    EXPECT_NEAR(c.z, -4.0, 1e-12);
    EXPECT_NEAR(m.extinctionAt(c), 0.2 * 3.0, 1e-6) << "voxel (2, 1, 1), placed";
    EXPECT_EQ(m.extinctionAt({2.0, 0.5, -0.5}), 0.0) << "where it was before it was placed";
    // The row (y, z) = (0, 0) of the grid, now along -z.
    const glm::dvec3 o = world({0.0, 0.0, -1.0}), d = glm::normalize(world({1.0, 0.0, -1.0}) - o);
    EXPECT_NEAR(scene::MediumRay(s.media, o, d).opticalDepth(), 2.0 * 0.5 * (0.2 + 0.4 + 0.6 + 0.8), 1e-6);
    // An oblique ray, in world metres.
    const glm::dvec3 from = world({0.5, -0.5, -1.5}), to = world({2.9, 0.9, 0.2});
    const glm::dvec3 along = glm::normalize(to - from);
    const double length = glm::length(to - from);
    const int steps = int(length / 1e-4);
    double quadrature = 0.0;
    for (int k = 0; k < steps; ++k) quadrature += m.extinctionAt(from + (k + 0.5) * (length / steps) * along) * (length / steps);
    const double tau = scene::MediumRay(s.media, from, along, length).opticalDepth();
    EXPECT_GT(tau, 0.5);
    EXPECT_NEAR(tau, quadrature, kQuadrature);
    // Its world bounds: the corners where the transform puts them.
    for (int corner = 0; corner < 8; ++corner) EXPECT_TRUE(m.contains(m.corner(corner) * (1 - 1e-12) + 1e-12 * c)) << corner;
}

TEST_F(VdbMedia, BadFilesAndFieldsAreNamed) {
    const auto expectError = [&](const std::string& medium, const std::string& needle) {
        const std::string msg = error(medium);
        EXPECT_NE(msg.find("level.json"), std::string::npos) << msg;
        EXPECT_NE(msg.find(needle), std::string::npos) << "expected '" << needle << "' in: " << msg;
    };
    expectError(R"({"type": "vdb", "file": "fog.vdb", "grid": "smoke", "albedo": 0.9})",
                "/media/0/file: " + (dir / "fog.vdb").string() + ": no grid named 'smoke'; the file has 'density' (float) (choose one by its name: /media/0/grid)");
    expectError(R"({"type": "vdb", "file": "none.vdb", "albedo": 0.9})", "/media/0/file: no such file 'none.vdb'");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "density_scale": -1, "albedo": 0.9})", "/media/0/density_scale: expected a non-negative number");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "density_scale": 5e5, "albedo": 0.9})", "/media/0/density_scale: the grid's largest density");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "albedo": 2})", "/media/0/albedo: expected a single-scattering albedo in [0, 1]");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "albedo": 0.5, "min": [0, 0, 0]})", "/media/0/min: unknown key 'min'");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "albedo": 0.5, "transform": {"scale": [1, 0, 1]}})",
                "/media/0/transform: expected an invertible affine transform");
    expectError(R"({"type": "vdb", "file": "fog.vdb", "albedo": 0.5, "transform": {"translate": [1e9, 0, 0]}})",
                "/media/0/transform: expected coordinates within");
    std::ofstream(dir / "cut.vdb") << "not a vdb";
    expectError(R"({"type": "vdb", "file": "cut.vdb", "albedo": 0.5})", "/media/0/file: " + (dir / "cut.vdb").string() + ": not a readable OpenVDB file");
}
