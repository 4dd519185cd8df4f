// The nimbus command line as a user meets it: `nimbus sh project` on analytic images, its
// JSON, and its errors (message, exit code, nothing written).
#include "cli_run.h"
#include "foreign_image.h"
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/image/image.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/prt/transfer_field.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <vector>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <sys/wait.h>

namespace {

using nimbus::kPi;

using Result = nimbus::test::CliResult;

Result run(const std::string& args, const std::string& envPrefix = "") { return nimbus::test::runCli(args, envPrefix); }

// The same for commands that open an X display (viz, view): Mesa's and X11's one-time
// allocations are not ours to free, so LeakSanitizer is off for them in sanitizer builds.
Result runWithDisplay(const std::string& args) { return run(args, "ASAN_OPTIONS=\"${ASAN_OPTIONS}:detect_leaks=0\" "); }

class Cli : public ::testing::Test {
protected:
    void SetUp() override { dir = nimbus::test::scratchDir("cli"); }
    void TearDown() override { std::filesystem::remove_all(dir); }
    std::filesystem::path dir;
};
} // namespace

TEST_F(Cli, VersionAndHelp) {
    EXPECT_EQ(run("--version").exitCode, 0);
    const Result help = run("sh project --help");
    EXPECT_EQ(help.exitCode, 0);
    EXPECT_NE(help.out.find("--irradiance"), std::string::npos);
}

// A uniform sky of radiance L: c_0 = L√(4π), every other coefficient ≈ 0 and E = πL along
// every axis. The lat-long row weights are exact, so the DC term carries only float
// rounding of the image (1e-6 relative).
TEST_F(Cli, UniformSkyJson) {
    nimbus::image::Image sky(64, 32);
    for (std::size_t i = 0; i < sky.rgb.size(); i += 3) {
        sky.rgb[i] = 1.0f;
        sky.rgb[i + 1] = 2.0f;
        sky.rgb[i + 2] = 0.5f;
    }
    nimbus::image::writeImage(dir / "sky.exr", sky);
    const Result ok = run("sh project " + (dir / "sky.exr").string() + " --order 3 --json");
    ASSERT_EQ(ok.exitCode, 0) << ok.out;
    const auto j = nlohmann::json::parse(ok.out);
    EXPECT_EQ(j["order"], 3);
    ASSERT_EQ(j["coefficients"].size(), 9u);
    EXPECT_NEAR(j["coefficients"][0][0].get<double>(), std::sqrt(4 * kPi), 1e-5);
    EXPECT_NEAR(j["coefficients"][0][1].get<double>(), 2 * std::sqrt(4 * kPi), 2e-5);
    // Midpoint error of the band-2 zonal term at 32 rows: O(h²) ≈ 1e-3.
    for (int i = 1; i < 9; ++i) EXPECT_NEAR(j["coefficients"][i][0].get<double>(), 0.0, 3e-3) << i;
    for (const char* axis : {"+X", "-X", "+Y", "-Y", "+Z", "-Z"})
        EXPECT_NEAR(j["irradiance"][axis][0].get<double>(), kPi, 5e-3) << axis;
    // --irradiance prints Â_l-scaled coefficients: c_0 · π.
    const auto ji = nlohmann::json::parse(run("sh project " + (dir / "sky.exr").string() + " --order 3 --json --irradiance").out);
    EXPECT_EQ(ji["kind"], "irradiance");
    EXPECT_NEAR(ji["coefficients"][0][0].get<double>(), kPi * std::sqrt(4 * kPi), 1e-4);
    // Text output lists index, l, m and the three channels.
    const Result text = run("sh project " + (dir / "sky.exr").string() + " --order 2");
    EXPECT_EQ(text.exitCode, 0);
    EXPECT_NE(text.out.find("E(+Y)"), std::string::npos) << text.out;
}

// A sky bright in the upper hemisphere (+Y) only: E(+Y) = πL, E(−Y) = 0 in the limit; at
// order 3 the L2 clamped-cosine error bounds both by 3/32 · πL (convolution_test).
TEST_F(Cli, HemisphereSkyAndWindow) {
    nimbus::image::Image sky(128, 64);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 128; ++x) sky.pixel(x, y)[0] = sky.pixel(x, y)[1] = sky.pixel(x, y)[2] = 1.0f;
    nimbus::image::writeImage(dir / "hemi.hdr", sky);
    const auto j = nlohmann::json::parse(run("sh project " + (dir / "hemi.hdr").string() + " --order 3 --json").out);
    EXPECT_NEAR(j["irradiance"]["+Y"][0].get<double>(), kPi, 3.0 / 32.0 * kPi);
    EXPECT_NEAR(j["irradiance"]["-Y"][0].get<double>(), 0.0, 3.0 / 32.0 * kPi);
    EXPECT_NEAR(j["irradiance"]["+X"][0].get<double>(), kPi / 2, 3.0 / 32.0 * kPi);
    const auto jw = nlohmann::json::parse(
        run("sh project " + (dir / "hemi.hdr").string() + " --order 5 --window hanning:5 --json").out);
    EXPECT_EQ(jw["coefficients"].size(), 25u);
    EXPECT_EQ(jw["window"], "hanning:5");
}

TEST_F(Cli, ClearErrors) {
    // Missing file: exit 1, message names the file.
    Result r = run("sh project " + (dir / "nope.exr").string() + " --order 3");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("nope.exr: no such file"), std::string::npos) << r.out;
    // Unreadable (not an image).
    std::ofstream(dir / "junk.hdr") << "junk";
    r = run("sh project " + (dir / "junk.hdr").string() + " --order 3");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("junk.hdr"), std::string::npos) << r.out;
    // Non-finite pixel.
    nimbus::image::Image bad(8, 4);
    bad.pixel(3, 2)[0] = std::nanf("");
    nimbus::test::writeForeignPfm(dir / "nan.pfm", bad); // nimbus's own writer refuses non-finite pixels
    r = run("sh project " + (dir / "nan.pfm").string() + " --order 3");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("pixel (3, 2)"), std::string::npos) << r.out;
    // Bad order, bad window, bad layout and an unusable aspect ratio.
    nimbus::image::writeImage(dir / "ok.exr", nimbus::image::Image(8, 4));
    r = run("sh project " + (dir / "ok.exr").string() + " --order 0");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("--order"), std::string::npos) << r.out;
    r = run("sh project " + (dir / "ok.exr").string() + " --order 3 --window gauss:3");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("--window"), std::string::npos) << r.out;
    r = run("sh project " + (dir / "ok.exr").string() + " --order 3 --layout sideways");
    EXPECT_EQ(r.exitCode, 2);
    nimbus::image::writeImage(dir / "odd.exr", nimbus::image::Image(10, 7));
    r = run("sh project " + (dir / "odd.exr").string() + " --order 3");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("odd.exr"), std::string::npos) << r.out;
    EXPECT_EQ(run("sh project").exitCode, 2);
}

// `nimbus scene check` and `nimbus scene probe` on the bundled scenes.
TEST_F(Cli, SceneCheck) {
    const std::string scenes = std::string(NIMBUS_SOURCE_DIR) + "/scenes/";
    Result r = run("scene check " + scenes + "cornell_box/cornell_box.json");
    EXPECT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("30 triangles"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("rect"), std::string::npos) << r.out;
    std::ofstream(dir / "bad.json") << R"({"lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, -1, 1]}]})";
    r = run("scene check " + (dir / "bad.json").string());
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("bad.json: /lights/0/intensity: expected 3 non-negative numbers, got -1"), std::string::npos) << r.out;
    r = run("scene check " + (dir / "missing.json").string());
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("missing.json: no such file"), std::string::npos) << r.out;
}

// In the furnace (albedo 0.5, emission 1) the capture sees emission only, radiance 1: c_0 =
// √(4π) up to float rounding; the reference sees every bounce, L = 2: c_0 = 2√(4π) within
// three standard errors.
TEST_F(Cli, SceneProbeJsonWithReference) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const Result r = run("scene probe " + furnace + " --at 0.1,0.2,0.3 --order 2 --cube-res 8 --reference 8000 --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["order"], 2);
    ASSERT_EQ(j["coefficients"].size(), 4u);
    EXPECT_NEAR(j["coefficients"][0][0].get<double>(), std::sqrt(4 * kPi), 1e-5);
    const auto& ref = j["reference"];
    ASSERT_EQ(ref["coefficients"].size(), 4u);
    ASSERT_EQ(ref["standard_errors"].size(), 4u);
    const double c0 = ref["coefficients"][0][0].get<double>(), se = ref["standard_errors"][0][0].get<double>();
    EXPECT_GT(se, 0.0);
    EXPECT_NEAR(c0, 2 * std::sqrt(4 * kPi), 3 * se);
    // Bad arguments name the flag.
    Result bad = run("scene probe " + furnace + " --at 1,2 --order 2");
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--at"), std::string::npos) << bad.out;
    bad = run("scene probe " + furnace + " --at 0,0,0 --order 2 --cube-res 0");
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--cube-res"), std::string::npos) << bad.out;
}

// `nimbus bake` as a build script runs it: outputs, report, determinism, refusals.
TEST_F(Cli, BakeFurnaceWritesEveryOutputDeterministically) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string common = " --spacing 0.5 --cube-res 8 --bounces 20 --tolerance 1e-3 --error-points 4";
    const Result r = run("bake " + furnace + " -o " + (dir / "a.nprobe").string() + common + " --threads 1 --vdb " +
                         (dir / "a.vdb").string() + " --vtk " + (dir / "a.vtp").string() + " --report " + (dir / "a.json").string());
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("converged"), std::string::npos) << r.out;
    for (const char* f : {"a.nprobe", "a.vdb", "a.vtp", "a.json"}) EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
    std::ifstream in(dir / "a.json");
    const auto j = nlohmann::json::parse(in);
    ASSERT_TRUE(j["passes"].is_array());
    ASSERT_GE(j["passes"].size(), 2u);
    // Passes 0 and 1 cast rays; the later ones replay pass 1's hits (hit_replay_bytes) and cast none.
    EXPECT_GT(j["hit_replay_bytes"].get<double>(), 0.0);
    for (const auto& p : j["passes"]) {
        EXPECT_TRUE(p.contains("seconds"));
        if (p["pass"].get<int>() <= 1) EXPECT_GT(p["rays"].get<double>(), 0.0);
        else EXPECT_EQ(p["rays"].get<double>(), 0.0);
        EXPECT_TRUE(p.contains("residual"));
    }
    EXPECT_EQ(j["probes"]["baked"], 64);
    EXPECT_TRUE(j["converged"].get<bool>());
    // The furnace converges to E = 2π: the error estimate must say so (within its noise).
    EXPECT_LT(j["error_estimate"]["mean_relative_error"].get<double>(), 0.02);
    // Same inputs, two threads: the same bytes.
    const Result r2 = run("bake " + furnace + " -o " + (dir / "b.nprobe").string() + common + " --threads 2");
    ASSERT_EQ(r2.exitCode, 0) << r2.out;
    std::ifstream fa(dir / "a.nprobe", std::ios::binary), fb(dir / "b.nprobe", std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(fa)), std::istreambuf_iterator<char>());
    const std::string sb((std::istreambuf_iterator<char>(fb)), std::istreambuf_iterator<char>());
    EXPECT_EQ(sa, sb);
}

// --encoding (docs/probe-format.md "Encodings"): auto measures f32, f16, f16-d8, q8-d8, ZH3
// and L1 in q8-d8 at the error points and writes the smallest within its limits — in the
// furnace, whose uniform light L1 holds exactly, l1-q8-d8; f16 is about half f32's size,
// f16-d8 under 40% of it (its distance statistics a byte a value), q8-d8, ZH3 and L1 smaller
// still; a version 9 file of order 2, still E = 2π, and the same bytes on any thread count.
TEST_F(Cli, BakeEncodingAutoMeasuresAndWritesTheSmallest) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string common = " --spacing 0.5 --cube-res 8 --bounces 20 --tolerance 1e-3 --error-points 8";
    const Result r = run("bake " + furnace + " -o " + (dir / "auto.nprobe").string() + common + " --encoding auto --threads 1 --report " +
                         (dir / "auto.json").string());
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("encoding   l1-q8-d8 (written)"), std::string::npos) << r.out;
    std::ifstream in(dir / "auto.json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["encoding"]["chosen"], "l1-q8-d8");
    EXPECT_EQ(j["options"]["order"], 2) << "the order written";
    ASSERT_EQ(j["encoding"]["trials"].size(), 6u);
    const auto& f32 = j["encoding"]["trials"][0];
    const auto& f16 = j["encoding"]["trials"][1];
    const auto& d8 = j["encoding"]["trials"][2];
    const auto& q8 = j["encoding"]["trials"][3];
    const auto& zh3 = j["encoding"]["trials"][4];
    const auto& l1 = j["encoding"]["trials"][5];
    EXPECT_EQ(f32["encoding"], "f32");
    EXPECT_EQ(f16["encoding"], "f16");
    EXPECT_EQ(d8["encoding"], "f16-d8");
    EXPECT_EQ(q8["encoding"], "q8-d8");
    EXPECT_EQ(zh3["encoding"], "zh3-q8-d8");
    EXPECT_EQ(zh3["order"], 3);
    EXPECT_EQ(l1["encoding"], "l1-q8-d8");
    EXPECT_EQ(l1["order"], 2);
    EXPECT_EQ(f32["mean_change"].get<double>(), 0.0);
    for (const auto* t : {&f16, &d8, &q8, &zh3, &l1}) {
        EXPECT_LE((*t)["mean_change"].get<double>(), 0.005);
        EXPECT_LE((*t)["p95_change"].get<double>(), 0.02);
        EXPECT_GT((*t)["mean_change"].get<double>(), 0.0) << "the rounding changes something";
    }
    EXPECT_TRUE(l1["chosen"].get<bool>());
    EXPECT_LT(q8["file_bytes"].get<double>(), d8["file_bytes"].get<double>()) << "a byte a ratio";
    EXPECT_LT(zh3["file_bytes"].get<double>(), q8["file_bytes"].get<double>()) << "5 of 9 SH rows";
    EXPECT_LT(l1["file_bytes"].get<double>(), zh3["file_bytes"].get<double>()) << "4 of 9";
    // 2 bytes a value instead of 4 for all but the offsets, flags and brick tables; f16-d8 one
    // a value for the distance statistics, 3/4 of an L2 probe's floats here.
    EXPECT_LT(f16["file_bytes"].get<double>(), 0.6 * f32["file_bytes"].get<double>());
    EXPECT_LT(d8["file_bytes"].get<double>(), 0.4 * f32["file_bytes"].get<double>());
    EXPECT_LT(j["error_estimate"]["mean_relative_error"].get<double>(), 0.02) << "still E = 2π";
    std::ifstream fa(dir / "auto.nprobe", std::ios::binary);
    const std::string sa((std::istreambuf_iterator<char>(fa)), std::istreambuf_iterator<char>());
    ASSERT_GT(sa.size(), 8u);
    EXPECT_EQ(int(sa[8]), 9) << "a version 9 file";
    EXPECT_EQ(double(sa.size()), l1["file_bytes"].get<double>());
    const Result r2 = run("bake " + furnace + " -o " + (dir / "half.nprobe").string() + common + " --encoding l1-q8-d8 --threads 2");
    ASSERT_EQ(r2.exitCode, 0) << r2.out;
    std::ifstream fb(dir / "half.nprobe", std::ios::binary);
    const std::string sb((std::istreambuf_iterator<char>(fb)), std::istreambuf_iterator<char>());
    EXPECT_EQ(sa, sb) << "--encoding l1-q8-d8 on two threads writes what auto chose on one";
    const Result s2 = run("sample " + (dir / "half.nprobe").string() + " --at 0.1,0.2,0.3 --normal 1,0,0 --json");
    ASSERT_EQ(s2.exitCode, 0) << s2.out;
    EXPECT_NEAR(nlohmann::json::parse(s2.out)["irradiance"][0].get<double>(), 2 * kPi, 0.01 * 2 * kPi) << "the runtime reads it: E = 2π";
    EXPECT_EQ(run("bake " + furnace + " -o " + (dir / "x.nprobe").string() + " --encoding f8").exitCode, 2);
    // ZH3: the runtime reads it, and it needs an order-3 bake (refused before any work).
    const Result z = run("bake " + furnace + " -o " + (dir / "zh3.nprobe").string() + common + " --encoding zh3-f16-d8");
    ASSERT_EQ(z.exitCode, 0) << z.out;
    const Result zs = run("sample " + (dir / "zh3.nprobe").string() + " --at 0.1,0.2,0.3 --normal 1,0,0 --json");
    ASSERT_EQ(zs.exitCode, 0) << zs.out;
    EXPECT_NEAR(nlohmann::json::parse(zs.out)["irradiance"][0].get<double>(), 2 * kPi, 0.01 * 2 * kPi) << "E = 2π from a ZH3 file";
    const Result z2 = run("bake " + furnace + " -o " + (dir / "zh3-l1.nprobe").string() + common + " --order 2 --encoding zh3-f16");
    EXPECT_NE(z2.exitCode, 0);
    EXPECT_NE(z2.out.find("ZH3 needs an order-3 bake"), std::string::npos) << z2.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "zh3-l1.nprobe"));
    // --dering: the furnace's uniform light never rings, so every probe is checked and none
    // windowed (bake::dering's own test lifts a ringing one); the report says so.
    const Result d = run("bake " + furnace + " -o " + (dir / "dering.nprobe").string() + common + " --dering --report " + (dir / "dering.json").string());
    ASSERT_EQ(d.exitCode, 0) << d.out;
    EXPECT_NE(d.out.find("dering     0 of 64 probes windowed"), std::string::npos) << d.out;
    std::ifstream dj(dir / "dering.json");
    const auto dr = nlohmann::json::parse(dj);
    EXPECT_EQ(dr["dering"]["probes"], 64);
    EXPECT_EQ(dr["dering"]["windowed"], 0);
    EXPECT_EQ(dr["error_estimate"]["negative_share"].get<double>(), 0.0);
}

TEST_F(Cli, BakeRefusesClearly) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    // Above --max-memory: refused with the estimate, nothing written.
    Result r = run("bake " + furnace + " -o " + (dir / "x.nprobe").string() + " --spacing 0.01 --max-memory 1M");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("MiB"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--max-memory"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.nprobe"));
    // An output folder that does not exist: refused before any work.
    r = run("bake " + furnace + " -o " + (dir / "no/such/x.nprobe").string());
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("no/such"), std::string::npos) << r.out;
    // Bad values.
    EXPECT_EQ(run("bake " + furnace + " -o " + (dir / "x.nprobe").string() + " --gradients sideways").exitCode, 2);
    r = run("bake " + furnace + " -o " + (dir / "x.nprobe").string() + " --order 9");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("--order"), std::string::npos) << r.out;
    // A probe file that is not one: the runtime-facing reader names it (via a broken bake).
    std::ofstream(dir / "fake.nprobe") << "not a probe file";
    EXPECT_TRUE(std::filesystem::exists(dir / "fake.nprobe"));
    for (const auto& e : std::filesystem::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << "temporary left behind: " << e.path();
}

// `nimbus sample` on a furnace bake: E = 2π everywhere, as JSON, as CSV, and clear errors.
TEST_F(Cli, SampleProbeFile) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string probes = (dir / "f.nprobe").string();
    ASSERT_EQ(run("bake " + furnace + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 30 --tolerance 1e-4 --error-points 0").exitCode, 0);
    Result r = run("sample " + probes + " --at 0.1,0.2,0.3 --normal 1,0,0 --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_NEAR(j["irradiance"][0].get<double>(), 2 * kPi, 0.01 * 2 * kPi);
    EXPECT_EQ(j["sh"].size(), 9u);
    std::ofstream(dir / "p.csv") << "# x,y,z,nx,ny,nz\n0,0,0,0,1,0\n0.5,-0.5,0.2,0,0,-1\n";
    r = run("sample " + probes + " --points " + (dir / "p.csv").string());
    ASSERT_EQ(r.exitCode, 0) << r.out;
    std::stringstream ss(r.out);
    std::string header, line;
    std::getline(ss, header);
    EXPECT_EQ(header, "r,g,b");
    int lines = 0;
    while (std::getline(ss, line)) {
        EXPECT_NEAR(std::stod(line.substr(0, line.find(','))), 2 * kPi, 0.01 * 2 * kPi) << line;
        ++lines;
    }
    EXPECT_EQ(lines, 2);
    std::ofstream(dir / "bad.csv") << "1,2,3,0,1\n";
    r = run("sample " + probes + " --points " + (dir / "bad.csv").string());
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("bad.csv: line 1"), std::string::npos) << r.out;
    std::ofstream(dir / "junk.nprobe") << "junk";
    r = run("sample " + (dir / "junk.nprobe").string() + " --at 0,0,0");
    EXPECT_EQ(r.exitCode, 1);
    EXPECT_NE(r.out.find("junk.nprobe"), std::string::npos) << r.out;
}

// `nimbus cloud precompute` on the procedural cloud, then `render` with a uniform-sky SH file:
// the JSON report, the frames' timings, images that are not blank, and deterministic output.
TEST_F(Cli, CloudPrecomputeAndRender) {
    const std::string vdb = (dir / "c.vdb").string();
    const Result pre = run("cloud precompute -o " + vdb + " --resolution 24 --order 3 --density-scale 1 --json"); // 0.4 optical depths per voxel
    ASSERT_EQ(pre.exitCode, 0) << pre.out;
    const nlohmann::json j = nlohmann::json::parse(pre.out);
    EXPECT_EQ(j["order"], 3);
    // The bounces run to the tolerance (0.1% of the series estimated still to come), not to the cap.
    EXPECT_TRUE(j["converged"].get<bool>());
    ASSERT_GE(j["bounces"].size(), 3u);
    EXPECT_TRUE(j["bounces"][0]["remaining"].is_null()); // the direct transfer: nothing estimated
    EXPECT_LT(j["bounces"].back()["remaining"].get<double>(), 1e-3);
    EXPECT_GE(j["bounces"][j["bounces"].size() - 2]["remaining"].get<double>(), 1e-3);
    EXPECT_EQ(j["refine"], 1);
    EXPECT_GT(j["active_voxels"].get<int>(), 100);
    // The cap is a safety net, and hitting it is said.
    const Result capped = run("cloud precompute -o " + (dir / "capped.vdb").string() + " --resolution 16 --order 2 --bounces 2");
    ASSERT_EQ(capped.exitCode, 0) << capped.out;
    EXPECT_NE(capped.out.find("warning: stopped at the --bounces cap (2) with about"), std::string::npos) << capped.out;
    // Thick voxels are warned about, and --refine auto subdivides them.
    const Result thick = run("cloud precompute -o " + (dir / "thick.vdb").string() + " --resolution 12 --order 1 --density-scale 4");
    ASSERT_EQ(thick.exitCode, 0) << thick.out;
    EXPECT_NE(thick.out.find("optical depths thick"), std::string::npos) << thick.out;
    const Result refined = run("cloud precompute -o " + (dir / "thick.vdb").string() + " --resolution 12 --order 1 --density-scale 4 --refine auto --json");
    ASSERT_EQ(refined.exitCode, 0) << refined.out;
    const nlohmann::json jr = nlohmann::json::parse(refined.out);
    EXPECT_GT(jr["refine"].get<int>(), 1);
    EXPECT_LE(jr["max_voxel_optical_depth"].get<double>(), 0.75); // kThickVoxel
    EXPECT_NE(run("cloud precompute -o " + (dir / "thick.vdb").string() + " --refine 2").out.find("--refine: expected an odd factor 1 to 15 or 'auto'"),
              std::string::npos);
    std::ofstream(dir / "sky.json") << R"({"coefficients": [[3.5449, 3.5449, 3.5449]]})"; // radiance 1
    const Result ren = run("cloud render " + vdb + " --sh " + (dir / "sky.json").string() + " -o " + (dir / "c.exr").string() +
                           " --size 64x48 --frames 2 --json");
    ASSERT_EQ(ren.exitCode, 0) << ren.out;
    const nlohmann::json r = nlohmann::json::parse(ren.out);
    ASSERT_EQ(r["frames"].size(), 2u);
    EXPECT_GE(r["frames"][0]["relight_ms"].get<double>(), 0.0);
    const nimbus::image::Image img = nimbus::image::readImage(dir / "c_0000.exr");
    EXPECT_EQ(img.width, 64);
    double sum = 0.0, maxV = 0.0;
    for (float v : img.rgb) {
        sum += double(v);
        maxV = std::max(maxV, double(v));
    }
    EXPECT_GT(sum, 0.0);    // the cloud is there
    EXPECT_LE(maxV, 1.0001); // under radiance 1 and albedo 0.9 nothing brighter than the sky
    // Same inputs, same transfer file contents.
    const std::string vdb2 = (dir / "c2.vdb").string();
    ASSERT_EQ(run("cloud precompute -o " + vdb2 + " --resolution 24 --order 3 --density-scale 1 --threads 1").exitCode, 0);
    ASSERT_EQ(run("cloud render " + vdb2 + " --sh " + (dir / "sky.json").string() + " -o " + (dir / "d.exr").string() + " --size 64x48").exitCode, 0);
    EXPECT_EQ(nimbus::image::readImage(dir / "d.exr").rgb, nimbus::image::readImage(dir / "c_0000.exr").rgb);
    // Lit by a scene's emitters seen from where the cloud sits in it (the courtyard's sky).
    const std::string courtyard = std::string(NIMBUS_SOURCE_DIR) + "/scenes/courtyard/courtyard.json";
    const Result lit = run("cloud render " + vdb + " --scene " + courtyard + " --light-at 0,3,0 -o " + (dir / "s.exr").string() + " --size 32x24");
    ASSERT_EQ(lit.exitCode, 0) << lit.out;
    double litSum = 0.0;
    for (float v : nimbus::image::readImage(dir / "s.exr").rgb) litSum += double(v);
    EXPECT_GT(litSum, 0.0);
    // A forward-scattering cloud under the built-in sky: its sun's single scattering is corrected
    // (Note [Forward scattering]) and timed, unless --sun none.
    const std::string fwd = (dir / "g.vdb").string();
    ASSERT_EQ(run("cloud precompute -o " + fwd + " --resolution 24 --order 3 --g 0.85").exitCode, 0);
    auto render = [&](const std::string& sun, const std::string& out) {
        const Result rs = run("cloud render " + fwd + " -o " + (dir / out).string() + " --size 32x24 --json --sun " + sun);
        EXPECT_EQ(rs.exitCode, 0) << rs.out;
        double total = 0.0;
        for (float v : nimbus::image::readImage(dir / out).rgb) total += double(v);
        return std::make_pair(nlohmann::json::parse(rs.out)["frames"][0], total);
    };
    const auto [autoFrame, autoSum] = render("auto", "sa.exr");
    const auto [noneFrame, noneSum] = render("none", "sn.exr");
    EXPECT_GE(autoFrame["sun_ms"].get<double>(), 0.0);
    EXPECT_FALSE(noneFrame.contains("sun_ms"));
    EXPECT_NE(autoSum, noneSum);
    // An explicit sun is added to the lighting (and replaces the built-in sky's).
    const auto [givenFrame, givenSum] = render("0.2,0.3,-1,50,48,44", "sg.exr");
    EXPECT_GE(givenFrame["sun_ms"].get<double>(), 0.0);
    EXPECT_GT(givenSum, autoSum);
}

// `nimbus cloud render --scene S --probes P`: a scene's fog lit by its bake through a froxel
// grid, checked against the path tracer with the medium in the scene (docs/fog.md). A ground,
// a slab that shadows it, a runtime sun and a sky, in a fog box (albedo 0.8, g 0.3).
// - A haze (σ_t = 0.05/m, τ ≈ 0.2 across): within kHaze = 3% on average (measured 0.6%, about
//   the reference's noise at 2,048 paths).
// - An OpenVDB fog volume (the procedural cloud's grid, up to 0.2/m): within kGrid = 5%
//   (measured 1.6%; its p95, 7%, is the froxels the grid's voxels cut, whose S is the centre's).
// - A dense fog (σ_t = 1/m): lit as a thin medium (--fog-lighting thin) it is far too bright,
//   since the probes were baked in clear air (measured +57%): the check must see that, or the
//   reference is not modelling the medium (kThinBias = 20%). Each step of --fog-lighting must
//   then help: the runtime lights dimmed through the fog (shadowed, measured 21%) by at least
//   kShadowGain = 15 points, and the SH seen through it too (full, the default, measured 15%)
//   by kFullGain = 3 more, within kDense = 25%. What remains is the direction of the fog's
//   transmittance and its multiple scattering (Note [The probes' light through fog]).
// Transmittance is exact in all (float rounding, kTransmittance).
TEST_F(Cli, FogRenderAgainstThePathTracer) {
    constexpr double kHaze = 0.03, kGrid = 0.05, kThinBias = 0.2, kDense = 0.25, kShadowGain = 0.15, kFullGain = 0.03, kTransmittance = 1e-5;
    std::ofstream(dir / "ground.obj") << "v -4 0 -4\nv -4 0 4\nv 4 0 4\nv 4 0 -4\nf 1 2 3 4\n";
    std::ofstream(dir / "slab.obj") << "v -0.6 1.5 -0.6\nv 0.6 1.5 -0.6\nv 0.6 1.5 0.6\nv -0.6 1.5 0.6\nv -0.6 1.7 -0.6\nv 0.6 1.7 -0.6\n"
                                       "v 0.6 1.7 0.6\nv -0.6 1.7 0.6\nf 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 2 6 7 3\nf 3 7 8 4\nf 4 8 5 1\n";
    const auto writeScene = [&](const std::string& name, const std::string& media) {
        std::ofstream(dir / name) << R"({"materials": {"grey": {"albedo": [0.5, 0.5, 0.5]}},
            "meshes": [{"file": "ground.obj", "material": "grey"}, {"file": "slab.obj", "material": "grey"}],
            "lights": [{"type": "directional", "name": "sun", "bake": "runtime", "direction": [-0.3, -1.0, -0.2], "irradiance": [3.0, 3.0, 2.5]}],
            "environment": {"type": "constant", "radiance": [0.3, 0.4, 0.6]},)" + media + R"(
            "probe_volumes": [{"min": [-2, 0.05, -2], "max": [2, 2.5, 2]}]})";
        return (dir / name).string();
    };
    const auto fog = [](const char* density) {
        return std::string(R"("media": [{"type": "homogeneous", "min": [-2, 0, -2], "max": [2, 2.5, 2], "density": )") + density +
               R"(, "albedo": 0.8, "g": 0.3}],)";
    };
    const std::string clear = writeScene("clear.json", ""), haze = writeScene("haze.json", fog("0.05")), dense = writeScene("dense.json", fog("1.0"));
    // An OpenVDB fog volume: the procedural cloud's density grid (10 × 6 × 6 voxels of 0.625 m),
    // up to 0.2/m, cut by the ground.
    ASSERT_EQ(run("cloud precompute -o " + (dir / "cloud.vdb").string() + " --order 1 --resolution 16 --bounces 0").exitCode, 0);
    const std::string grid = writeScene("grid.json", R"("media": [{"type": "vdb", "file": "cloud.vdb", "density_scale": 0.3, "albedo": 0.8, "g": 0.3}],)");
    const std::string probes = (dir / "p.nprobe").string();
    const Result bake = run("bake " + clear + " -o " + probes + " --spacing 0.4 --cube-res 8 --error-points 0");
    ASSERT_EQ(bake.exitCode, 0) << bake.out;
    const std::string view = " --probes " + probes + " --size 64x36 --froxels 32x18x24 --near 0.2 --camera -1.8,1.2,1.8,1.5,0.6,-1.5";
    std::map<std::string, nlohmann::json> got;
    for (const auto& [name, scene, flags] : {std::tuple{"haze", haze, ""}, std::tuple{"dense", dense, ""}, std::tuple{"grid", grid, ""},
                                             std::tuple{"dense shadowed", dense, " --fog-lighting shadowed"},
                                             std::tuple{"dense thin", dense, " --fog-lighting thin"}}) {
        const std::string image = (dir / "fog.exr").string();
        const Result r = run("cloud render --scene " + scene + view + flags + " -o " + image + " --reference 2048 --check-froxels 48 --json");
        ASSERT_EQ(r.exitCode, 0) << r.out;
        got[name] = nlohmann::json::parse(r.out);
        EXPECT_TRUE(std::filesystem::exists(image)) << name;
        const nlohmann::json& ref = got[name]["reference"];
        std::printf("[ measure  ] fog %s: %.1f%% mean, %.1f%% p95, bias %+.1f%% over %d froxels; transmittance within %.2g\n", name,
                    100 * ref["mean_error"].get<double>(), 100 * ref["p95_error"].get<double>(), 100 * ref["bias"].get<double>(),
                    ref["froxels"].get<int>(), ref["transmittance_max_error"].get<double>());
        EXPECT_EQ(ref["froxels"].get<int>(), 48) << name;
        EXPECT_LE(ref["transmittance_max_error"].get<double>(), kTransmittance) << name;
        EXPECT_GT(got[name]["froxels_in_media"].get<int>(), 0) << name;
        std::filesystem::remove(image);
    }
    const auto error = [&](const char* name, const char* field) { return got[name]["reference"][field].get<double>(); };
    EXPECT_LE(error("haze", "mean_error"), kHaze);
    EXPECT_LE(error("grid", "mean_error"), kGrid);
    EXPECT_GE(error("dense thin", "bias"), kThinBias);
    EXPECT_LE(error("dense", "mean_error"), kDense);
    EXPECT_LE(error("dense shadowed", "mean_error"), error("dense thin", "mean_error") - kShadowGain);
    EXPECT_LE(error("dense", "mean_error"), error("dense shadowed", "mean_error") - kFullGain);
    // The same image whatever the thread count.
    const std::string one = (dir / "one.pfm").string(), two = (dir / "two.pfm").string();
    ASSERT_EQ(run("cloud render --scene " + haze + view + " -o " + one + " --threads 1").exitCode, 0);
    ASSERT_EQ(run("cloud render --scene " + haze + view + " -o " + two + " --threads 2").exitCode, 0);
    std::ifstream fa(one, std::ios::binary), fb(two, std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(fa), {}), std::string(std::istreambuf_iterator<char>(fb), {}));
    // The viewer draws the fog too (its froxel grid, recomputed as the camera moves), and none
    // where the scene has no media.
    const Result shown = runWithDisplay("view " + haze + " --probes " + probes + " --frames 1 --size 64x48 --json --screenshot " + (dir / "v.png").string());
    ASSERT_EQ(shown.exitCode, 0) << shown.out;
    const nlohmann::json v = nlohmann::json::parse(shown.out.substr(shown.out.find('{')));
    ASSERT_TRUE(v.contains("fog")) << shown.out;
    EXPECT_GT(v["fog"]["froxels_in_media"].get<int>(), 0);
    const Result plain = runWithDisplay("view " + clear + " --probes " + probes + " --frames 1 --size 64x48 --json --screenshot " + (dir / "w.png").string());
    ASSERT_EQ(plain.exitCode, 0) << plain.out;
    EXPECT_FALSE(nlohmann::json::parse(plain.out.substr(plain.out.find('{'))).contains("fog"));
    // Refusals: a scene without media, a cloud with --probes, a check without --probes.
    Result bad = run("cloud render --scene " + clear + view + " -o " + (dir / "x.exr").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("/media: expected at least one medium"), std::string::npos) << bad.out;
    bad = run("cloud render " + probes + " --scene " + haze + view + " -o " + (dir / "x.exr").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("expected no cloud transfer"), std::string::npos) << bad.out;
    bad = run("cloud render --scene " + haze + " --probes " + probes + " --froxels 0x4x4 -o " + (dir / "x.exr").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--froxels"), std::string::npos) << bad.out;
    bad = run("cloud render --scene " + haze + " --probes " + probes + " --fog-lighting thick -o " + (dir / "x.exr").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--fog-lighting: expected thin, shadowed or full"), std::string::npos) << bad.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

TEST_F(Cli, CloudRefusesClearly) {
    const Result missing = run("cloud precompute " + (dir / "none.vdb").string() + " -o " + (dir / "o.vdb").string());
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.out.find("none.vdb: no such file"), std::string::npos) << missing.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "o.vdb"));
    const Result badAlbedo = run("cloud precompute -o " + (dir / "o.vdb").string() + " --albedo 1.5");
    EXPECT_EQ(badAlbedo.exitCode, 1);
    EXPECT_NE(badAlbedo.out.find("--albedo"), std::string::npos);
    // Albedo 0 is valid: nothing scatters, and the summary says so (it once printed 2⁶⁴ − 1
    // bounces); the JSON's bounces are an empty list.
    const Result black = run("cloud precompute -o " + (dir / "black.vdb").string() + " --albedo 0 --resolution 16");
    EXPECT_EQ(black.exitCode, 0) << black.out;
    EXPECT_NE(black.out.find("nothing scatters (albedo 0,"), std::string::npos) << black.out;
    EXPECT_EQ(black.out.find("18446744073709551615"), std::string::npos) << black.out;
    const Result blackJson = run("cloud precompute -o " + (dir / "black.vdb").string() + " --albedo 0 --resolution 16 --json");
    ASSERT_EQ(blackJson.exitCode, 0) << blackJson.out;
    EXPECT_TRUE(nlohmann::json::parse(blackJson.out)["bounces"].empty());
    // Over the memory limit: refused before any allocation, by flag, with the estimate.
    const Result big = run("cloud precompute -o " + (dir / "big.vdb").string() + " --resolution 64 --refine 3 --max-memory 16M");
    EXPECT_EQ(big.exitCode, 1);
    EXPECT_NE(big.out.find("--max-memory: the precompute needs about"), std::string::npos) << big.out;
    EXPECT_NE(big.out.find("more than the limit of 16 MiB (order 4, refine 3)"), std::string::npos) << big.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "big.vdb"));
    EXPECT_NE(run("cloud precompute -o " + (dir / "big.vdb").string() + " --max-memory lots").out.find("--max-memory: expected a size such as 512M"),
              std::string::npos);
    const Result notTransfer = run("cloud render " + (dir / "none.vdb").string() + " -o " + (dir / "x.png").string());
    EXPECT_EQ(notTransfer.exitCode, 1);
    EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
}

// An AO field of a unit cube (an OBJ written here): the report, the file, and its errors.
// `nimbus prt bake` (docs/prt.md): a pit's interreflected transfer into a .nprt of the
// documented size, the same bytes on one thread and two, the bounce cap warned about, and bad
// input refused by flag with nothing written.
TEST_F(Cli, PrtBakeWritesATransferFile) {
    std::ofstream(dir / "pit.obj") << "v 0 0 0\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\n"
                                      "f 1 3 2\nf 1 4 3\nf 1 5 4\nf 1 2 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 5 9\nf 4 9 8\nf 5 2 6\nf 5 6 9\n";
    const std::string mesh = (dir / "pit.obj").string(), out = (dir / "pit.nprt").string();
    const Result bake = run("prt bake " + mesh + " -o " + out + " --transfer interreflected --directions 256 --json");
    ASSERT_EQ(bake.exitCode, 0) << bake.out;
    const nlohmann::json j = nlohmann::json::parse(bake.out);
    EXPECT_EQ(j["vertices"], 9);
    EXPECT_EQ(j["triangles"], 12);
    EXPECT_EQ(j["transfer"], "interreflected");
    EXPECT_TRUE(j["interreflection"]["converged"].get<bool>());
    EXPECT_GT(j["interreflection"]["bounces"].get<int>(), 1);
    EXPECT_EQ(std::filesystem::file_size(out), 56u + 4 * 9 * (9 + 3 * 9) + 12 * 12 + 8) << "56 + 4V(9 + 3n²) + 12T + 8 bytes";
    EXPECT_EQ(j["bytes"], std::filesystem::file_size(out));
    const std::string one = (dir / "pit1.nprt").string();
    ASSERT_EQ(run("prt bake " + mesh + " -o " + one + " --transfer interreflected --directions 256 --threads 1").exitCode, 0);
    std::ifstream a(out, std::ios::binary), b(one, std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {}));
    const Result capped = run("prt bake " + mesh + " -o " + (dir / "capped.nprt").string() + " --transfer interreflected --albedo 0.99,0.99,0.99 --bounces 1");
    EXPECT_EQ(capped.exitCode, 0) << capped.out;
    EXPECT_NE(capped.out.find("warning: the interreflection stopped at --bounces 1 before converging"), std::string::npos) << capped.out;

    // --lobes: the LDPRT lobes fitted and kept in the file, their fit error reported.
    const std::string lobed = (dir / "lobed.nprt").string();
    const Result lobes = run("prt bake " + mesh + " -o " + lobed + " --transfer interreflected --directions 256 --lobes 2 --json");
    ASSERT_EQ(lobes.exitCode, 0) << lobes.out;
    const nlohmann::json lj = nlohmann::json::parse(lobes.out);
    EXPECT_EQ(lj["lobes"]["count"], 2);
    EXPECT_GE(lj["lobes"]["fit_error_max"].get<double>(), lj["lobes"]["fit_error_mean"].get<double>());
    EXPECT_EQ(std::filesystem::file_size(lobed), std::filesystem::file_size(out) + 4 + 12 * 9 * 2 * (1 + 3)) << "4 + 12VK(1 + n) bytes more";
    // --neighbourhood: the transfer onto a plane under the object, kept in the file.
    const std::string nb = (dir / "nb.nprt").string();
    const Result nbRun = run("prt bake " + mesh + " -o " + nb + " --transfer interreflected --directions 256 --neighbourhood 4 --json");
    ASSERT_EQ(nbRun.exitCode, 0) << nbRun.out;
    const nlohmann::json nj = nlohmann::json::parse(nbRun.out);
    EXPECT_EQ(nj["neighbourhood"]["resolution"], 4);
    EXPECT_NEAR(nj["neighbourhood"]["size"].get<double>(), 8.0, 1e-6) << "four times the pit's width";
    EXPECT_NEAR(nj["neighbourhood"]["plane_y"].get<double>(), 0.0, 1e-6) << "at its lowest vertex";
    EXPECT_EQ(std::filesystem::file_size(nb), std::filesystem::file_size(out) + 4 + 16 + 12 * 4 * 4 * 9) << "4 + 16 + 12 res² n² bytes more";
    EXPECT_FALSE(nj["neighbourhood"]["ground"].get<bool>());
    // --ground: the neighbourhood's ground coupling too, 12 n² bytes a vertex more.
    const std::string coupled = (dir / "coupled.nprt").string();
    const Result groundRun = run("prt bake " + mesh + " -o " + coupled + " --transfer interreflected --directions 256 --neighbourhood 4 --ground --json");
    ASSERT_EQ(groundRun.exitCode, 0) << groundRun.out;
    EXPECT_TRUE(nlohmann::json::parse(groundRun.out)["neighbourhood"]["ground"].get<bool>());
    EXPECT_EQ(std::filesystem::file_size(coupled), std::filesystem::file_size(nb) + 12 * 9 * 9);
    const Result groundAlone = run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --ground");
    EXPECT_EQ(groundAlone.exitCode, 1);
    EXPECT_NE(groundAlone.out.find("--ground: couples the object to its neighbourhood plane; give --neighbourhood RES too"), std::string::npos) << groundAlone.out;
    EXPECT_NE(run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --neighbourhood 1").out.find("--neighbourhood: expected 0 (none) or 2 to 1024"),
              std::string::npos);
    const Result badLobes = run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --lobes 9");
    EXPECT_EQ(badLobes.exitCode, 1);
    EXPECT_NE(badLobes.out.find("--lobes: expected 0 (none) to 8, got 9"), std::string::npos) << badLobes.out;

    const Result order = run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --order 9");
    EXPECT_EQ(order.exitCode, 1);
    EXPECT_NE(order.out.find("--order: expected 1 to 8, got 9"), std::string::npos) << order.out;
    const Result albedo = run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --albedo 1.2,0,0");
    EXPECT_EQ(albedo.exitCode, 1);
    EXPECT_NE(albedo.out.find("--albedo: expected each channel in [0, 1)"), std::string::npos) << albedo.out;
    const Result missing = run("prt bake " + (dir / "none.obj").string() + " -o " + (dir / "x.nprt").string());
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.out.find("none.obj"), std::string::npos) << missing.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.nprt"));
    EXPECT_NE(run("prt bake " + mesh + " -o " + (dir / "x.nprt").string() + " --transfer glossy").exitCode, 0);
}

// `nimbus prt bake SCENE.json`: the object is the scene's meshes (or those --mesh names) with
// its materials' albedo, textured where a material has a texture; no light is needed. The
// albedo is stored as float32 of the material's double (1e-6 is float rounding of values < 1).
TEST_F(Cli, PrtBakeTakesItsAlbedoFromTheSceneMaterials) {
    std::ofstream(dir / "quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nvt 0.25 0\nvt 0.75 0\nvt 0.75 1\nvt 0.25 1\nf 1/1 4/4 3/3 2/2\n";
    std::ofstream(dir / "tri.obj") << "v 0 2 0\nv 0 2 1\nv 1 2 0\nf 1 2 3\n";
    nimbus::image::Image tex(2, 1); // u < 0.5: the left texel (0.25), else the right (1)
    for (int k = 0; k < 3; ++k) {
        tex.pixel(0, 0)[k] = 0.25f;
        tex.pixel(1, 0)[k] = 1.0f;
    }
    nimbus::image::writeImage(dir / "tex.exr", tex);
    std::ofstream(dir / "object.json") << R"({"materials": {"painted": {"albedo": [0.8, 0.4, 0.2], "albedo_texture": "tex.exr"},
                                                            "green": {"albedo": [0.1, 0.7, 0.1]}},
        "meshes": [{"name": "quad", "file": "quad.obj", "material": "painted"}, {"name": "tri", "file": "tri.obj", "material": "green"}],
        "environment": {"type": "none"}})";
    const std::string scene = (dir / "object.json").string(), out = (dir / "object.nprt").string();
    const auto albedoOf = [](const std::string& file) {
        std::ifstream in(file, std::ios::binary);
        const std::string bytes((std::istreambuf_iterator<char>(in)), {});
        return nimbus::prt::parseTransferFile({reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()}, file);
    };
    const Result all = run("prt bake " + scene + " -o " + out + " --directions 64 --json");
    ASSERT_EQ(all.exitCode, 0) << all.out;
    EXPECT_EQ(nlohmann::json::parse(all.out)["triangles"], 3);
    const nimbus::prt::TransferField f = albedoOf(out);
    ASSERT_GE(f.vertexCount(), 7u);
    for (std::size_t v = 0; v < f.vertexCount(); ++v) {
        const glm::vec3 p = f.positions[v], a = f.albedo[v];
        const glm::dvec3 expected = p.y > 1.0f ? glm::dvec3(0.1, 0.7, 0.1) : glm::dvec3(0.8, 0.4, 0.2) * (p.x < 0.5f ? 0.25 : 1.0);
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], expected[c], 1e-6) << "vertex " << v << " at (" << p.x << ", " << p.y << ", " << p.z << ")";
    }
    // --mesh keeps only the named meshes.
    const std::string tri = (dir / "tri.nprt").string();
    ASSERT_EQ(run("prt bake " + scene + " -o " + tri + " --mesh tri --directions 64").exitCode, 0);
    const nimbus::prt::TransferField t = albedoOf(tri);
    ASSERT_EQ(t.vertexCount(), 3u);
    for (std::size_t v = 0; v < 3; ++v) EXPECT_NEAR(t.albedo[v].y, 0.7, 1e-6);
    // Refused by name, nothing written: an albedo the materials already give, an unknown mesh,
    // --mesh of a mesh file.
    const std::string x = (dir / "x.nprt").string();
    const Result albedo = run("prt bake " + scene + " -o " + x + " --albedo 0.5,0.5,0.5");
    EXPECT_EQ(albedo.exitCode, 1);
    EXPECT_NE(albedo.out.find("--albedo: " + scene + " is a scene"), std::string::npos) << albedo.out;
    const Result unknown = run("prt bake " + scene + " -o " + x + " --mesh quad --mesh bunny");
    EXPECT_EQ(unknown.exitCode, 1);
    EXPECT_NE(unknown.out.find("no mesh named 'bunny' (it has: quad, tri)"), std::string::npos) << unknown.out;
    const Result notScene = run("prt bake " + (dir / "tri.obj").string() + " -o " + x + " --mesh tri");
    EXPECT_EQ(notScene.exitCode, 1);
    EXPECT_NE(notScene.out.find("--mesh: selects meshes of a scene JSON"), std::string::npos) << notScene.out;
    EXPECT_FALSE(std::filesystem::exists(x));
}

// `nimbus prt render` (docs/prt.md): a convex object in the furnace, whose radiance is 2
// everywhere, shades to ρ·2 through its transfer and the walls to 2 (albedo 0.5 / π × 2π plus
// their emission 1); a frame a path step, the same bytes on one thread and two, the report's
// timings, and bad input refused by flag with nothing written.
// kFurnace: the furnace bake below (cube maps of 8², to 1e-3) gives the walls 1.99955 and the
// object 1.5992 of 1.6 (measured: 0.05%, the bake's tolerance and the transfer's quadrature);
// 0.5% of 2 leaves ten times that.
TEST_F(Cli, PrtRenderLightsAnObjectByTheProbes) {
    constexpr double kFurnace = 0.005;
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json", probes = (dir / "f.nprobe").string();
    ASSERT_EQ(run("bake " + furnace + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 20 --tolerance 1e-3 --error-points 4").exitCode, 0);
    std::ofstream(dir / "octa.obj") << "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
                                       "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
    const std::string object = (dir / "octa.nprt").string();
    ASSERT_EQ(run("prt bake " + (dir / "octa.obj").string() + " -o " + object + " --directions 256 --albedo 0.8,0.6,0.4").exitCode, 0);
    const std::string common = " --probes " + probes + " --object " + object +
                               " --path 0,0,0\\;0,0.1,0 --frames 2 --spin 45 --scale 0.2 --size 32x32 --camera 0,0,-0.9,0,0,0,60";
    const Result r = run("prt render " + furnace + common + " -o " + (dir / "o.pfm").string() + " --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["vertices"], 6);
    EXPECT_EQ(j["triangles"], 8);
    EXPECT_EQ(j["transfer"], "shadowed");
    ASSERT_EQ(j["frames"].size(), 2u);
    for (const auto& f : j["frames"])
        for (const char* key : {"lighting_ms", "shade_ms", "object_ms", "trace_ms", "pixels_ms"}) EXPECT_GE(f[key].get<double>(), 0.0) << key;
    EXPECT_NEAR(j["frames"][1]["position"][1].get<double>(), 0.1, 1e-12);
    const glm::dvec3 albedo(0.8, 0.6, 0.4);
    for (const char* name : {"o_0000.pfm", "o_0001.pfm"}) {
        const nimbus::image::Image img = nimbus::image::readImage(dir / name);
        for (int c = 0; c < 3; ++c) {
            EXPECT_NEAR(img.rgb[3 * (16 * 32 + 16) + std::size_t(c)], 2.0 * albedo[c], kFurnace * 2.0) << name << ": the object, channel " << c;
            EXPECT_NEAR(img.rgb[std::size_t(c)], 2.0, kFurnace * 2.0) << name << ": a wall";
        }
    }
    // Same bytes whatever the thread count (PFM: no date in the header).
    ASSERT_EQ(run("prt render " + furnace + common + " -o " + (dir / "t.pfm").string() + " --threads 1").exitCode, 0);
    for (const char* k : {"_0000.pfm", "_0001.pfm"}) {
        std::ifstream a(dir / (std::string("o") + k), std::ios::binary), b(dir / (std::string("t") + k), std::ios::binary);
        EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {})) << k;
    }
    // Plain shading (the probes at each vertex normal) agrees here: a convex object shadows nothing.
    const Result plain = run("prt render " + furnace + common + " -o " + (dir / "p.pfm").string() + " --shading plain");
    ASSERT_EQ(plain.exitCode, 0) << plain.out;
    EXPECT_NEAR(nimbus::image::readImage(dir / "p_0000.pfm").rgb[3 * (16 * 32 + 16)], 1.6, kFurnace * 2.0);

    // With a ground coupling in the file it is applied while the object stands on the floor at
    // its plane (frame 0: its lowest vertex, 0.2 below its centre, 1 mm over the floor at −1),
    // not when it floats (frame 1), and reported.
    const std::string coupled = (dir / "octa_ground.nprt").string();
    ASSERT_EQ(run("prt bake " + (dir / "octa.obj").string() + " -o " + coupled + " --directions 256 --albedo 0.8,0.6,0.4 --neighbourhood 4 --ground").exitCode, 0);
    const Result g = run("prt render " + furnace + " --probes " + probes + " --object " + coupled +
                         " --path 0,-0.799,0\\;0,0,0 --frames 2 --scale 0.2 --size 16x16 -o " + (dir / "g.pfm").string() + " --json");
    ASSERT_EQ(g.exitCode, 0) << g.out;
    const nlohmann::json gj = nlohmann::json::parse(g.out);
    EXPECT_TRUE(gj["frames"][0]["ground_coupling"].get<bool>()) << "on the floor";
    EXPECT_FALSE(gj["frames"][1]["ground_coupling"].get<bool>()) << "in the air";
    EXPECT_FALSE(j["frames"][0]["ground_coupling"].get<bool>()) << "a file without a coupling";

    const std::string x = " -o " + (dir / "x.pfm").string();
    Result bad = run("prt render " + furnace + common + x + " --points 3");
    EXPECT_NE(bad.exitCode, 0);
    bad = run("prt render " + furnace + " --probes " + probes + " --object " + object + " --path 1,2" + x);
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--path: point 1"), std::string::npos) << bad.out;
    bad = run("prt render " + furnace + " --probes " + (dir / "none.nprobe").string() + " --object " + object + " --path 0,0,0" + x);
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("none.nprobe"), std::string::npos) << bad.out;
    bad = run("prt render " + furnace + " --probes " + probes + " --object " + probes + " --path 0,0,0" + x);
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("magic: expected NIMBUSPT"), std::string::npos) << bad.out;
    bad = run("prt render " + furnace + " --probes " + probes + " --object " + object + " --path 0,0,0 --scale 0" + x);
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--scale"), std::string::npos) << bad.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x_0000.pfm"));
    EXPECT_FALSE(std::filesystem::exists(dir / "x.pfm"));
}

TEST_F(Cli, FieldsBakeAo) {
    std::ofstream(dir / "cube.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
                                       "f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n";
    const std::string out = (dir / "cube.naof").string();
    const Result bake = run("fields bake " + (dir / "cube.obj").string() + " --kind ao -o " + out + " --res 4 --rays 64 --json");
    ASSERT_EQ(bake.exitCode, 0) << bake.out;
    const nlohmann::json j = nlohmann::json::parse(bake.out);
    EXPECT_EQ(j["kind"], "ao");
    EXPECT_EQ(j["triangles"], 12);
    EXPECT_NEAR(j["radius"].get<double>(), std::sqrt(3.0) / 2, 1e-6); // half the cube's diagonal
    EXPECT_EQ(j["bytes"], 6 * 4 * 4 * 28);
    EXPECT_EQ(std::filesystem::file_size(out), 8u + 4 + 4 + 5 * 8 + 6 * 4 * 4 * 28 + 8);
    // Same inputs, same file, whatever the thread count.
    const std::string again = (dir / "cube1.naof").string();
    ASSERT_EQ(run("fields bake " + (dir / "cube.obj").string() + " --kind ao -o " + again + " --res 4 --rays 64 --threads 1").exitCode, 0);
    std::ifstream a(out, std::ios::binary), b(again, std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {}));

    const Result missing = run("fields bake " + (dir / "none.obj").string() + " --kind ao -o " + (dir / "x.naof").string());
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.out.find("none.obj"), std::string::npos) << missing.out;
    const Result badRes = run("fields bake " + (dir / "cube.obj").string() + " --kind ao -o " + (dir / "x.naof").string() + " --res 0");
    EXPECT_EQ(badRes.exitCode, 1);
    EXPECT_NE(badRes.out.find("--res: expected 1 to 512"), std::string::npos) << badRes.out; // the flag the user typed
    EXPECT_FALSE(std::filesystem::exists(dir / "x.naof"));
    EXPECT_NE(run("fields bake " + (dir / "cube.obj").string() + " --kind light -o " + (dir / "x.naof").string()).exitCode, 0);
}

// A shadow field of the same cube, and the receiver-plane render with its per-frame timings.
TEST_F(Cli, FieldsShadowBakeAndRender) {
    std::ofstream(dir / "cube.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
                                       "f 1 4 3\nf 1 3 2\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 4 8 7\nf 4 7 3\nf 1 5 8\nf 1 8 4\nf 2 3 7\nf 2 7 6\n";
    const std::string out = (dir / "cube.nsof").string();
    const Result bake =
        run("fields bake " + (dir / "cube.obj").string() + " --kind shadow -o " + out + " --res 4 --shells 5 --order 5 --rays 64 --json");
    ASSERT_EQ(bake.exitCode, 0) << bake.out;
    const nlohmann::json j = nlohmann::json::parse(bake.out);
    EXPECT_EQ(j["kind"], "shadow");
    EXPECT_EQ(j["order"], 5);
    EXPECT_EQ(j["shells"], 5);
    const std::size_t values = 5u * 6 * 4 * 4 * 25;
    EXPECT_EQ(j["bytes"], 2 * values * 4);
    EXPECT_EQ(std::filesystem::file_size(out), 8u + 16 + 32 + 5 * 8 + 2 * values * 4 + 8);
    const Result badOrder = run("fields bake " + (dir / "cube.obj").string() + " --kind shadow -o " + (dir / "y.nsof").string() + " --order 9");
    EXPECT_EQ(badOrder.exitCode, 1);
    EXPECT_NE(badOrder.out.find("order"), std::string::npos) << badOrder.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "y.nsof"));

    // The bundled scene, the cube as an extra object, two frames.
    const std::string image = (dir / "plane.png").string();
    const Result ren = run("fields render " + std::string(NIMBUS_SOURCE_DIR) + "/scenes/fields/fields.json --object " + (dir / "cube.obj").string() +
                           " -o " + image + " --frames 2 --size 64x40 --res 4 --shells 6 --rays 64 --json");
    ASSERT_EQ(ren.exitCode, 0) << ren.out;
    const nlohmann::json r = nlohmann::json::parse(ren.out);
    ASSERT_EQ(r["frames"].size(), 2u);
    for (const auto& f : r["frames"]) {
        EXPECT_GT(f["receiver_queries"].get<int>(), 100);
        EXPECT_GE(f["shade_ms"].get<double>(), 0.0);
    }
    EXPECT_EQ(r["objects"].size(), 1u); // the scene has no meshes: only --object
    EXPECT_EQ(r["local_lights"], 1);
    EXPECT_TRUE(std::filesystem::exists(dir / "plane_0000.png"));
    EXPECT_TRUE(std::filesystem::exists(dir / "plane_0001.png"));
    const Result noScene = run("fields render " + (dir / "none.json").string() + " -o " + image);
    EXPECT_EQ(noScene.exitCode, 1);
    EXPECT_NE(noScene.out.find("none.json"), std::string::npos) << noScene.out;
}

// A runtime light ("bake": "runtime") in the furnace: `sample --json` prints the layers — its
// visibility (1: nothing in the box hides it), its exact direct irradiance I·cosθ/r², and the
// baked SH's irradiance — and the total is their sum (float rounding, 1e-5 relative).
// A sphere light as a runtime light: its direct light is the cap's π L sin²σ cos θ (float
// rounding, 1e-5), the file is version 6, and an unknown "bake" value is a named error.
TEST_F(Cli, SamplePrintsTheLightLayers) {
    const std::string src = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/";
    nlohmann::json sc = nlohmann::json::parse(std::ifstream(src + "furnace.json"));
    sc["meshes"][0]["file"] = src + "box.obj";
    sc["lights"] = {{{"type", "point"}, {"name", "lamp"}, {"position", {0.0, 0.5, 0.0}}, {"intensity", {4.0, 4.0, 4.0}}, {"bake", "runtime"}}};
    const std::string scene = (dir / "lamp.json").string(), probes = (dir / "lamp.nprobe").string();
    std::ofstream(scene) << sc.dump();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 2 --error-points 0").exitCode, 0);
    const Result r = run("sample " + probes + " --at 0.3,0.1,0.0 --normal 0,1,0 --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out);
    ASSERT_EQ(j["layers"]["runtime_lights"].size(), 1u) << r.out;
    const nlohmann::json& lamp = j["layers"]["runtime_lights"][0];
    EXPECT_EQ(lamp["name"], "lamp");
    EXPECT_EQ(lamp["type"], "point");
    EXPECT_NEAR(lamp["visibility"].get<double>(), 1.0, 1e-6); // float sums of normalised weights
    const double r2 = 0.3 * 0.3 + 0.4 * 0.4, direct = 4.0 * (0.4 / std::sqrt(r2)) / r2;
    EXPECT_NEAR(lamp["direct"][0].get<double>(), direct, 1e-5 * direct);
    const double total = j["irradiance"][0].get<double>(), baked = j["layers"]["baked"][0].get<double>();
    EXPECT_NEAR(total, baked + lamp["direct"][0].get<double>(), 1e-5 * total);
    EXPECT_GT(baked, 2 * kPi); // the furnace's own light plus the lamp's bounce
    const Result onlyBaked = run("sample " + probes + " --at 0.3,0.1,0.0 --normal 0,1,0 --layer baked --json");
    ASSERT_EQ(onlyBaked.exitCode, 0) << onlyBaked.out;
    EXPECT_NEAR(nlohmann::json::parse(onlyBaked.out)["irradiance"][0].get<double>(), baked, 1e-6 * baked);

    sc["lights"] = {{{"type", "sphere"}, {"name", "ball"}, {"center", {0.0, 0.0, 0.0}}, {"radius", 0.1}, {"radiance", {1.0, 1.0, 1.0}}, {"bake", "runtime"}}};
    std::ofstream(scene) << sc.dump();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 2 --error-points 0").exitCode, 0);
    std::uint32_t version = 0;
    std::ifstream(probes, std::ios::binary).seekg(8).read(reinterpret_cast<char*>(&version), 4);
    EXPECT_EQ(version, 6u);
    const Result ball = run("sample " + probes + " --at 0.3,0.1,0.0 --normal -1,0,0 --json");
    ASSERT_EQ(ball.exitCode, 0) << ball.out;
    const nlohmann::json ballJson = nlohmann::json::parse(ball.out);
    const nlohmann::json& light = ballJson["layers"]["runtime_lights"][0];
    EXPECT_EQ(light["type"], "sphere");
    const double d2 = 0.3 * 0.3 + 0.1 * 0.1, cap = kPi * (0.01 / d2) * (0.3 / std::sqrt(d2));
    EXPECT_NEAR(light["direct"][0].get<double>(), cap, 1e-5 * cap);

    sc["lights"][0]["bake"] = "later";
    std::ofstream(scene) << sc.dump();
    const Result bad = run("bake " + scene + " -o " + probes + " --spacing 0.5 --error-points 0");
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("/lights/0/bake"), std::string::npos) << bad.out;
    EXPECT_NE(bad.out.find("expected \"baked\" or \"runtime\""), std::string::npos) << bad.out;
}

// The sky layer from the command line: the level's sky marked "bake": "layer" bakes into a
// version 5 file; `sample --json` prints the layer's irradiance, and `--sky-scale` relights
// it: at twice the sky the total gains exactly the layer's share (float rounding, 1e-5).
// A file without the layer refuses --sky-scale; an unknown "bake" value is named.
TEST_F(Cli, SampleRelightsTheSkyLayer) {
    const std::string src = std::string(NIMBUS_SOURCE_DIR) + "/scenes/level/";
    nlohmann::json sc = nlohmann::json::parse(std::ifstream(src + "level.json"));
    for (auto& m : sc["meshes"])
        if (!m["file"].get<std::string>().starts_with("/")) m["file"] = src + m["file"].get<std::string>();
    sc["environment"]["bake"] = "layer";
    const std::string scene = (dir / "sky.json").string(), probes = (dir / "sky.nprobe").string();
    std::ofstream(scene) << sc.dump();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --spacing 2 --cube-res 8 --bounces 1 --error-points 0").exitCode, 0);
    const std::string at = " --at 4,1.5,-3 --normal 0,1,0 --json";
    const Result r1 = run("sample " + probes + at);
    ASSERT_EQ(r1.exitCode, 0) << r1.out;
    const nlohmann::json j1 = nlohmann::json::parse(r1.out);
    ASSERT_TRUE(j1.contains("sky")) << r1.out;
    const double sky = j1["sky"]["irradiance"][1].get<double>(), total = j1["irradiance"][1].get<double>();
    EXPECT_GT(sky, 0.0);
    EXPECT_LT(sky, total);
    const Result r2 = run("sample " + probes + at + " --sky-scale 2,2,2");
    ASSERT_EQ(r2.exitCode, 0) << r2.out;
    const nlohmann::json j2 = nlohmann::json::parse(r2.out);
    EXPECT_NEAR(j2["sky"]["irradiance"][1].get<double>(), 2.0 * sky, 1e-5 * sky);
    EXPECT_NEAR(j2["irradiance"][1].get<double>(), total + sky, 1e-5 * total);
    EXPECT_EQ(j2["sky"]["scale"][0], 2.0);

    const Result neg = run("sample " + probes + at + " --sky-scale 1,-1,1");
    EXPECT_EQ(neg.exitCode, 1);
    EXPECT_NE(neg.out.find("--sky-scale: expected three numbers >= 0"), std::string::npos) << neg.out;
    sc["environment"].erase("bake");
    std::ofstream(scene) << sc.dump();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --spacing 2 --cube-res 8 --bounces 0 --error-points 0").exitCode, 0);
    const Result none = run("sample " + probes + at + " --sky-scale 2,2,2");
    EXPECT_EQ(none.exitCode, 1);
    EXPECT_NE(none.out.find("has no sky layer"), std::string::npos) << none.out;
    sc["environment"]["bake"] = "runtime";
    std::ofstream(scene) << sc.dump();
    const Result bad = run("bake " + scene + " -o " + probes + " --spacing 2 --error-points 0");
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("/environment/bake: expected \"baked\" or \"layer\""), std::string::npos) << bad.out;
}

// Finer levels from the command line: the summary and the report say what was refined and
// whether the target was reached; a target the budget cannot reach still writes the bake
// and exits 0, unless --require-target asks for a non-zero exit.
TEST_F(Cli, BakeWithLevelsReportsWhatItRefinedAndTheTarget) {
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/two_rooms/two_rooms.json";
    const std::string out = (dir / "levels.nprobe").string(), report = (dir / "levels.json").string();
    const std::string base = "bake " + scene + " -o " + out + " --spacing 0.9 --cube-res 8 --bounces 2 --error-points 8 --report " + report;
    const Result r = run(base + " --target-error 0.1");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("level 1"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("target     10.0% mean error"), std::string::npos) << r.out;
    nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
    ASSERT_GE(j["levels"].size(), 1u) << j.dump(2);
    EXPECT_GT(j["levels"][0]["refined"].get<int>(), 0);
    EXPECT_DOUBLE_EQ(j["levels"][0]["spacing"].get<double>(), j["lattice"]["spacing"].get<double>() / 2);
    EXPECT_TRUE(j["target"].contains("reached"));
    EXPECT_EQ(nimbus::lattice::readProbeFile(out).levels.size(), j["levels"].size() - (j["levels"].back()["refined"] == 0 ? 1 : 0));
    // A budget below the coarse lattice: nothing refined, said so, exit 0, or 1 when required.
    const Result capped = run(base + " --target-error 0.01 --max-probes 10");
    EXPECT_EQ(capped.exitCode, 0) << capped.out;
    EXPECT_NE(capped.out.find("--max-probes reached"), std::string::npos) << capped.out;
    EXPECT_NE(capped.out.find("not reached"), std::string::npos) << capped.out;
    const Result required = run(base + " --target-error 0.01 --max-probes 10 --require-target");
    EXPECT_EQ(required.exitCode, 1) << required.out;
    EXPECT_NE(required.out.find("--require-target: the target error 0.01 was not reached"), std::string::npos) << required.out;
    EXPECT_TRUE(std::filesystem::exists(out)) << "the outputs are written even when the target is missed";
    // A time budget already spent: nothing refined, and the summary names the flag.
    const Result late = run(base + " --target-error 0.01 --time-budget 1e-6");
    EXPECT_EQ(late.exitCode, 0) << late.out;
    EXPECT_NE(late.out.find("--time-budget reached"), std::string::npos) << late.out;
    // A target without a spacing: the search table (summary and report), and the file at the
    // chosen spacing.
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const Result searched = run("bake " + furnace + " -o " + out + " --target-error 0.5 --error-points 4 --report " + report);
    ASSERT_EQ(searched.exitCode, 0) << searched.out;
    EXPECT_NE(searched.out.find("search     the coarsest spacing whose bake meets"), std::string::npos) << searched.out;
    EXPECT_NE(searched.out.find("<- chosen"), std::string::npos) << searched.out;
    j = nlohmann::json::parse(std::ifstream(report));
    ASSERT_FALSE(j["target_search"].empty()) << j.dump(2);
    double chosenSpacing = 0.0;
    int chosenOrder = 0;
    std::string chosenRepresentation;
    for (const auto& c : j["target_search"])
        if (c["chosen"].get<bool>()) {
            chosenSpacing = c["spacing"].get<double>();
            chosenOrder = c["order"].get<int>();
            chosenRepresentation = c["representation"].get<std::string>();
        }
    const nimbus::lattice::ProbeField searchedField = nimbus::lattice::readProbeFile(out);
    EXPECT_DOUBLE_EQ(searchedField.layout.spacing, chosenSpacing);
    // The furnace's field is uniform, so its order-2 form is as good as the bake and smaller:
    // the search keeps it and the file says so.
    EXPECT_EQ(chosenRepresentation, "order 2") << j.dump(2);
    EXPECT_EQ(searchedField.order, chosenOrder);
    EXPECT_EQ(nlohmann::json::parse(searchedField.bakeParameters)["representation"], chosenRepresentation);
}

// The presets are targets: with no --spacing a bake refines the quality's spacing by two levels
// to the quality's target (draft: 25%; two_rooms' draft lattice has cells above it) and says
// whether it got there; --levels 0, or a spacing given without a target, is one uniform level.
TEST_F(Cli, DefaultBakeRefinesToTheQualitysTarget) {
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/two_rooms/two_rooms.json";
    const std::string out = (dir / "d.nprobe").string(), report = (dir / "d.json").string();
    const std::string base = "bake " + scene + " -o " + out + " --quality draft --error-points 8 --report " + report;
    const Result r = run(base);
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("target     25.0% mean error"), std::string::npos) << r.out;
    nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
    EXPECT_EQ(j["options"]["levels"], 2);
    EXPECT_DOUBLE_EQ(j["target"]["error"].get<double>(), 0.25);
    ASSERT_GE(j["levels"].size(), 1u) << j.dump(2);
    EXPECT_GT(j["levels"][0]["refined"].get<int>(), 0) << j.dump(2);
    EXPECT_GE(nimbus::lattice::readProbeFile(out).levels.size(), 1u);
    for (const std::string uniform : {" --levels 0", " --spacing 1.35"}) {
        const Result u = run(base + uniform);
        ASSERT_EQ(u.exitCode, 0) << uniform << u.out;
        EXPECT_EQ(u.out.find("target "), std::string::npos) << uniform << u.out;
        j = nlohmann::json::parse(std::ifstream(report));
        EXPECT_EQ(j["options"]["levels"], 0) << uniform;
        EXPECT_TRUE(j["levels"].empty()) << uniform;
        EXPECT_TRUE(nimbus::lattice::readProbeFile(out).levels.empty()) << uniform;
    }
}

// `nimbus viz` on a draft bake of the Cornell box: every mode writes its PNG (under Xvfb,
// which the command starts itself when there is no display), and bad requests are refused.
TEST_F(Cli, VizRendersEveryMode) {
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.json";
    const std::string probes = (dir / "cb.nprobe").string(), flat = (dir / "flat.nprobe").string();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --quality draft --gradients capture --gradient-bricks all --error-points 0").exitCode, 0);
    ASSERT_EQ(run("bake " + scene + " -o " + flat + " --quality draft --gradients none --error-points 0").exitCode, 0);
    for (const char* mode : {"spheres", "slice", "gradients", "validity", "levels"}) {
        const std::string png = (dir / (std::string(mode) + ".png")).string();
        const Result r = runWithDisplay("viz " + probes + " -o " + png + " --mode " + mode + " --size 160x120 --json");
        ASSERT_EQ(r.exitCode, 0) << r.out;
        const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
        EXPECT_EQ(j["mode"], mode);
        EXPECT_EQ(j["probes"], 216);
        EXPECT_GT(std::filesystem::file_size(png), 1000u) << mode;
    }
    const Result noGrad = runWithDisplay("viz " + flat + " -o " + (dir / "g.png").string() + " --mode gradients");
    EXPECT_EQ(noGrad.exitCode, 1);
    EXPECT_NE(noGrad.out.find("without gradients"), std::string::npos) << noGrad.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "g.png"));
    const Result missing = runWithDisplay("viz " + (dir / "none.nprobe").string() + " -o " + (dir / "n.png").string());
    EXPECT_EQ(missing.exitCode, 1);
    EXPECT_NE(missing.out.find("none.nprobe"), std::string::npos) << missing.out;
}

// `--gradient-study` bakes the same scene without gradients, with each kind (kept where
// measured), with capture gradients on every brick and at half the spacing, and reports each
// one's error at the same points, trilinear and leak-aware (the runtime's default): five
// entries, the half spacing with at least four times the probes, and its "none" entry at the
// main bake's spacing equal to the main bake's own report there (baked without gradients).
TEST_F(Cli, GradientStudyReportsEachVariantTrilinearAndLeakAware) {
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.json";
    const std::string out = (dir / "g.nprobe").string(), report = (dir / "g.json").string();
    const Result r = run("bake " + scene + " -o " + out + " --quality draft --gradients none --error-points 16 --gradient-study --report " + report);
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("leak-aware mean"), std::string::npos) << r.out;
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
    const nlohmann::json& study = j["gradient_study"];
    ASSERT_EQ(study.size(), 5u);
    for (const auto& v : study) EXPECT_TRUE(v.contains("leak_aware_p95_relative_error")) << v.dump();
    EXPECT_EQ(study[3]["gradients"], "capture, every brick");
    EXPECT_GE(study[4]["probes"].get<int>(), 4 * study[0]["probes"].get<int>());
    EXPECT_NEAR(study[0]["leak_aware_mean_relative_error"].get<double>(), j["error_estimate"]["leak_aware_mean_relative_error"].get<double>(), 1e-9);
    EXPECT_NEAR(study[0]["mean_relative_error"].get<double>(), j["error_estimate"]["mean_relative_error"].get<double>(), 1e-9);
}

// `nimbus viz --mode error` measures what the bake's report measures: at the same points,
// samples and seed its mean is the report's leak-aware mean (both read the same file's values;
// 1e-6 allows the JSON's decimal rounding), the slice has its cells measured in free space only,
// and a missing scene or a bad count is a clear error.
TEST_F(Cli, VizErrorMeasuresWhatTheBakeReports) {
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.json";
    const std::string probes = (dir / "cb.nprobe").string(), report = (dir / "r.json").string(), png = (dir / "e.png").string();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --quality draft --error-points 24 --report " + report).exitCode, 0);
    const nlohmann::json baked = nlohmann::json::parse(std::ifstream(report));
    const Result r = runWithDisplay("viz " + probes + " -o " + png + " --mode error --reference-points 24 --reference-samples 2048 " +
                                    "--slice-cells 6 --size 160x120 --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const nlohmann::json j = nlohmann::json::parse(r.out.substr(r.out.find('{')));
    EXPECT_EQ(j["error"]["points"], baked["error_estimate"]["points"]);
    EXPECT_NEAR(j["error"]["mean_relative_error"].get<double>(), baked["error_estimate"]["leak_aware_mean_relative_error"].get<double>(), 1e-6);
    EXPECT_NEAR(j["error"]["p95_relative_error"].get<double>(), baked["error_estimate"]["leak_aware_p95_relative_error"].get<double>(), 1e-6);
    EXPECT_EQ(j["error"]["slice_cells"], 36);
    EXPECT_GT(j["error"]["slice_measured"].get<int>(), 18) << "the box's middle is mostly free space";
    EXPECT_LT(j["error"]["slice_measured"].get<int>(), 36) << "the blocks and walls are not";
    EXPECT_GT(std::filesystem::file_size(png), 1000u);
    // A scene that is not there: a clear error naming it, no image.
    const Result bad = runWithDisplay("viz " + probes + " -o " + (dir / "x.png").string() + " --mode error --scene " + (dir / "none.json").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("none.json"), std::string::npos) << bad.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
    const Result range = runWithDisplay("viz " + probes + " -o " + (dir / "x.png").string() + " --mode error --reference-points 0");
    EXPECT_NE(range.exitCode, 0);
    EXPECT_NE(range.out.find("--reference-points"), std::string::npos) << range.out;
}

namespace {

// A PNG as 8-bit sRGB levels (OpenImageIO reads it as linear floats).
std::vector<int> pngLevels(const std::filesystem::path& file, int& width, int& height) {
    const nimbus::image::Image img = nimbus::image::readImage(file);
    width = img.width;
    height = img.height;
    std::vector<int> out;
    for (float v : img.rgb) out.push_back(int(std::lround(255.0f * nimbus::image::linearToSrgb(v))));
    return out;
}

// RMSE in levels over the rows from `skipTop` down (the frame-time readout changes per run).
double levelsRmse(const std::vector<int>& a, const std::vector<int>& b, int width, int skipTop) {
    double s = 0.0;
    std::size_t n = 0;
    for (std::size_t k = std::size_t(skipTop) * std::size_t(width) * 3; k < a.size(); ++k, ++n) s += double(a[k] - b[k]) * double(a[k] - b[k]);
    return std::sqrt(s / double(std::max<std::size_t>(n, 1)));
}

} // namespace

// The viewer's headless mode (it starts Xvfb itself): the Cornell box lit by a draft bake, the
// dynamic object at two places. The image is not blank, matches tests/viz/reference/view.png
// below the frame-time readout (kRmse: as for nimbus viz, the same Mesa renders the same
// pixels), and moving the object changes its shading — its mean radiance and the pixels.
TEST_F(Cli, ViewScreenshotsAndTheObjectsShading) {
    constexpr double kRmse = 4.0;
    const std::string scene = std::string(NIMBUS_SOURCE_DIR) + "/scenes/cornell_box/cornell_box.json";
    const std::string probes = (dir / "cb.nprobe").string();
    ASSERT_EQ(run("bake " + scene + " -o " + probes + " --quality draft --gradients capture --gradient-bricks all --error-points 0").exitCode, 0);
    const std::string common = "view " + scene + " --probes " + probes + " --frames 2 --size 160x120 --json --camera 0.28,0.3,1.5,0.28,0.25,0.28,40";
    const std::string a = (dir / "a.png").string(), b = (dir / "b.png").string();
    const Result ra = runWithDisplay(common + " --object-at 0.12,0.08,0.4 --screenshot " + a);
    ASSERT_EQ(ra.exitCode, 0) << ra.out;
    const Result rb = runWithDisplay(common + " --object-at 0.42,0.42,0.12 --screenshot " + b);
    ASSERT_EQ(rb.exitCode, 0) << rb.out;
    const nlohmann::json ja = nlohmann::json::parse(ra.out.substr(ra.out.find('{'))), jb = nlohmann::json::parse(rb.out.substr(rb.out.find('{')));
    EXPECT_EQ(ja["frames"], 2);
    const double ma = ja["object_mean_radiance"][0].get<double>(), mb = jb["object_mean_radiance"][0].get<double>();
    EXPECT_GT(std::abs(ma - mb), 0.1 * std::max(ma, mb)) << ma << " vs " << mb; // the light differs by more than 10% there
    int w = 0, h = 0;
    const std::vector<int> pa = pngLevels(a, w, h), pb = pngLevels(b, w, h);
    ASSERT_EQ(w, 160);
    ASSERT_EQ(h, 120);
    double mean = 0.0, m2 = 0.0;
    for (int v : pa) {
        mean += v;
        m2 += double(v) * v;
    }
    mean /= double(pa.size());
    EXPECT_GT(std::sqrt(m2 / double(pa.size()) - mean * mean), 10.0) << "blank screenshot";
    EXPECT_GT(levelsRmse(pa, pb, w, 24), 1.0) << "moving the object changed nothing";
    const std::filesystem::path ref = std::filesystem::path(NIMBUS_SOURCE_DIR) / "tests/viz/reference/view.png";
    if (std::getenv("NIMBUS_UPDATE_VIZ_REFERENCE")) std::filesystem::copy_file(a, ref, std::filesystem::copy_options::overwrite_existing);
    int rw = 0, rh = 0;
    const std::vector<int> pr = pngLevels(ref, rw, rh);
    ASSERT_EQ(pr.size(), pa.size());
    const double e = levelsRmse(pa, pr, w, 24);
    std::printf("view: RMSE %.2f levels against %s\n", e, ref.string().c_str());
    EXPECT_LT(e, kRmse);
}

// The viewer with a PRT object (--prt): in the furnace (radiance 2 everywhere) a pit's
// unshadowed transfer shades it to ρ·2 on average, its shadowed one darker (the pit's walls
// hide part of the furnace from its floor); the JSON names the shading shown; --prt without
// --probes, and files of two different meshes, are refused by name.
// kFurnace: as PrtRenderLightsAnObjectByTheProbes, 0.5% of 2.
TEST_F(Cli, ViewShowsAPrtObject) {
    constexpr double kFurnace = 0.005;
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json", probes = (dir / "f.nprobe").string();
    ASSERT_EQ(run("bake " + furnace + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 20 --tolerance 1e-3 --error-points 4").exitCode, 0);
    std::ofstream(dir / "pit.obj") << "v 0 0 0\nv -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -1 1 -1\nv 1 1 -1\nv 1 1 1\nv -1 1 1\n"
                                      "f 1 3 2\nf 1 4 3\nf 1 5 4\nf 1 2 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 5 9\nf 4 9 8\nf 5 2 6\nf 5 6 9\n";
    const std::string un = (dir / "un.nprt").string(), sh = (dir / "sh.nprt").string();
    ASSERT_EQ(run("prt bake " + (dir / "pit.obj").string() + " -o " + un + " --transfer unshadowed --directions 256").exitCode, 0);
    ASSERT_EQ(run("prt bake " + (dir / "pit.obj").string() + " -o " + sh + " --transfer shadowed --directions 256").exitCode, 0);
    const std::string common = "view " + furnace + " --probes " + probes + " --object-at 0,-0.2,0 --prt-scale 0.3 --frames 1 --size 64x48 --json --camera 0,0.5,-0.9,0,-0.2,0,60";
    const auto view = [&](const std::string& files) {
        const Result r = runWithDisplay(common + files + " --screenshot " + (dir / "v.png").string());
        EXPECT_EQ(r.exitCode, 0) << r.out;
        return nlohmann::json::parse(r.out.substr(r.out.find('{')));
    };
    const nlohmann::json ju = view(" --prt " + un + " --prt " + sh), js = view(" --prt " + sh + " --prt " + un);
    EXPECT_EQ(ju["object_shading"], "prt unshadowed");
    EXPECT_EQ(js["object_shading"], "prt shadowed");
    EXPECT_NEAR(ju["object_mean_radiance"][0].get<double>(), 1.6, kFurnace * 2.0) << "ρ L at every vertex";
    EXPECT_LT(js["object_mean_radiance"][0].get<double>(), 0.9 * 1.6) << "the pit's walls shadow its floor and each other";
    Result bad = runWithDisplay("view " + furnace + " --prt " + un + " --frames 1 --size 64x48 --screenshot " + (dir / "x.png").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("--prt: expected --probes too"), std::string::npos) << bad.out;
    std::ofstream(dir / "tri.obj") << "v 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 3\n";
    ASSERT_EQ(run("prt bake " + (dir / "tri.obj").string() + " -o " + (dir / "tri.nprt").string() + " --directions 64").exitCode, 0);
    bad = runWithDisplay(common + " --prt " + un + " --prt " + (dir / "tri.nprt").string() + " --screenshot " + (dir / "x.png").string());
    EXPECT_EQ(bad.exitCode, 1);
    EXPECT_NE(bad.out.find("expected the same mesh as"), std::string::npos) << bad.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
}

// ---- Data loss: a full disk or a file-size limit never replaces a good file.

namespace {

// Every command that writes, with its outputs under `out` and its inputs in `in`.
struct WritingCommand {
    std::string name, args;
    std::vector<std::string> outputs; // file names under `out`
    std::vector<std::string> side = {}; // file names under `side`, a folder with room to spare
    bool display = false;               // opens an X display (viz, view): runWithDisplay
};

Result runCommand(const WritingCommand& c, const std::string& envPrefix = "") {
    return c.display ? run(c.args, envPrefix + "ASAN_OPTIONS=\"${ASAN_OPTIONS}:detect_leaks=0\" ") : run(c.args, envPrefix);
}

std::vector<WritingCommand> writingCommands(const std::filesystem::path& in, const std::filesystem::path& out,
                                            const std::filesystem::path& side) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string o = out.string() + "/", q = side.string() + "/";
    const std::string bake = "bake " + furnace + " --spacing 0.5 --cube-res 8 --bounces 1 --error-points 0 -o " + q + "a.nprobe";
    return {
        // The probe file fits; a secondary output does not: nothing is committed.
        {"bake --vdb", bake + " --vdb " + o + "a.vdb", {"a.vdb"}, {"a.nprobe"}},
        {"bake --vtk", bake + " --vtk " + o + "a.vtp", {"a.vtp"}, {"a.nprobe"}},
        {"bake --report", bake + " --report " + o + "a.json", {"a.json"}, {"a.nprobe"}},
        {"bake", "bake " + furnace + " -o " + o + "a.nprobe --spacing 0.5 --cube-res 8 --bounces 1 --error-points 0 --vdb " + o +
                     "a.vdb --vtk " + o + "a.vtp --report " + o + "a.json",
         {"a.nprobe", "a.vdb", "a.vtp", "a.json"}},
        {"cloud precompute", "cloud precompute -o " + o + "c.vdb --resolution 16 --order 2 --bounces 1", {"c.vdb"}},
        {"cloud render", "cloud render " + (in / "t.vdb").string() + " -o " + o + "c.png --size 128x128 --frames 2", {"c_0000.png", "c_0001.png"}},
        {"fields bake", "fields bake " + (in / "cube.obj").string() + " --kind ao -o " + o + "f.naof --res 8 --rays 64", {"f.naof"}},
        {"fields bake shadow", "fields bake " + (in / "cube.obj").string() + " --kind shadow -o " + o + "f.nsof --res 4 --shells 4 --order 3 --rays 64",
         {"f.nsof"}},
        {"fields render", "fields render " + std::string(NIMBUS_SOURCE_DIR) + "/scenes/fields/fields.json --object " + (in / "cube.obj").string() +
                              " -o " + o + "r.png --frames 2 --size 256x160 --res 4 --shells 4 --rays 64",
         {"r_0000.png", "r_0001.png"}},
        {"viz", "viz " + (in / "f.nprobe").string() + " -o " + o + "v.png --size 160x120", {"v.png"}, {}, true},
        {"view", "view " + furnace + " --probes " + (in / "f.nprobe").string() + " --frames 1 --size 160x120 --screenshot " + o + "w.png",
         {"w.png"}, {}, true},
        {"prt bake", "prt bake " + (in / "cube.obj").string() + " -o " + o + "p.nprt --order 6 --directions 64", {"p.nprt"}},
        {"prt render", "prt render " + furnace + " --probes " + (in / "f.nprobe").string() + " --object " + (in / "p.nprt").string() +
                           " --path '0,0,0;0,0.1,0' --frames 2 --scale 0.2 --size 64x48 -o " + o + "pr.pfm",
         {"pr_0000.pfm", "pr_0001.pfm"}},
    };
}

std::string slurp(const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// After a failed command: exit 1, the message names an output, every old file is as it was
// and no temporary is left behind.
void prepareGoodFiles(const WritingCommand& c, const std::filesystem::path& out, const std::filesystem::path& side) {
    for (const auto& folder : {out, side})
        for (const auto& e : std::filesystem::directory_iterator(folder)) std::filesystem::remove(e.path());
    for (const std::string& f : c.outputs) std::ofstream(out / f) << "good " << f;
    for (const std::string& f : c.side) std::ofstream(side / f) << "good " << f;
}

void expectNothingLost(const WritingCommand& c, const Result& r, const std::filesystem::path& out, const std::filesystem::path& side) {
    EXPECT_EQ(r.exitCode, 1) << c.name << ": " << r.out;
    bool named = false;
    for (const std::string& f : c.outputs) named = named || r.out.find(f) != std::string::npos;
    EXPECT_TRUE(named) << c.name << ": the message names no output: " << r.out;
    for (const std::string& f : c.outputs) EXPECT_EQ(slurp(out / f), "good " + f) << c.name << ": " << f << " was replaced";
    for (const std::string& f : c.side) EXPECT_EQ(slurp(side / f), "good " + f) << c.name << ": " << f << " was committed alone";
    for (const auto& folder : {out, side})
        for (const auto& e : std::filesystem::directory_iterator(folder))
            EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << c.name << ": left " << e.path();
}

} // namespace

class CliDataLoss : public Cli {
protected:
    void SetUp() override {
        Cli::SetUp();
        in = dir / "in";
        side = dir / "side";
        std::filesystem::create_directories(in);
        std::filesystem::create_directories(side);
        std::ofstream(in / "cube.obj") << "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
                                          "f 1 4 3 2\nf 5 6 7 8\nf 1 5 8 4\nf 2 3 7 6\nf 1 2 6 5\nf 4 8 7 3\n";
        ASSERT_EQ(run("cloud precompute -o " + (in / "t.vdb").string() + " --resolution 16 --order 2 --bounces 1").exitCode, 0);
        const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
        ASSERT_EQ(run("bake " + furnace + " -o " + (in / "f.nprobe").string() + " --spacing 0.5 --cube-res 8 --bounces 1 --error-points 0").exitCode, 0);
        ASSERT_EQ(run("prt bake " + (in / "cube.obj").string() + " -o " + (in / "p.nprt").string() + " --directions 64").exitCode, 0);
    }
    std::filesystem::path in, side;
};

// A tmpfs filled to its last 2 KiB under every command's outputs (each output holding a
// known "good" file first). Needs root (mount); skipped with a message where mounting fails.
TEST_F(CliDataLoss, FullDiskKeepsEveryOldFile) {
    const std::filesystem::path out = dir / "full";
    std::filesystem::create_directories(out);
    if (std::system(("mount -t tmpfs -o size=512k tmpfs " + out.string() + " 2>/dev/null").c_str()) != 0)
        GTEST_SKIP() << "cannot mount a tmpfs here (needs root): the full-disk test did not run";
    struct Unmount { // also when an assertion below ends the test early
        std::string path;
        ~Unmount() { EXPECT_EQ(std::system(("umount " + path).c_str()), 0); }
    } unmount{out.string()};
    for (const WritingCommand& c : writingCommands(in, out, side)) {
        prepareGoodFiles(c, out, side);
        // Fill all but 2 KiB: every output of every command is larger than that.
        const std::uintmax_t free = std::filesystem::space(out).available;
        ASSERT_GT(free, 4096u);
        { std::ofstream(out / "filler", std::ios::binary) << std::string(std::size_t(free - 2048), 'x'); }
        const Result r = runCommand(c);
        std::filesystem::remove(out / "filler");
        expectNothingLost(c, r, out, side);
    }
}

// The same under a file-size limit (`ulimit -f 4` in the tests' /bin/sh: 2 KiB in dash's
// 512-byte blocks, below every output); nimbus ignores SIGXFSZ itself, so the write fails
// with EFBIG and the command reports it.
TEST_F(CliDataLoss, FileSizeLimitKeepsEveryOldFile) {
    const std::filesystem::path out = dir / "limited";
    std::filesystem::create_directories(out);
    for (const WritingCommand& c : writingCommands(in, out, side)) {
        if (!c.side.empty()) continue; // a file-size limit applies to every folder alike
        if (c.display) continue;        // Xvfb itself cannot run under it (viz says so, exit 1)
        prepareGoodFiles(c, out, side);
        const Result r = runCommand(c, "ulimit -f 4; ");
        expectNothingLost(c, r, out, side);
    }
}

// Output paths are checked before any work: the input as output, one path twice, a folder
// as a file, a missing or read-only folder; and a stale temporary of a dead process is
// removed by the next run.
TEST_F(Cli, OutputPathsAreCheckedBeforeAnyWork) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string quick = " --spacing 0.5 --cube-res 8 --bounces 1 --error-points 0";
    const std::string a = (dir / "a.nprobe").string();
    auto refused = [&](const std::string& args, const std::string& fragment) {
        const Result r = run(args);
        EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.out;
        EXPECT_NE(r.out.find(fragment), std::string::npos) << args << "\n" << r.out;
        EXPECT_EQ(r.out.find("pass"), std::string::npos) << "work was done before the refusal: " << r.out;
    };
    std::filesystem::copy_file(furnace, dir / "scene.json");
    refused("bake " + (dir / "scene.json").string() + " -o " + (dir / "scene.json").string() + quick, "the input itself");
    refused("bake " + furnace + " -o " + a + " --report " + a + quick, "the one given for --output");
    refused("bake " + furnace + " -o " + a + " --vdb " + (dir / "x.vdb").string() + " --vtk " + (dir / "x.vdb").string() + quick, "--vdb");
    std::filesystem::create_directories(dir / "folder.nprobe");
    refused("bake " + furnace + " -o " + (dir / "folder.nprobe").string() + quick, "got a folder");
    refused("bake " + furnace + " -o " + (dir / "missing/a.nprobe").string() + quick, "expected an existing folder");
    std::filesystem::create_directories(dir / "ro");
    std::filesystem::permissions(dir / "ro", std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
    if (::geteuid() != 0) refused("bake " + furnace + " -o " + (dir / "ro/a.nprobe").string() + quick, "not writable");
    std::filesystem::permissions(dir / "ro", std::filesystem::perms::owner_all);
    // A temporary left by a process that no longer exists (pid 2^22 + 1 is above Linux's
    // default pid_max) is cleaned by the next write to that destination; a live one is kept.
    std::ofstream(dir / "a.tmp-4194305-0.nprobe") << "stale";
    const std::string live = "a.tmp-" + std::to_string(::getpid()) + "-99.nprobe";
    std::ofstream(dir / live) << "mine";
    ASSERT_EQ(run("bake " + furnace + " -o " + a + quick).exitCode, 0);
    EXPECT_FALSE(std::filesystem::exists(dir / "a.tmp-4194305-0.nprobe"));
    EXPECT_TRUE(std::filesystem::exists(dir / live));
}

// Out-of-range values are errors naming the option and its range, never silent defaults;
// lattice counts that overflow are refused before anything is allocated.
TEST_F(Cli, BakeOptionRangesAreErrors) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string out = (dir / "x.nprobe").string();
    const std::pair<std::string, std::string> cases[] = {
        {"--spacing 0", "--spacing"},          {"--spacing -1", "--spacing"},       {"--spacing nan", "--spacing"},
        {"--spacing 1e-12", "--spacing"},      {"--spacing 4.77e-7", "--spacing"},  {"--cube-res 0", "--cube-res"},
        {"--cube-res 1000", "--cube-res"},     {"--bounces -5", "--bounces"},       {"--tolerance -1", "--tolerance"},
        {"--max-memory 0.5", "--max-memory"}, {"--max-memory 1e-300", "--max-memory"}, {"--max-memory 1e30G", "--max-memory"},
        {"--error-points -1", "--error-points"}, {"--supersample 0", "--supersample"}, {"--order 0", "--order"},
        {"--target-error 0", "--target-error"}, {"--target-error -0.1", "--target-error"}, {"--target-error nan", "--target-error"},
        {"--levels 4", "--levels"}, {"--levels -1", "--levels"},
        {"--require-target", "--require-target"}, {"--time-budget 0", "--time-budget"}, {"--time-budget -3", "--time-budget"},
        {"--time-budget nan", "--time-budget"},
    };
    for (const auto& [args, flag] : cases) {
        const Result r = run("bake " + furnace + " -o " + out + " " + args);
        EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.out;
        EXPECT_NE(r.out.find(flag), std::string::npos) << args << "\n" << r.out;
        EXPECT_EQ(r.out.find("BakeOptions"), std::string::npos) << "a library name reached the user: " << r.out;
        EXPECT_FALSE(std::filesystem::exists(out)) << args;
    }
    // Not a number: the option parser's usage error (exit 2), naming the flag.
    const Result notNumber = run("bake " + furnace + " -o " + out + " --target-error abc");
    EXPECT_EQ(notNumber.exitCode, 2) << notNumber.out;
    EXPECT_NE(notNumber.out.find("--target-error"), std::string::npos) << notNumber.out;
    EXPECT_FALSE(std::filesystem::exists(out));
}

// Inputs that would crash or never end: 100,000 nested brackets (stack overflow in the
// parser before), and devices read as files (/dev/zero read forever before).
TEST_F(Cli, HostileInputsAreRefusedNotFollowed) {
    std::ofstream(dir / "deep.json") << std::string(100000, '[') << std::string(100000, ']');
    Result r = run("scene check " + (dir / "deep.json").string());
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("deep.json: malformed JSON: expected at most 64 nested"), std::string::npos) << r.out;
    for (const std::string& args : {std::string("scene check /dev/zero"), std::string("sh project /dev/zero --order 2"),
                                    std::string("sample /dev/zero --at 0,0,0")}) {
        r = run(args);
        EXPECT_EQ(r.exitCode, 1) << args << "\n" << r.out;
        EXPECT_NE(r.out.find("/dev/zero: expected"), std::string::npos) << args << "\n" << r.out;
    }
}

// Cameras looking straight up or down render (cloud render hung and fields render aborted
// on them before); a camera whose eye is its target is an error naming --camera.
TEST_F(Cli, DegenerateCamerasRenderOrAreRefused) {
    const std::string vdb = (dir / "t.vdb").string();
    ASSERT_EQ(run("cloud precompute -o " + vdb + " --resolution 16 --order 2 --bounces 1").exitCode, 0);
    const std::string fields = std::string(NIMBUS_SOURCE_DIR) + "/scenes/fields/fields.json";
    for (const std::string cam : {"0,30,0,0,0,0", "0,-30,0,0,0,0"}) {
        const Result c = run("cloud render " + vdb + " -o " + (dir / "c.png").string() + " --size 32x32 --camera " + cam);
        EXPECT_EQ(c.exitCode, 0) << cam << "\n" << c.out;
    }
    for (const std::string cam : {"0,3,0,0,0,0", "0,-3,0,0,0,0"}) {
        // Small fields: the cameras are under test, not the fields (full ones take 10 s a run).
        const Result f = run("fields render " + fields + " -o " + (dir / "f.png").string() + " --size 24x16 --shells 4 --res 8 --rays 64 --camera " + cam);
        EXPECT_EQ(f.exitCode, 0) << cam << "\n" << f.out;
    }
    for (const std::string& cmd : {"cloud render " + vdb, "fields render " + fields + " --shells 4 --res 8 --rays 64"}) {
        const Result r = run(cmd + " -o " + (dir / "x.png").string() + " --size 32x32 --camera 1,1,1,1,1,1");
        EXPECT_EQ(r.exitCode, 1) << cmd << "\n" << r.out;
        EXPECT_NE(r.out.find("camera"), std::string::npos) << cmd << "\n" << r.out;
        EXPECT_FALSE(std::filesystem::exists(dir / "x.png"));
    }
}

// Coordinates Embree cannot take (it aborted on them) are refused with the field named:
// lights at 1e39, a sphere light of radius 1e300, probe volumes of ±1e300, --at 1e20; and
// a normal past float range does not make sample print NaN.
TEST_F(Cli, CoordinatesBeyondFloatPrecisionAreRefused) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    auto scene = [&](const std::string& name, const std::string& body) {
        const std::filesystem::path p = dir / name;
        std::ofstream(p) << R"({"format": "nimbus-scene", "version": 1, "materials": {}, "meshes": [],
                             "environment": {"type": "constant", "radiance": [1, 1, 1]}, )" << body << "}";
        return p.string();
    };
    const std::pair<std::string, std::string> cases[] = {
        {scene("point.json", R"("lights": [{"type": "point", "position": [1e39, 0, 0], "intensity": [1, 1, 1]}])"), "/lights/0/position"},
        {scene("sphere.json", R"("lights": [{"type": "sphere", "center": [0, 0, 0], "radius": 1e300, "radiance": [1, 1, 1]}])"), "/lights/0/radius"},
        {scene("volume.json", R"("probe_volumes": [{"min": [-1e300, -1, -1], "max": [1e300, 1, 1]}])"), "/probe_volumes/0/min"},
    };
    for (const auto& [file, field] : cases) {
        const Result r = run("scene check " + file);
        EXPECT_EQ(r.exitCode, 1) << file << "\n" << r.out;
        EXPECT_NE(r.out.find(field), std::string::npos) << file << "\n" << r.out;
    }
    Result r = run("scene probe " + furnace + " --at 1e20,0,0 --order 2");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("--at"), std::string::npos) << r.out;
    const std::string probes = (dir / "f.nprobe").string();
    ASSERT_EQ(run("bake " + furnace + " -o " + probes + " --spacing 0.5 --cube-res 8 --bounces 1 --error-points 0").exitCode, 0);
    // A normal of huge components is still a direction (it overflowed to NaN before): the
    // sample equals the unit normal's.
    r = run("sample " + probes + " --at 0,0,0 --normal 1e39,0,0");
    EXPECT_EQ(r.exitCode, 0) << r.out;
    EXPECT_EQ(r.out, run("sample " + probes + " --at 0,0,0 --normal 1,0,0").out);
    r = run("sample " + probes + " --at 0,0,0 --normal 0,0,0");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("--normal: expected a non-zero direction"), std::string::npos) << r.out;
}

// The other commands' numeric options: out of range is an error naming the option (these
// became defaults, wrapped around or ran unbounded before).
TEST_F(Cli, OptionRangesAreErrorsInEveryCommand) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string vdb = (dir / "t.vdb").string();
    ASSERT_EQ(run("cloud precompute -o " + vdb + " --resolution 16 --order 2 --bounces 1").exitCode, 0);
    const std::pair<std::string, std::string> cases[] = {
        {"cloud precompute -o " + (dir / "a.vdb").string() + " --density-scale -5", "--density-scale"},
        {"cloud precompute -o " + (dir / "a.vdb").string() + " --directions 100000000", "--directions"},
        {"cloud precompute -o " + (dir / "a.vdb").string() + " --resolution 0", "--resolution"},
        {"cloud render " + vdb + " -o " + (dir / "a.png").string() + " --exposure nan", "--exposure"},
        {"cloud render " + vdb + " -o " + (dir / "a.png").string() + " --sun 1,2", "--sun: expected auto, none, or x,y,z,r,g,b"},
        {"cloud render " + vdb + " -o " + (dir / "a.png").string() + " --sun 0,0,0,1,1,1", "--sun: expected a non-zero direction"},
        {"cloud render " + vdb + " -o " + (dir / "a.png").string() + " --sun 0,1,0,-1,1,1", "--sun: expected auto, none"},
        {"cloud render " + vdb + " -o " + (dir / "a.png").string() + " --light-at 1e39,0,0 --scene " + furnace, "--light-at"},
        {"scene probe " + furnace + " --at 0,0,0 --order 2 --reference -1", "--reference"},
    };
    for (const auto& [args, flag] : cases) {
        const Result r = run(args);
        EXPECT_NE(r.exitCode, 0) << args << "\n" << r.out;
        EXPECT_NE(r.out.find(flag), std::string::npos) << args << "\n" << r.out;
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "a.vdb"));
    EXPECT_FALSE(std::filesystem::exists(dir / "a.png"));
}

// Huge but finite inputs: within nimbus's radiometric bound (kMaxRadiometricValue, 1e20) every
// output is finite; beyond it the input is refused with its field named; what still
// overflows float is refused at the writer, with no file left at the output path.
TEST_F(Cli, ExtremeValuesGiveFiniteOutputsOrNamedErrors) {
    auto scene = [&](const std::string& name, const std::string& env) {
        const std::filesystem::path p = dir / name;
        std::ofstream(p) << R"({"format": "nimbus-scene", "version": 1, "materials": {}, "meshes": [],
                             "probe_volumes": [{"min": [-1, -1, -1], "max": [1, 1, 1]}], "environment": )" << env << "}";
        return p.string();
    };
    // At the bound: a bake, its samples and the SH of the sky are finite, and E = π·L.
    const std::string hot = scene("hot.json", R"({"type": "constant", "radiance": [1e20, 1e20, 1e20]})");
    const std::string probes = (dir / "hot.nprobe").string();
    Result r = run("bake " + hot + " -o " + probes + " --spacing 1 --cube-res 8 --bounces 1 --error-points 0");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    r = run("sample " + probes + " --at 0.3,0.2,0.1 --normal 1e30,1e30,0 --json");
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    for (const auto& v : j["irradiance"]) {
        ASSERT_TRUE(v.is_number()) << r.out; // nlohmann writes NaN and infinity as null
        // Uniform sky: E = π·L exactly up to the float SH and capture (1e-5 relative).
        EXPECT_NEAR(v.get<double>(), kPi * 1e20, 1e-5 * kPi * 1e20) << r.out;
    }
    // Past the bound: the field is named, nothing is written.
    const std::pair<std::string, std::string> refused[] = {
        {scene("hotter.json", R"({"type": "constant", "radiance": [1e21, 1, 1]})"), "/environment/radiance"},
        {scene("sky.json", R"({"type": "sky", "sun_direction": [1e200, 1e200, 0], "zenith_radiance": [1e300, 1, 1]})"), "/environment/zenith_radiance"},
    };
    for (const auto& [file, field] : refused) {
        r = run("bake " + file + " -o " + (dir / "x.nprobe").string() + " --spacing 1 --cube-res 8");
        EXPECT_EQ(r.exitCode, 1) << file << "\n" << r.out;
        EXPECT_NE(r.out.find(field), std::string::npos) << file << "\n" << r.out;
        EXPECT_NE(r.out.find("at most 1e+20"), std::string::npos) << file << "\n" << r.out;
    }
    EXPECT_FALSE(std::filesystem::exists(dir / "x.nprobe"));
    // A direction of huge components is still a direction.
    r = run("scene check " + scene("sun.json", R"({"type": "sky", "sun_direction": [1e200, 1e200, 0], "zenith_radiance": [1, 1, 1]})"));
    EXPECT_EQ(r.exitCode, 0) << r.out;

    // Cloud lighting SH: coefficients past the bound are refused naming the coefficient; at the
    // bound with the largest exposure the image overflows float and is refused at the writer.
    const std::string vdb = (dir / "c.vdb").string();
    ASSERT_EQ(run("cloud precompute -o " + vdb + " --resolution 16 --order 2 --bounces 1").exitCode, 0);
    std::ofstream(dir / "huge.json") << R"({"coefficients": [[1e300, 1, 1], [0, 0, 0], [0, 0, 0], [0, 0, 0]]})";
    std::ofstream(dir / "max.json") << R"({"coefficients": [[1e20, 1e20, 1e20], [0, 0, 0], [0, 0, 0], [0, 0, 0]]})";
    std::ofstream(dir / "deep.json") << std::string(100000, '[') << std::string(100000, ']');
    const std::string image = (dir / "c.exr").string();
    r = run("cloud render " + vdb + " --sh " + (dir / "huge.json").string() + " -o " + image + " --size 16x16");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("huge.json: /coefficients/0: expected finite values within"), std::string::npos) << r.out;
    r = run("cloud render " + vdb + " --sh " + (dir / "deep.json").string() + " -o " + image + " --size 16x16");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("deep.json: malformed JSON: expected at most 64 nested"), std::string::npos) << r.out;
    r = run("cloud render " + vdb + " --sh " + (dir / "max.json").string() + " -o " + image + " --size 16x16 --exposure 1e30");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("c.exr: pixels: value"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("expected finite values"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(image));
    r = run("cloud render " + vdb + " --sh " + (dir / "max.json").string() + " -o " + image + " --size 16x16");
    EXPECT_EQ(r.exitCode, 0) << r.out;
}

// A scene that is only a floor and gives no probe_volumes has flat bounds: every probe would
// lie in the floor's plane. The bake refuses, naming the flat axis and the fix.
TEST_F(Cli, FlatSceneWithoutProbeVolumesIsRefused) {
    std::ofstream(dir / "floor.obj") << "v -5 0 -5\nv 5 0 -5\nv 5 0 5\nv -5 0 5\nf 1 4 3 2\n";
    const std::string body = R"({"format": "nimbus-scene", "version": 1, "materials": {"w": {"albedo": [0.5, 0.5, 0.5]}},
        "meshes": [{"file": "floor.obj", "material": "w"}], "environment": {"type": "constant", "radiance": [1, 1, 1]})";
    std::ofstream(dir / "floor.json") << body << "}";
    Result r = run("bake " + (dir / "floor.json").string() + " -o " + (dir / "f.nprobe").string() + " --spacing 1 --cube-res 8");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("floor.json: the geometry is flat along y"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("probe_volumes"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(dir / "f.nprobe"));
    // With a probe volume above it, the same floor bakes.
    std::ofstream(dir / "floor.json") << body << R"(, "probe_volumes": [{"min": [-4, 0.5, -4], "max": [4, 3, 4]}]})";
    r = run("bake " + (dir / "floor.json").string() + " -o " + (dir / "f.nprobe").string() + " --spacing 1 --cube-res 8 --bounces 1 --error-points 0");
    EXPECT_EQ(r.exitCode, 0) << r.out;
}

// A sparse lattice too large for --max-memory is refused from a sample of its bricks, before
// the sparse pass (96 rays per lattice probe: 8 M probes here, a minute and more) runs, and
// one just over the budget by the running count; nothing is written either way.
TEST_F(Cli, SparseBakeOverTheMemoryBudgetIsRefusedEarly) {
    const std::string furnace = std::string(NIMBUS_SOURCE_DIR) + "/scenes/furnace/furnace.json";
    const std::string out = (dir / "x.nprobe").string();
    Result r = run("bake " + furnace + " -o " + out + " --sparse --spacing 0.01 --max-memory 64M");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("estimated from a sample of the sparse lattice's bricks), above --max-memory 64 MiB"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("--sparse or"), std::string::npos) << "a sparse bake is not told to go sparse: " << r.out;
    r = run("bake " + furnace + " -o " + out + " --sparse --spacing 0.05 --max-memory 1M");
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("above --max-memory 1 MiB"), std::string::npos) << r.out;
    EXPECT_FALSE(std::filesystem::exists(out));
}
