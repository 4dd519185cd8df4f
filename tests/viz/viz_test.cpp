// `nimbus viz` renderings, looked at: each mode of a small synthetic probe field is rendered
// offscreen (under Xvfb) and compared with a reference PNG in tests/viz/reference by RMSE;
// invalid probes must show in their marker colour, and a field without invalid probes must
// show none. Set NIMBUS_UPDATE_VIZ_REFERENCE=1 to rewrite the references (then look at them).
#include "test_data.h"

#include <nimbus/core/error.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/sh/basis.h>
#include <nimbus/viz/probe_viz.h>

#include <gtest/gtest.h>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

using namespace nimbus;

namespace {

struct Pixels {
    int width = 0, height = 0;
    std::vector<unsigned char> rgb;
};

Pixels readPng(const std::filesystem::path& file) {
    vtkNew<vtkPNGReader> reader;
    reader->SetFileName(file.string().c_str());
    reader->Update();
    vtkImageData* img = reader->GetOutput();
    int dims[3];
    img->GetDimensions(dims);
    Pixels p;
    p.width = dims[0];
    p.height = dims[1];
    const int comps = img->GetNumberOfScalarComponents();
    for (int y = 0; y < p.height; ++y)
        for (int x = 0; x < p.width; ++x)
            for (int c = 0; c < 3; ++c) p.rgb.push_back(static_cast<unsigned char*>(img->GetScalarPointer(x, y, 0))[std::min(c, comps - 1)]);
    return p;
}

// A 4 × 3 × 3 lattice under a sky brighter towards +X and +Y, with one invalid probe, one
// filled by dilation and one relocated, and gradients.
lattice::ProbeField makeField(bool withInvalid) {
    lattice::ProbeField f;
    f.order = 3;
    f.layout.origin = glm::dvec3(0.0);
    f.layout.spacing = 1.0;
    f.layout.dims = {4, 3, 3};
    f.hasGradients = true;
    f.allocate({glm::ivec3(0)});
    const double y00 = sh::evalBasis(0, 0, glm::dvec3(0, 0, 1));
    for (std::size_t i = 0; i < f.probeCapacity(); ++i) {
        if (!f.inLattice(i)) continue;
        const glm::ivec3 c = f.probeCoord(i);
        float* s = f.shOf(i);
        const float base = float((0.4 + 0.2 * c.x + 0.1 * c.y) / y00);
        s[0] = base;
        s[1] = 0.3f * base; // + 0.5 g
        s[2] = 0.2f * base;
        // With the Condon–Shortley phase Y_1,−1 ∝ −y and Y_1,1 ∝ −x: brighter from above
        // (green) and towards +X (red).
        s[3 * 1 + 1] = -0.6f * base;
        s[3 * 3 + 0] = -0.5f * base;
        float* g = f.gradientOf(i);
        g[0] = float(0.2 / y00); // d/dx of r
        g[3 + 1] = float(0.1 / y00); // d/dy of g
        g[6 + 0] = float(0.2 / y00);
        f.flags[i] = lattice::kProbeValid;
    }
    if (withInvalid) {
        f.flags[std::size_t(f.probeIndex({1, 1, 1}))] = 0;
        f.flags[std::size_t(f.probeIndex({2, 2, 2}))] = lattice::kProbeFilled;
    }
    const std::size_t r = std::size_t(f.probeIndex({3, 0, 0}));
    f.flags[r] = lattice::kProbeValid | lattice::kProbeRelocated;
    f.offsets[3 * r] = 0.35f;
    f.offsets[3 * r + 1] = 0.2f;
    return f;
}

int markerPixels(const Pixels& p) {
    int n = 0;
    for (std::size_t k = 0; k + 2 < p.rgb.size(); k += 3)
        if (p.rgb[k] == viz::kInvalidMarker[0] && p.rgb[k + 1] == viz::kInvalidMarker[1] && p.rgb[k + 2] == viz::kInvalidMarker[2]) ++n;
    return n;
}

double rmse(const Pixels& a, const Pixels& b) {
    double s = 0.0;
    for (std::size_t k = 0; k < a.rgb.size(); ++k) s += (double(a.rgb[k]) - double(b.rgb[k])) * (double(a.rgb[k]) - double(b.rgb[k]));
    return std::sqrt(s / double(a.rgb.size()));
}

double spread(const Pixels& p) {
    double m = 0.0, m2 = 0.0;
    for (unsigned char v : p.rgb) {
        m += v;
        m2 += double(v) * v;
    }
    m /= double(p.rgb.size());
    return std::sqrt(std::max(0.0, m2 / double(p.rgb.size()) - m * m));
}

} // namespace

// kRmse, in 8-bit sRGB levels: the same Mesa llvmpipe renders the same pixels; the bound
// leaves room for a different rasteriser or font hinting moving edges by a pixel (a probe
// sphere drawn in another colour, or missing, costs more than 10).
TEST(Viz, ModesMatchTheirReferenceImages) {
    constexpr double kRmse = 4.0;
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no X display (ctest runs this under xvfb-run)";
    const auto dir = test::scratchDir("viz");
    const std::filesystem::path refDir = std::filesystem::path(NIMBUS_SOURCE_DIR) / "tests/viz/reference";
    const lattice::ProbeField f = makeField(true);
    const bool update = std::getenv("NIMBUS_UPDATE_VIZ_REFERENCE") != nullptr;
    const std::pair<viz::Mode, const char*> modes[] = {
        {viz::Mode::Spheres, "spheres"}, {viz::Mode::Slice, "slice"}, {viz::Mode::Gradients, "gradients"}, {viz::Mode::Validity, "validity"}};
    for (const auto& [mode, name] : modes) {
        viz::VizOptions o;
        o.mode = mode;
        o.width = 320;
        o.height = 240;
        const std::filesystem::path out = dir / (std::string(name) + ".png");
        const viz::VizReport rep = viz::renderProbeField(f, o, out);
        EXPECT_EQ(rep.probes, 36);
        EXPECT_EQ(rep.invalid, 2);
        EXPECT_EQ(rep.relocated, 1);
        EXPECT_EQ(rep.filled, 1);
        const Pixels got = readPng(out);
        ASSERT_EQ(got.width, 320);
        ASSERT_EQ(got.height, 240);
        EXPECT_GT(spread(got), 10.0) << name << ": blank image";
        if (update) std::filesystem::copy_file(out, refDir / out.filename(), std::filesystem::copy_options::overwrite_existing);
        const std::filesystem::path ref = refDir / out.filename();
        ASSERT_TRUE(std::filesystem::exists(ref)) << ref;
        const Pixels want = readPng(ref);
        ASSERT_EQ(want.rgb.size(), got.rgb.size());
        const double e = rmse(got, want);
        std::printf("%s: RMSE %.2f levels against %s\n", name, e, ref.string().c_str());
        EXPECT_LT(e, kRmse) << name;
    }
    std::filesystem::remove_all(dir);
}

// The invalid probe shows in the marker colour where it is drawn as a probe (spheres,
// validity, gradients): the field with invalid probes has at least kSphere more marker pixels
// than the same field without, and apart from the validity legend's swatch the field without
// has none.
TEST(Viz, InvalidProbesInTheirMarkerColour) {
    constexpr int kSphere = 40; // one probe sphere is ~10 px across at 320 x 240, partly hidden
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no X display (ctest runs this under xvfb-run)";
    const auto dir = test::scratchDir("viz_marker");
    for (viz::Mode mode : {viz::Mode::Spheres, viz::Mode::Validity, viz::Mode::Gradients}) {
        int count[2];
        for (const bool withInvalid : {true, false}) {
            viz::VizOptions o;
            o.mode = mode;
            o.width = 320;
            o.height = 240;
            viz::renderProbeField(makeField(withInvalid), o, dir / "m.png");
            count[withInvalid ? 0 : 1] = markerPixels(readPng(dir / "m.png"));
        }
        EXPECT_GT(count[0] - count[1], kSphere) << int(mode);
        if (mode != viz::Mode::Validity) {
            EXPECT_EQ(count[1], 0) << int(mode);
        }
    }
    std::filesystem::remove_all(dir);
}

// Levels mode: a field with a finer level over part of it shows that level's colour where it
// refined (at least kSphere pixels of it), and a field without levels none.
TEST(Viz, LevelsShowWhereTheBakeRefined) {
    constexpr int kSphere = 40;
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no X display (ctest runs this under xvfb-run)";
    const auto dir = test::scratchDir("viz_levels");
    auto levelPixels = [](const Pixels& p) {
        int n = 0;
        for (std::size_t k = 0; k + 2 < p.rgb.size(); k += 3)
            if (p.rgb[k] == viz::kLevelColours[1][0] && p.rgb[k + 1] == viz::kLevelColours[1][1] && p.rgb[k + 2] == viz::kLevelColours[1][2]) ++n;
        return n;
    };
    int count[2];
    for (const bool withLevel : {true, false}) {
        lattice::ProbeField f = makeField(false);
        if (withLevel) {
            lattice::ProbeField l;
            l.order = f.order;
            l.layout = f.levelLayout(1);
            const glm::ivec3 bd = l.layout.brickDims();
            std::vector<glm::ivec3> bricks;
            for (int z = 0; z < bd.z; ++z)
                for (int y = 0; y < bd.y; ++y)
                    for (int x = 0; x < bd.x; ++x) bricks.emplace_back(x, y, z);
            l.allocate(bricks);
            for (std::size_t i = 0; i < l.probeCapacity(); ++i) {
                const glm::ivec3 q = l.probeCoord(i);
                if (!l.inLattice(i) || q.x > 2) continue; // the level refines the cells of x < 1 m
                l.flags[i] = lattice::kProbeValid;
                if (q.x < 2 && q.y < l.layout.dims.y - 1 && q.z < l.layout.dims.z - 1) l.flags[i] |= lattice::kProbeRefined;
            }
            f.levels.push_back(std::move(l));
        }
        viz::VizOptions o;
        o.mode = viz::Mode::Levels;
        o.width = 320;
        o.height = 240;
        viz::renderProbeField(f, o, dir / "l.png");
        count[withLevel ? 0 : 1] = levelPixels(readPng(dir / "l.png"));
    }
    EXPECT_GT(count[0], kSphere);
    EXPECT_EQ(count[1], 0);
    std::filesystem::remove_all(dir);
}

// Mode::Error colours each point by its error on the ramp (0 at its dark-blue foot, the top of
// the colour bar and beyond in its near-white head) and slice cells with no measurement in the
// NaN grey: a field of zero errors shows no head colour, one point at 500% shows a sphere of it.
TEST(Viz, ErrorColoursPointsAndSliceByTheirError) {
    constexpr int kSphere = 40;
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no X display (ctest runs this under xvfb-run)";
    const auto dir = test::scratchDir("viz_error");
    const lattice::ProbeField f = makeField(false);
    auto count = [](const Pixels& p, std::array<int, 3> c, int tol) {
        int n = 0;
        for (std::size_t k = 0; k + 2 < p.rgb.size(); k += 3)
            if (std::abs(p.rgb[k] - c[0]) <= tol && std::abs(p.rgb[k + 1] - c[1]) <= tol && std::abs(p.rgb[k + 2] - c[2]) <= tol) ++n;
        return n;
    };
    const std::array<int, 3> head{255, 255, 242}, nanGrey{64, 64, 69};
    int heads[2], greys[2];
    for (const bool bad : {false, true}) {
        viz::VizOptions o;
        o.mode = viz::Mode::Error;
        o.width = 320;
        o.height = 240;
        o.camera = viz::Camera{{1.0, 1.0, 6.0}, {1.0, 1.0, 1.0}, 35.0};
        for (int k = 0; k < 8; ++k) o.errorPoints.push_back({{0.25 * k, 1.0, 1.0}, 0.0});
        if (bad) o.errorPoints[3].error = 5.0;
        o.errorSlice.nu = 4;
        o.errorSlice.nv = 4;
        o.errorSlice.origin = {0.0, 0.0, 0.5};
        o.errorSlice.du = {0.5, 0.0, 0.0};
        o.errorSlice.dv = {0.0, 0.5, 0.0};
        o.errorSlice.error.assign(16, 0.0);
        if (bad) o.errorSlice.error[5] = std::nan("");
        const viz::VizReport rep = viz::renderProbeField(f, o, dir / "e.png");
        EXPECT_EQ(rep.maxIrradiance, bad ? 500.0 : 10.0) << "the bar's top: the points' p95 (of 8: the worst) rounded up to 10%, at least 10%";
        const Pixels px = readPng(dir / "e.png");
        heads[bad] = count(px, head, 2);
        greys[bad] = count(px, nanGrey, 2);
    }
    EXPECT_LT(heads[0], kSphere / 4) << "no point is bad";
    EXPECT_GT(heads[1], kSphere) << "the 500% point in the ramp's head colour";
    EXPECT_GT(greys[1], greys[0] + 100) << "the unmeasured slice cell in the NaN grey";
    std::filesystem::remove_all(dir);
}

TEST(Viz, RefusesBadRequests) {
    lattice::ProbeField f = makeField(true);
    f.hasGradients = false;
    viz::VizOptions o;
    o.mode = viz::Mode::Gradients;
    try {
        viz::renderProbeField(f, o, "never.png");
        ADD_FAILURE() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("without gradients"), std::string::npos) << e.what();
    }
    o.mode = viz::Mode::Error; // no points
    EXPECT_THROW(viz::renderProbeField(f, o, "never.png"), InvalidArgument);
    o.errorPoints.push_back({glm::dvec3(0.0), 0.1});
    o.errorSlice.nu = 2; // 2 × 2 cells and no values
    o.errorSlice.nv = 2;
    EXPECT_THROW(viz::renderProbeField(f, o, "never.png"), InvalidArgument);
    o.mode = viz::Mode::Slice;
    o.sliceAt = 99.0;
    f.hasGradients = true;
    if (std::getenv("DISPLAY")) {
        EXPECT_THROW(viz::renderProbeField(f, o, "never.png"), InvalidArgument);
    }
    o.sliceAt.reset();
    o.width = 4;
    EXPECT_THROW(viz::renderProbeField(f, o, "never.png"), InvalidArgument);
    EXPECT_FALSE(std::filesystem::exists("never.png"));
}
