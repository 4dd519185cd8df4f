// Scene loading and validation: the bundled scenes load, and every invalid input the
// format documents gives an error naming the file, the field and what was expected.
#include "foreign_image.h"
#include "scene_builders.h"
#include "test_data.h"

#include <nimbus/core/error.h>
#include <nimbus/image/image.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/scene/scene.h>
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/cubemap.h>
#include <nimbus/sh/projection.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <vector>

using namespace nimbus;

namespace {

class SceneFiles : public ::testing::Test {
protected:
    void SetUp() override {
        dir = test::scratchDir("scene");
        std::ofstream(dir / "quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        std::ofstream(dir / "flat.obj") << "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n";
        std::ofstream(dir / "points.obj") << "v 0 0 0\nv 1 0 0\n";
    }
    void TearDown() override { std::filesystem::remove_all(dir); }

    std::filesystem::path write(const std::string& json) {
        const auto p = dir / "level.json";
        std::ofstream(p) << json;
        return p;
    }
    // Loads `json` and returns the error message (empty if it loaded).
    std::string error(const std::string& json) {
        try {
            scene::loadScene(write(json));
        } catch (const FileError& e) {
            return e.what();
        }
        return "";
    }
    static std::string withLight(const std::string& rest) {
        return R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}},
                   "meshes": [{"file": "quad.obj", "material": "white"}],)" + rest + "}";
    }
    std::filesystem::path dir;
};

#define EXPECT_ERROR(json, needle)                                                                   \
    do {                                                                                             \
        const std::string msg = error(json);                                                         \
        EXPECT_NE(msg.find("level.json"), std::string::npos) << "message must name the file: " << msg; \
        EXPECT_NE(msg.find(needle), std::string::npos) << "expected '" << (needle) << "' in: " << msg; \
    } while (false)

} // namespace

TEST_F(SceneFiles, AValidSceneLoads) {
    const auto p = write(withLight(R"("lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]}],
        "environment": {"type": "constant", "radiance": [0.1, 0.1, 0.1]},
        "probe_volumes": [{"min": [0, 0, 0], "max": [1, 1, 1]}])"));
    const scene::Scene s = scene::loadScene(p);
    EXPECT_EQ(s.meshes.size(), 1u);
    EXPECT_EQ(s.triangleCount(), 2u);
    EXPECT_EQ(s.lights.size(), 1u);
    EXPECT_EQ(s.probeVolumes.size(), 1u);
    EXPECT_EQ(s.environment.eval({0, 1, 0}), glm::dvec3(0.1));
}

TEST_F(SceneFiles, TransformsApply) {
    const auto p = write(withLight(R"("lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]}])"));
    // Replace the mesh with a transformed one.
    std::ofstream(p) << R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}},
        "meshes": [{"file": "quad.obj", "material": "white",
                    "transform": {"translate": [10, 0, 0], "rotate": {"axis": [0, 0, 1], "degrees": 90}, "scale": 2}}],
        "environment": {"type": "constant", "radiance": [1, 1, 1]}})";
    const scene::Scene s = scene::loadScene(p);
    // (1, 0, 0) → scale 2 → rotate 90° about Z → (0, 2, 0) → translate → (10, 2, 0).
    const glm::vec3 v = s.meshes[0].positions[1];
    EXPECT_NEAR(v.x, 10.0f, 1e-5f);
    EXPECT_NEAR(v.y, 2.0f, 1e-5f);
}

// A mirroring transform keeps each face's front where it was (the quad faces +Z either way),
// and a vertex that is not finite, in the file or after the transform, is an error naming
// the mesh file and the vertex rather than a silently dropped "degenerate" triangle.
TEST_F(SceneFiles, MirrorTransformsKeepWindingAndNonFiniteVerticesAreNamed) {
    auto frontOfFirstTriangle = [&](const std::string& transform) {
        std::ofstream(dir / "level.json") << R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}},
            "meshes": [{"file": "quad.obj", "material": "white", "transform": )" << transform << R"(}],
            "environment": {"type": "constant", "radiance": [1, 1, 1]}})";
        const scene::Scene s = scene::loadScene(dir / "level.json");
        const scene::Mesh& m = s.meshes[0];
        const glm::uvec3 t = m.triangles[0];
        return glm::normalize(glm::cross(glm::dvec3(m.positions[t.y] - m.positions[t.x]), glm::dvec3(m.positions[t.z] - m.positions[t.x])));
    };
    EXPECT_NEAR(frontOfFirstTriangle(R"({"scale": 1})").z, 1.0, 1e-12);
    EXPECT_NEAR(frontOfFirstTriangle(R"({"scale": [-1, 1, 1]})").z, 1.0, 1e-12);
    EXPECT_NEAR(frontOfFirstTriangle(R"({"scale": [1, 1, -1]})").z, -1.0, 1e-12); // the mirror moves the face to −Z's side
    std::ofstream(dir / "nan.obj") << "v 0 0 0\nv nan 0 0\nv 1 1 0\nf 1 2 3\n";
    const std::string nanScene = R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "nan.obj", "material": "white"}]})";
    const std::string nanMsg = error(nanScene);
    EXPECT_NE(nanMsg.find("nan.obj: vertex 2: expected finite coordinates"), std::string::npos) << nanMsg;
    EXPECT_NE(nanMsg.find("/meshes/0/file"), std::string::npos) << nanMsg;
    std::ofstream(dir / "big.obj") << "v 0 0 0\nv 1e10 0 0\nv 0 1 0\nf 1 2 3\n";
    EXPECT_ERROR(R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}},
                     "meshes": [{"file": "big.obj", "material": "white", "transform": {"scale": 1e300}}]})",
                 "big.obj: vertex 2 (1e+10, 0, 0): the mesh's transform places it inf m out; expected coordinates within ±1e+07 m");
    // A huge but finite result is beyond float precision: named by its vertex, not its triangles.
    EXPECT_ERROR(R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}},
                     "meshes": [{"file": "quad.obj", "material": "white", "transform": {"scale": 1e300}}]})",
                 "quad.obj: vertex 2 (1, 0, 0): the mesh's transform places it 1e+300 m out");
}

// Triangulating an n-gon costs O(n²): a face of more than 1,024 corners is refused before
// Assimp triangulates it (150,000 corners ran for minutes), naming the face.
TEST_F(SceneFiles, HugeFacesAreRefusedBeforeTriangulation) {
    std::ofstream obj(dir / "ngon.obj");
    for (int i = 0; i < 2000; ++i) obj << "v " << std::cos(i * 0.00314159) << " 0 " << std::sin(i * 0.00314159) << "\n";
    obj << "f";
    for (int i = 1; i <= 2000; ++i) obj << " " << i;
    obj << "\n";
    obj.close();
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "ngon.obj", "material": "w"}]})",
                 "ngon.obj: face 1 has 2000 corners; expected at most 1024");
}

TEST_F(SceneFiles, MalformedJson) {
    EXPECT_ERROR(R"({"materials": {)", "malformed JSON");
    EXPECT_ERROR(R"({"lights": [1e999]})", "malformed JSON");
}

TEST_F(SceneFiles, UnknownKeySuggestsTheNearest) {
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, 1, 0], "intensty": [1, 1, 1]}])"),
                 "/lights/0/intensty: unknown key 'intensty' (did you mean 'intensity'?)");
    EXPECT_ERROR(withLight(R"("enviroment": {"type": "none"})"), "did you mean 'environment'?");
    EXPECT_ERROR(withLight(R"("lights": [{"type": "spott", "position": [0, 1, 0]}])"), "did you mean 'spot'?");
}

TEST_F(SceneFiles, TheIssuesExampleMessage) {
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]},
                                         {"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]},
                                         {"type": "point", "position": [0, 1, 0], "intensity": [1, -1, 1]}])"),
                 "level.json: /lights/2/intensity: expected 3 non-negative numbers, got -1");
}

TEST_F(SceneFiles, MissingOrUnreadableFiles) {
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "nope.obj", "material": "w"}]})",
                 "/meshes/0/file: no such file 'nope.obj'");
    std::ofstream(dir / "junk.obj") << "this is not a mesh \x01\x02";
    std::ofstream(dir / "junk.ply") << "ply\nformat binary_little_endian 1.0\nelement vertex 99\nend_header\n";
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "junk.ply", "material": "w"}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "/meshes/0/file");
    EXPECT_ERROR(withLight(R"("environment": {"type": "image", "file": "sky.exr"})"), "/environment/file: no such file 'sky.exr'");
    std::ofstream(dir / "bad.exr") << "not an exr";
    EXPECT_ERROR(withLight(R"("environment": {"type": "image", "file": "bad.exr"})"), "/environment/file");
    EXPECT_ERROR(R"({"materials": {"w": {"albedo_texture": "missing.png"}}, "meshes": [{"file": "quad.obj", "material": "w"}]})",
                 "/materials/w/albedo_texture: no such file");
}

TEST_F(SceneFiles, NonFiniteNumbers) {
    // JSON has no NaN literal, and a number too large for a double is rejected while parsing.
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, NaN, 0], "intensity": [1, 1, 1]}])"), "malformed JSON");
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, 1e400, 0], "intensity": [1, 1, 1]}])"), "finite");
    // A NaN inside an environment image is named with its pixel.
    image::Image img(8, 4);
    img.pixel(1, 2)[0] = std::nanf("");
    test::writeForeignPfm(dir / "nan.pfm", img); // nimbus's own writer refuses non-finite pixels
    EXPECT_ERROR(withLight(R"("environment": {"type": "image", "file": "nan.pfm"})"), "pixel (1, 2)");
}

TEST_F(SceneFiles, MeshWithoutTriangles) {
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "flat.obj", "material": "w"}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "non-degenerate triangle");
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "points.obj", "material": "w"}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "/meshes/0/file");
}

TEST_F(SceneFiles, AlbedoMustStayBelowOne) {
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 1.0, 0.5]}}, "meshes": [{"file": "quad.obj", "material": "w"}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "/materials/w/albedo: expected each channel below 1");
    image::Image tex(2, 2);
    for (float& v : tex.rgb) v = 0.5f;
    tex.pixel(1, 1)[2] = 1.5f;
    image::writeImage(dir / "tex.exr", tex);
    EXPECT_ERROR(R"({"materials": {"w": {"albedo_texture": "tex.exr"}}, "meshes": [{"file": "quad.obj", "material": "w"}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "/materials/w/albedo_texture: expected texel albedo in [0, 1)");
}

TEST_F(SceneFiles, NothingToLightIt) {
    EXPECT_ERROR(withLight(R"("environment": {"type": "none"})"), "nothing lights the scene");
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, 1, 0], "intensity": [0, 0, 0]}])"),
                 "nothing lights the scene");
    // An object's precompute needs only its geometry and materials: the same unlit scene loads
    // for it, and is still checked otherwise.
    const scene::Scene object = scene::loadScene(write(withLight(R"("environment": {"type": "none"})")), scene::SceneUse::Geometry);
    ASSERT_EQ(object.meshes.size(), 1u);
    EXPECT_EQ(object.meshes[0].triangles.size(), 2u);
    EXPECT_THROW(scene::loadScene(write(R"({"materials": {"w": {"albedo": [1.5, 0.5, 0.5]}}, "meshes": [{"file": "quad.obj", "material": "w"}]})"),
                                  scene::SceneUse::Geometry),
                 FileError);
}

TEST_F(SceneFiles, NonInvertibleTransform) {
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}},
                     "meshes": [{"file": "quad.obj", "material": "w", "transform": {"scale": [1, 0, 1]}}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "/meshes/0/transform: expected an invertible affine transform");
    EXPECT_ERROR(R"({"materials": {"w": {"albedo": [0.5, 0.5, 0.5]}},
                     "meshes": [{"file": "quad.obj", "material": "w", "transform": {"matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]}}],
                     "environment": {"type": "constant", "radiance": [1, 1, 1]}})",
                 "expected an invertible affine transform");
}

TEST_F(SceneFiles, OtherFieldErrors) {
    EXPECT_ERROR(withLight(R"("lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, 0, 0], "intensity": [1, 1, 1], "outer_degrees": 30}])"),
                 "/lights/0/direction: expected a non-zero direction");
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "position": [0, 1], "intensity": [1, 1, 1]}])"),
                 "/lights/0/position: expected 3 numbers, got [0,1]");
    EXPECT_ERROR(R"({"materials": {"white": {"albedo": [0.5, 0.5, 0.5]}}, "meshes": [{"file": "quad.obj", "material": "whit"}]})",
                 "/meshes/0/material: unknown material 'whit' (did you mean 'white'?)");
    EXPECT_ERROR(withLight(R"("version": 2, "environment": {"type": "none"})"), "/version: expected 1");
    EXPECT_ERROR(withLight(R"("lights": [{"type": "point", "intensity": [1, 1, 1]}])"), "/lights/0/position: required field is missing");
}

TEST(BundledScenes, AllLoad) {
    const auto root = std::filesystem::path(NIMBUS_SOURCE_DIR) / "scenes";
    for (const char* name : {"cornell_box/cornell_box.json", "furnace/furnace.json", "two_rooms/two_rooms.json"}) {
        const scene::Scene s = scene::loadScene(root / name);
        EXPECT_GT(s.triangleCount(), 0u) << name;
    }
    // These use data Debian packages install (tools/setup-debian.sh).
    if (std::filesystem::exists("/usr/share/blender/datafiles/studiolights/world/courtyard.exr"))
        EXPECT_GT(scene::loadScene(root / "courtyard/courtyard.json").triangleCount(), 0u);
    else
        std::printf("skipped courtyard: Debian's blender-data is not installed\n");
    if (std::filesystem::exists("/usr/share/assimp/models/IFC/AC14-FZK-Haus.ifc")) {
        const scene::Scene level = scene::loadScene(root / "level/level.json");
        EXPECT_GT(level.triangleCount(), 30000u);
        EXPECT_EQ(level.lights.size(), 3u);
    } else {
        std::printf("skipped level: Debian's assimp-testmodels is not installed\n");
    }
}

// Environment images in each layout give the same radiance in the same world direction, and
// rotation turns the map about +Y.
TEST_F(SceneFiles, EnvironmentLayoutsAndRotation) {
    // A function of direction with distinct values along each axis.
    auto f = [](const glm::dvec3& d) { return glm::dvec3(1.0 + d.x, 1.0 + d.y, 1.0 + d.z); };
    image::Image ll(128, 64);
    for (int r = 0; r < 64; ++r)
        for (int c = 0; c < 128; ++c) {
            const glm::dvec3 v = f(sh::latLongPixelDirection(c, r, 128, 64));
            for (int k = 0; k < 3; ++k) ll.pixel(c, r)[k] = float(v[k]);
        }
    image::writeImage(dir / "ll.exr", ll);
    const int n = 32;
    sh::CubeMapImage cube{n, std::vector<float>(std::size_t(6) * n * n * 3)};
    for (int face = 0; face < 6; ++face)
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const glm::dvec3 v = f(sh::cubeTexelDirection(sh::CubeFace(face), i, j, n));
                float* t = cube.texel(sh::CubeFace(face), i, j);
                t[0] = float(v.x), t[1] = float(v.y), t[2] = float(v.z);
            }
    int cw = 0, ch = 0;
    const std::vector<float> cross = sh::crossFromCube(cube.view(), sh::CrossLayout::Vertical, cw, ch);
    image::Image crossImg(cw, ch);
    crossImg.rgb = cross;
    image::writeImage(dir / "cross.exr", crossImg);
    image::Image strip(n, 6 * n); // OpenEXR's cube map: the faces stacked in nimbus's order
    strip.rgb = cube.rgb;
    image::writeImage(dir / "strip.exr", strip);
    image::Image ang(128, 128);
    for (int r = 0; r < 128; ++r)
        for (int c = 0; c < 128; ++c) {
            glm::dvec3 d;
            const glm::dvec3 v = sh::angularMapPixelDirection(c, r, 128, 128, d) ? f(d) : glm::dvec3(0.0);
            for (int k = 0; k < 3; ++k) ang.pixel(c, r)[k] = float(v[k]);
        }
    image::writeImage(dir / "ang.exr", ang);
    // Resampling (nearest texel, bilinear lat-long) costs about one texel of the smooth
    // function's gradient: 0.1 at these sizes.
    constexpr double kResampling = 0.1;
    for (const char* file : {"ll.exr", "cross.exr", "strip.exr", "ang.exr"}) {
        const scene::Scene s = scene::loadScene(write(withLight(std::string(R"("environment": {"type": "image", "file": ")") + file + "\"}")));
        for (const glm::dvec3 d : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, -1), glm::normalize(glm::dvec3(-1, 0.3, 0.5))}) {
            const glm::dvec3 got = s.environment.eval(d), want = f(d);
            for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], kResampling) << file << " dir " << d.x << "," << d.y << "," << d.z;
        }
    }
    // Rotating the map by 90° about +Y moves what was seen along +X to +X rotated by 90°,
    // which is −Z (right-handed): looking along −Z now sees the old +X value.
    const scene::Scene rot = scene::loadScene(write(withLight(R"("environment": {"type": "image", "file": "ll.exr", "rotation_degrees": 90, "scale": 2})")));
    const glm::dvec3 v = rot.environment.eval({0, 0, -1});
    EXPECT_NEAR(v.x, 2.0 * 2.0, 2 * kResampling); // 2 × (1 + x) with x = 1
    EXPECT_NEAR(v.z, 2.0 * 1.0, 2 * kResampling);
}

// An asymmetric map whose lit side is known without nimbus's own direction functions: by
// OpenEXR's lat-long definition (docs/conventions.md), a patch a quarter of the way across
// the image at mid-height is seen looking along +X. `flip` mirrors it to −X; rotating by 90°
// about +Y carries +X to −Z; "flip": true with "rotation_degrees": -90 reads a map authored
// in nimbus's earlier, mirrored convention, where a quarter across looked along −Z.
TEST_F(SceneFiles, EnvironmentLitSideFollowsOpenExrLatLong) {
    const int w = 64, h = 32;
    image::Image patch(w, h);
    for (int r = 14; r < 18; ++r)
        for (int c = 14; c < 18; ++c)
            for (int k = 0; k < 3; ++k) patch.pixel(c, r)[k] = 100.0f;
    image::writeImage(dir / "patch.exr", patch);
    const glm::dvec3 axes[] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    auto litAxis = [&](const std::string& extra) {
        const scene::Scene s = scene::loadScene(write(withLight(R"("environment": {"type": "image", "file": "patch.exr")" + extra + "}")));
        int lit = -1;
        for (int a = 0; a < 6; ++a) {
            const double v = s.environment.eval(axes[a]).x;
            if (v > 50.0) {
                EXPECT_EQ(lit, -1) << "two lit axes";
                lit = a;
            } else {
                EXPECT_EQ(v, 0.0) << "axis " << a << extra;
            }
        }
        return lit;
    };
    EXPECT_EQ(litAxis(""), 0);                                               // +X
    EXPECT_EQ(litAxis(R"(, "flip": true)"), 1);                              // −X
    EXPECT_EQ(litAxis(R"(, "rotation_degrees": 90)"), 5);                    // −Z
    EXPECT_EQ(litAxis(R"(, "flip": true, "rotation_degrees": -90)"), 5);     // the old mirrored map
    // And the SH of the map (what `sh project` and every bake integrate) is lit from +X:
    // irradiance facing +X against facing −X. For a small source at +X, three bands of the
    // clamped cosine give E(+X)/E(−X) = (1 + 2/3 + 1/4)/(1 − 2/3 + 1/4) = 23/7 ≈ 3.3 (a mirrored
    // map gives the inverse, 0.30): a ratio above 2 tells the two apart with margin.
    constexpr double kLitRatio = 2.0;
    const sh::RadianceSH sh = sh::projectLatLong(3, {w, h, patch.rgb});
    EXPECT_GT(sh::irradiance(sh, {1, 0, 0}).x, kLitRatio * sh::irradiance(sh, {-1, 0, 0}).x);
    // A flip field that is not a boolean names itself.
    try {
        scene::loadScene(write(withLight(R"("environment": {"type": "image", "file": "patch.exr", "flip": 1})")));
        ADD_FAILURE() << "flip: 1 accepted";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("/environment/flip"), std::string::npos) << e.what();
    }
}

// Texture coordinates from the mesh reach the albedo lookup.
TEST_F(SceneFiles, AlbedoTextureLookup) {
    std::ofstream(dir / "uvquad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n";
    image::Image tex(2, 2); // row 0 is the top (v = 1)
    const float colours[4][3] = {{0.1f, 0, 0}, {0.2f, 0, 0}, {0.3f, 0, 0}, {0.4f, 0, 0}};
    for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 2; ++x)
            for (int k = 0; k < 3; ++k) tex.pixel(x, y)[k] = colours[y * 2 + x][k];
    image::writeImage(dir / "tex.exr", tex);
    const scene::Scene s = scene::loadScene(write(R"({"materials": {"t": {"albedo_texture": "tex.exr"}},
        "meshes": [{"file": "uvquad.obj", "material": "t"}], "environment": {"type": "constant", "radiance": [1, 1, 1]}})"));
    const scene::RayTracer tracer(s);
    // The point (0.75, 0.25) has uv (0.75, 0.25): right column, bottom row → texel (1, 1).
    const scene::Hit h = tracer.intersect({glm::vec3(0.75f, 0.25f, 1.0f), glm::vec3(0, 0, -1)});
    ASSERT_EQ(h.kind, scene::HitKind::Surface);
    EXPECT_TRUE(h.frontFace);
    EXPECT_NEAR(tracer.albedo(h).x, 0.4, 1e-6);
    const scene::Hit h2 = tracer.intersect({glm::vec3(0.25f, 0.75f, 1.0f), glm::vec3(0, 0, -1)});
    EXPECT_NEAR(tracer.albedo(h2).x, 0.1, 1e-6);
    // Material::albedoAt is the same lookup, wrapping: u + 1 and v - 2 are the same texel.
    EXPECT_NEAR(s.materials[0].albedoAt({1.75, -1.75}).x, 0.4, 1e-6);
    EXPECT_NEAR(s.materials[0].albedoAt({0.25, 0.75}).x, 0.1, 1e-6);
    EXPECT_NEAR(s.materials[0].albedoAt({0.75, 0.75}).x, 0.2, 1e-6);
    // From behind: the same triangle, a back face.
    const scene::Hit back = tracer.intersect({glm::vec3(0.5f, 0.5f, -1.0f), glm::vec3(0, 0, 1)});
    EXPECT_FALSE(back.frontFace);
    EXPECT_NEAR(back.geometricNormal.z, 1.0, 1e-9);
    EXPECT_TRUE(tracer.occluded({glm::vec3(0.5f, 0.5f, -1.0f), glm::vec3(0, 0, 1), 0.0f, 2.0f}));
    EXPECT_FALSE(tracer.occluded({glm::vec3(0.5f, 0.5f, -1.0f), glm::vec3(0, 0, 1), 0.0f, 0.5f}));
}

// Fog boxes (docs/scene-format.md "media"): a valid one loads with its defaults, and each field
// that is out of its range is named.
TEST_F(SceneFiles, MediaLoadAndAreValidated) {
    const std::string light = R"("environment": {"type": "constant", "radiance": [1, 1, 1]}, )";
    const scene::Scene s = scene::loadScene(write(withLight(
        light + R"("media": [{"name": "haze", "type": "homogeneous", "min": [-1, 0, -1], "max": [1, 2, 1], "density": 0.05, "albedo": 0.9},
                             {"type": "homogeneous", "min": [0, 0, 0], "max": [1, 1, 1], "density": 2, "albedo": [1, 0.5, 0], "g": 0.6}])")));
    ASSERT_EQ(s.media.size(), 2u);
    EXPECT_EQ(s.media[0].name, "haze");
    EXPECT_EQ(s.media[0].albedo, glm::dvec3(0.9));
    EXPECT_EQ(s.media[0].g, 0.0);
    EXPECT_EQ(s.media[1].albedo, glm::dvec3(1.0, 0.5, 0.0));
    EXPECT_EQ(s.media[1].g, 0.6);
    const auto medium = [&](const std::string& fields) {
        return withLight(light + R"("media": [{"type": "homogeneous", "min": [0, 0, 0], "max": [1, 1, 1], )" + fields + "}]");
    };
    EXPECT_ERROR(medium(R"("density": -1, "albedo": 0.5)"), "/media/0/density: expected a non-negative number");
    EXPECT_ERROR(medium(R"("density": 1e7, "albedo": 0.5)"), "/media/0/density: expected an extinction of at most");
    EXPECT_ERROR(medium(R"("density": 1, "albedo": 1.01)"), "/media/0/albedo: expected a single-scattering albedo in [0, 1]");
    EXPECT_ERROR(medium(R"("density": 1, "albedo": [0.5, -0.1, 0.5])"), "/media/0/albedo: expected a single-scattering albedo in [0, 1]");
    EXPECT_ERROR(medium(R"("density": 1, "albedo": 0.5, "g": 1)"), "/media/0/g: expected a Henyey-Greenstein asymmetry in (-1, 1)");
    EXPECT_ERROR(medium(R"("density": 1)"), "/media/0/albedo: required field is missing");
    EXPECT_ERROR(medium(R"("density": 1, "albedo": 0.5, "desity": 1)"), "/media/0/desity: unknown key 'desity' (did you mean 'density'?)");
    EXPECT_ERROR(withLight(light + R"("media": [{"type": "smoke", "min": [0, 0, 0], "max": [1, 1, 1], "density": 1, "albedo": 0.5}])"),
                 "/media/0/type: unknown medium type 'smoke'; expected homogeneous or vdb");
    EXPECT_ERROR(withLight(light + R"("media": [{"type": "homogeneous", "min": [0, 0, 0], "max": [1, 0, 1], "density": 1, "albedo": 0.5}])"),
                 "/media/0/max: expected max > min on every axis");
    EXPECT_ERROR(withLight(light + R"("media": [{"type": "homogeneous", "min": [0, 0, 0], "max": [1, 1, 1e8], "density": 1, "albedo": 0.5}])"),
                 "/media/0/max: expected coordinates within");
    EXPECT_ERROR(withLight(light + R"("media": {})"), "/media: expected an array");
}

// A MediumRay's optical depth is the exact integral of its boxes' extinctions, and distanceAt
// inverts it: two overlapping boxes and a gap between them, along a ray that starts outside.
TEST(MediumRay, OpticalDepthIsExactAndDistanceInvertsIt) {
    std::vector<scene::Medium> media(3);
    const auto box = [&](std::size_t i, double x0, double x1, double density) {
        media[i].lo = {x0, -1.0, -1.0};
        media[i].hi = {x1, 1.0, 1.0};
        media[i].density = density;
    };
    box(0, 1.0, 3.0, 0.5);
    box(1, 2.0, 4.0, 2.0); // overlapping the first
    box(2, 6.0, 7.0, 1.0); // after a gap
    const scene::MediumRay ray(media, {0.0, 0.0, 0.0}, {1.0, 0.0, 0.0});
    // τ(x): 0.5 on [1, 2], 2.5 on [2, 3], 2 on [3, 4], 1 on [6, 7].
    const auto tau = [](double x) {
        const auto piece = [x](double a, double b, double s) { return s * std::clamp(x - a, 0.0, b - a); };
        return piece(1, 3, 0.5) + piece(2, 4, 2.0) + piece(6, 7, 1.0);
    };
    for (double x : {0.0, 1.0, 1.5, 2.0, 2.7, 3.5, 4.0, 5.0, 6.25, 7.0, 100.0}) EXPECT_NEAR(ray.opticalDepth(x), tau(x), 1e-12) << x;
    EXPECT_NEAR(ray.opticalDepth(), 0.5 * 2 + 2.0 * 2 + 1.0, 1e-12);
    for (double x : {1.25, 2.0, 2.5, 3.9, 6.5}) {
        const scene::MediumRay::Collision c = ray.distanceAt(tau(x));
        EXPECT_NEAR(c.t, x, 1e-12) << x;
    }
    EXPECT_EQ(ray.distanceAt(2.75).media, 0b011u) << "both boxes fill [2, 3]";
    EXPECT_EQ(ray.distanceAt(5.5).media, 0b100u) << "the gap is skipped: τ = 5.5 is reached in the last box";
    EXPECT_NEAR(ray.distanceAt(5.5).t, 6.5, 1e-12);
    EXPECT_TRUE(std::isinf(ray.distanceAt(6.01).t)) << "beyond the total optical depth";
    // Clipped to tMax, from inside a box, and along an axis-parallel ray outside every box.
    EXPECT_NEAR(scene::MediumRay(media, {0, 0, 0}, {1, 0, 0}, 2.5).opticalDepth(), 0.5 + 2.5 * 0.5, 1e-12);
    EXPECT_NEAR(scene::MediumRay(media, {6.5, 0, 0}, {-1, 0, 0}).opticalDepth(), 0.5 + 5.0, 1e-12);
    EXPECT_TRUE(scene::MediumRay(media, {0, 2, 0}, {1, 0, 0}).empty());
    EXPECT_NEAR(std::exp(-scene::MediumRay(media, {0, 0, 0}, {1, 0, 0}, 10.0).opticalDepth()), std::exp(-6.0), 1e-15);
    EXPECT_NEAR(scene::extinctionAt(media, {2.5, 0, 0}), 2.5, 0.0);
}


// A grid medium's optical depth along a ray is exact voxel by voxel (the DDA): against a fine
// midpoint quadrature of extinctionAt (200,000 steps; its error is at most a step's worth of
// the largest extinction at each of the ~15 voxel faces crossed, below kQuadrature = 1e-4 of
// the depth), on rays from outside and inside, oblique and along the axes, with a homogeneous
// box overlapping it; and distanceAt inverts it.
TEST(MediumRay, GridOpticalDepthIsExactVoxelByVoxel) {
    constexpr double kQuadrature = 1e-4;
    std::vector<scene::Medium> media{test::randomGridMedium(7)};
    media.push_back(scene::Medium{});
    media[1].lo = {-0.5, 0.0, 2.2};
    media[1].hi = {0.2, 1.2, 2.5};
    media[1].density = 0.8;
    const glm::dvec3 centre = 0.5 * (media[0].lo + media[0].hi);
    const std::pair<glm::dvec3, glm::dvec3> rays[] = {
        {centre - glm::dvec3(3.0, 0.4, 0.2), glm::normalize(glm::dvec3(3.0, 0.4, 0.2))},
        {centre + glm::dvec3(0.05, 0.02, -0.01), glm::normalize(glm::dvec3(-0.3, 0.8, 0.5))},
        {centre + glm::dvec3(0.01, 0.01, 0.01), glm::dvec3(1.0, 0.0, 0.0)},
        {centre + glm::dvec3(0.01, 0.01, 0.01), glm::dvec3(0.0, -1.0, 0.0)},
        {glm::dvec3(-2.0, 0.9, 2.31), glm::normalize(glm::dvec3(1.0, 0.1, 0.05))}};
    for (const auto& [o, d] : rays) {
        const double far = 8.0;
        const scene::MediumRay ray(media, o, d, far);
        const int steps = 200000;
        double tau = 0.0;
        for (int k = 0; k < steps; ++k) tau += scene::extinctionAt(media, o + (k + 0.5) * far / steps * d) * far / steps;
        EXPECT_NEAR(ray.opticalDepth(), tau, kQuadrature * (1.0 + tau)) << o.x << " " << d.x;
        EXPECT_GT(tau, 0.1) << "every ray crosses the grid";
        for (const double f : {0.25, 0.5, 0.9}) {
            const scene::MediumRay::Collision c = ray.distanceAt(f * ray.opticalDepth());
            ASSERT_TRUE(std::isfinite(c.t));
            EXPECT_NEAR(ray.opticalDepth(c.t), f * ray.opticalDepth(), 1e-9 * (1.0 + tau));
            EXPECT_NE(c.media, 0u);
        }
    }
    EXPECT_EQ(media[0].extinctionAt(media[0].lo + glm::dvec3(0.15)), double(media[0].grid->sigma[0]));
    EXPECT_EQ(media[0].extinctionAt(media[0].hi), double(media[0].grid->sigma.back())) << "the far faces belong to the last voxel";
    EXPECT_EQ(media[0].extinctionAt(media[0].hi + 1e-9), 0.0);
}
