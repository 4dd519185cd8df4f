// Finer levels (nimbus/bake/refine.h): continuity across level boundaries, the runtime against
// the bake's sampler, the file, determinism, what refinement buys, and bad options.
#include "bake_fixture.h"

#include <nimbus/bake/error_estimate.h>
#include <nimbus/core/error.h>
#include <nimbus/runtime/probe_volume.h>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

using namespace nimbus;

namespace {

// two_rooms at a coarse spacing with two finer levels and 6×8² captures: small enough for the
// sanitizer build, coarse enough that refinement has cells to refine (doorway, lamp, walls).
bake::BakeOptions levelOptions() {
    bake::BakeOptions o = test::bakeOptions(0.9, 8, 8);
    o.levels = 2;
    o.targetError = 0.1;
    return o;
}

const test::TracedScene& levelScene() {
    static const test::TracedScene traced("two_rooms");
    return traced;
}

const lattice::ProbeField& levelField() {
    static const lattice::ProbeField field = test::bakeField(levelScene().tracer, levelOptions());
    return field;
}

// `f` without its levels finer than k − 1: the coarser field level k's boundary probes were set from.
lattice::ProbeField coarserThan(const lattice::ProbeField& f, std::size_t k) {
    lattice::ProbeField c = f;
    c.levels.resize(k - 1);
    return c;
}

// True if the coarser probes around `pos` all see it (Note [Boundary probes]: its value is then
// the coarser field's trilinear interpolation).
bool seesAllCoarser(const lattice::ProbeField& coarser, const glm::dvec3& pos) {
    const bake::SampleCorners all = bake::sampleCorners(coarser, pos, glm::dvec3(0.0), bake::SampleOptions{false, false});
    const bake::SampleCorners seen = bake::seenCorners(levelScene().tracer, coarser, pos);
    for (int c = 0; c < all.count; ++c)
        if (seen.weight[c] != all.weight[c]) return false;
    return true;
}

double luminance(const glm::dvec3& e) { return (e.x + e.y + e.z) / 3.0; }

} // namespace

TEST(Levels, TheBakeRefinesWhereTheErrorIsHigh) {
    const lattice::ProbeField& f = levelField();
    ASSERT_GE(f.levels.size(), 1u) << "two_rooms at 0.9 m has cells above 10% error (the doorway, the lamp)";
    for (std::size_t k = 1; k <= f.levels.size(); ++k) {
        const lattice::ProbeField& l = f.level(k);
        EXPECT_DOUBLE_EQ(l.layout.spacing, f.layout.spacing / double(1 << k));
        EXPECT_EQ(l.layout.dims, f.levelLayout(int(k)).dims);
        EXPECT_FALSE(l.hasGradients);
        std::size_t refined = 0;
        for (std::size_t i = 0; i < l.probeCapacity(); ++i) refined += (l.flags[i] & lattice::kProbeRefined) ? 1 : 0;
        EXPECT_GT(refined, 0u);
    }
}

// The rooms' walls, floor and ceiling stand on the faces of the bake domain, half a spacing
// beyond level 0's outer probes (Note [Levels to the domain's faces]): the finer levels reach
// there, their outer probes on those faces, and the bake refines half cells by measured error
// as it does level 0's own cells. A point 5 cm from a wall in a refined half cell samples its
// level, not level 0 clamped to the outer probes.
TEST(Levels, TheHalfCellsBeyondTheOuterProbesAreRefined) {
    const lattice::ProbeField& f = levelField();
    ASSERT_TRUE(f.levelsSpanCells);
    ASSERT_GE(f.levels.size(), 1u);
    const lattice::ProbeField& l = f.level(1);
    EXPECT_EQ(l.layout.origin, f.layout.origin - 0.5 * f.layout.spacing);
    std::size_t half = 0, sampled = 0;
    for (std::size_t i = 0; i < l.probeCapacity(); ++i) {
        if (!(l.flags[i] & lattice::kProbeRefined) || !l.inLattice(i)) continue;
        const glm::ivec3 c = l.probeCoord(i);
        for (int a = 0; a < 3; ++a) {
            if (c[a] != 0 && c[a] != l.layout.dims[a] - 2) continue;
            ++half;
            // 5 cm inside the domain face of this half cell, at the middle of its other axes.
            glm::dvec3 p = l.layout.position(c) + 0.5 * l.layout.spacing;
            p[a] = c[a] == 0 ? l.layout.origin[a] + 0.05 : l.layout.position(l.layout.dims - 1)[a] - 0.05;
            if (f.levelAt(p) >= 1) ++sampled;
            break;
        }
    }
    EXPECT_GT(half, 0u) << "two_rooms at 0.9 m refines cells next to its walls";
    EXPECT_EQ(sampled, half) << "every refined half cell is sampled from a finer level";
}

// No seams: across every face between a refined cell and an unrefined neighbour, the
// trilinear field jumps no more than it changes over the same distance inside a cell — on
// every face whose probes see all the coarser probes around them. Where a wall hides some
// (Note [Boundary probes]), the boundary probes hold the side they are on, and the field
// steps at the wall, where the coarser trilinear field leaked.
TEST(Levels, TheFieldIsContinuousAcrossEveryLevelBoundary) {
    const lattice::ProbeField& f = levelField();
    std::size_t walled = 0;
    const bake::SampleOptions trilinear{false, false, bake::Layer::Total};
    // The two points of a pair are 2δ apart; inside a cell the field changes by about
    // 2δ·|∇E|, so a seam (a jump of the order of the error refinement removes, ≥ 1%) stands
    // far above. kSeamFactor allows for the boundary pair crossing a steeper cell than the
    // interior pairs it is compared with; kSeamFloor is float rounding of the stored SH.
    constexpr double kSeamFactor = 4.0, kSeamFloor = 1e-5;
    std::size_t faces = 0;
    for (std::size_t k = 1; k <= f.levels.size(); ++k) {
        const lattice::ProbeField& l = f.level(k);
        const double h = l.layout.spacing, delta = 1e-3 * h;
        for (std::size_t i = 0; i < l.probeCapacity(); ++i) {
            if (!(l.flags[i] & lattice::kProbeRefined)) continue;
            const glm::ivec3 cell = l.probeCoord(i);
            for (int axis = 0; axis < 3; ++axis)
                for (int side = 0; side < 2; ++side) {
                    glm::ivec3 next = cell;
                    next[axis] += side ? 1 : -1;
                    if (next[axis] < 0 || next[axis] + 1 >= l.layout.dims[axis]) continue;
                    const std::int64_t j = l.probeIndex(next);
                    if (j >= 0 && (l.flags[std::size_t(j)] & lattice::kProbeRefined)) continue;
                    const lattice::ProbeField coarser = coarserThan(f, k);
                    bool open = true;
                    for (int e = 0; e < 4 && open; ++e) { // the face's four probes
                        glm::ivec3 q = cell;
                        q[axis] += side;
                        q[(axis + 1) % 3] += e & 1;
                        q[(axis + 2) % 3] += e >> 1;
                        open = seesAllCoarser(coarser, l.layout.position(q));
                    }
                    if (!open) {
                        ++walled;
                        continue;
                    }
                    // The centre of the shared face, and a point a quarter across it.
                    for (const double u : {0.5, 0.25}) {
                        glm::dvec3 p = l.layout.position(cell) + glm::dvec3(u * h, 0.5 * h, (1 - u) * h);
                        p[axis] = l.layout.position(cell)[axis] + (side ? h : 0.0);
                        glm::dvec3 dn(0.0);
                        dn[axis] = delta;
                        const glm::dvec3 normal = glm::normalize(glm::dvec3(0.3, 1.0, 0.2));
                        const double across = luminance(glm::abs(bake::sampleIrradiance(f, p + dn, normal, trilinear) -
                                                                 bake::sampleIrradiance(f, p - dn, normal, trilinear)));
                        // The same distance inside the refined cell and inside its neighbour.
                        const glm::dvec3 in = p - (side ? 1.0 : -1.0) * 0.5 * h * glm::dvec3(axis == 0, axis == 1, axis == 2);
                        const glm::dvec3 out = p + (side ? 1.0 : -1.0) * 0.5 * h * glm::dvec3(axis == 0, axis == 1, axis == 2);
                        double inside = 0.0;
                        for (const glm::dvec3& q : {in, out})
                            inside = std::max(inside, luminance(glm::abs(bake::sampleIrradiance(f, q + dn, normal, trilinear) -
                                                                         bake::sampleIrradiance(f, q - dn, normal, trilinear))));
                        const double scale = luminance(bake::sampleIrradiance(f, p, normal, trilinear));
                        EXPECT_LE(across, kSeamFactor * inside + kSeamFloor * std::max(scale, 1.0))
                            << "levels " << f.levelAt(p + dn) << "/" << f.levelAt(p - dn) << " E " << luminance(bake::sampleIrradiance(f, p + dn, normal, trilinear)) << " vs " << luminance(bake::sampleIrradiance(f, p - dn, normal, trilinear)) << " level " << k << " cell " << cell.x << "," << cell.y << "," << cell.z << " axis " << axis << " side " << side;
                        ++faces;
                    }
                }
        }
    }
    std::printf("[ measure  ] %zu boundary face samples continuous, %zu faces behind walls skipped\n", faces, walled);
    EXPECT_GT(faces, 2 * walled) << "most boundary faces are in the open (each face gives two samples)";
}

TEST(Levels, RuntimeAgreesWithTheBakesSampler) {
    const lattice::ProbeField& f = levelField();
    const runtime::ProbeVolume volume(f);
    const lattice::LatticeLayout& L = f.layout;
    // Points on a jittered grid through the lattice's cells (to the half cells beyond the outer
    // probes, which the finer levels reach): in every level, and across boundaries.
    std::vector<float> px, py, pz, nx, ny, nz;
    for (int z = 0; z < 12; ++z)
        for (int y = 0; y < 6; ++y)
            for (int x = 0; x < 16; ++x) {
                const glm::dvec3 t((x + 0.37) / 16.0, (y + 0.61) / 6.0, (z + 0.23) / 12.0);
                const glm::dvec3 p = L.origin - 0.5 * L.spacing + t * (L.spacing * glm::dvec3(L.dims));
                const glm::dvec3 n = glm::normalize(glm::dvec3(std::sin(x + 0.5 * z), 0.7 + std::cos(y * 1.3), std::cos(3.0 * x - z)));
                px.push_back(float(p.x)), py.push_back(float(p.y)), pz.push_back(float(p.z));
                nx.push_back(float(n.x)), ny.push_back(float(n.y)), nz.push_back(float(n.z));
            }
    std::size_t fine = 0;
    for (std::size_t i = 0; i < px.size(); ++i) fine += f.levelAt(glm::vec3(px[i], py[i], pz[i])) > 0 ? 1 : 0;
    ASSERT_GT(fine, px.size() / 10) << "enough points fall in finer levels";
    // Then coherent tiles, as a screen raster gives: 256 points (one batch chunk) in a box
    // a fifth of a cell wide around each cell corner and centre of a coarse walk, so that some
    // chunks lie in one cell (the batch's whole-chunk page-table path), some straddle level
    // boundaries, and one holds a NaN point (its neighbours' levels must not change).
    const std::size_t jittered = px.size();
    for (std::size_t i = 0; px.size() % 256 != 0; ++i) { // the tiles start a chunk: repeat jittered points up to one
        px.push_back(px[i]), py.push_back(py[i]), pz.push_back(pz[i]);
        nx.push_back(nx[i]), ny.push_back(ny[i]), nz.push_back(nz[i]);
    }
    const std::size_t tiles = px.size();
    for (int t = 0; t < 40; ++t) {
        const glm::dvec3 u((t % 5 + 0.5 * (t / 20)) / 5.0, ((t / 5) % 2 + 0.5) / 2.0, ((t / 10) % 2 + 0.25 + 0.5 * (t / 20)) / 2.0);
        const glm::dvec3 c = L.origin + u * (L.spacing * glm::dvec3(L.dims - 1));
        for (int k = 0; k < 256; ++k) {
            // Steps of irrational fractions of the spacing: no point on a distance-bin edge,
            // where the leak weights' bin (float at runtime, double in the bake) is a tie.
            const glm::dvec3 p = c + 0.2 * L.spacing * (glm::dvec3(k % 16, (k / 16) % 4, k / 64) * glm::dvec3(1.0 / 15.0, 1.0 / 3.0, 1.0 / 3.0) * 0.9813 +
                                                        glm::dvec3(std::sqrt(2.0), std::sqrt(3.0), std::sqrt(5.0)) * 0.01 - 0.5);
            px.push_back(float(p.x)), py.push_back(float(p.y)), pz.push_back(float(p.z));
            nx.push_back(0.0f), ny.push_back(1.0f), nz.push_back(0.0f);
        }
    }
    std::size_t oneLevel = 0, severalLevels = 0;
    for (std::size_t t = tiles; t < px.size(); t += 256) {
        std::set<std::size_t> levels;
        for (std::size_t i = t; i < t + 256; ++i) levels.insert(f.levelAt(glm::vec3(px[i], py[i], pz[i])));
        ++(levels.size() == 1 ? oneLevel : severalLevels);
    }
    ASSERT_GT(oneLevel, 0u) << "some tiles lie in one level";
    ASSERT_GT(severalLevels, 0u) << "some tiles straddle a level boundary";
    const std::size_t nanPoint = tiles + 7 * 256 + 100;
    px[nanPoint] = std::nanf("");
    std::vector<float> r(px.size()), g(px.size()), b(px.size());
    for (const bool leak : {false, true}) {
        runtime::SampleOptions ro;
        ro.leakAware = leak;
        volume.irradianceBatch(px, py, pz, nx, ny, nz, r, g, b, ro);
        double scale = 0.0;
        for (std::size_t i = 0; i < jittered; ++i) scale += double(r[i] + g[i] + b[i]) / 3.0 / double(jittered);
        for (std::size_t i = 0; i < px.size(); ++i) {
            if (i == nanPoint) continue;
            const glm::vec3 p(px[i], py[i], pz[i]), n(nx[i], ny[i], nz[i]);
            const glm::vec3 one = volume.irradiance(p, n, ro);
            EXPECT_EQ(one, glm::vec3(r[i], g[i], b[i])) << "a point's result does not depend on its batch";
            const glm::dvec3 ref = bake::sampleIrradiance(f, glm::dvec3(p), glm::dvec3(n), bake::SampleOptions{true, leak, bake::Layer::Total});
            // Float against double over the same corners: kFloatAgreement of the scene's mean
            // irradiance (SH sums of 9 coefficients × 8 corners in float).
            constexpr double kFloatAgreement = 2e-4;
            EXPECT_NEAR(double(r[i]), ref.x, kFloatAgreement * scale) << i;
            EXPECT_NEAR(double(g[i]), ref.y, kFloatAgreement * scale) << i;
            EXPECT_NEAR(double(b[i]), ref.z, kFloatAgreement * scale) << i;
            const glm::vec3 scalar = volume.irradianceScalar(p, n, ro);
            EXPECT_NEAR(double(scalar.x), ref.x, kFloatAgreement * scale) << i;
        }
    }
    // Fog with a volumetric shadow on the same points (the normals as view directions): the
    // batch kernel, whose level-sorted chunks must carry each point's transmittance with it,
    // against the scalar inScattering, point by point; kFogRounding = 1e-4 of |S| (float sums,
    // as Runtime.FogBatchMatchesTheScalarPath).
    constexpr double kFogRounding = 1e-4;
    ASSERT_FALSE(volume.runtimeLights().empty()) << "the two rooms' ceiling light is a runtime light";
    const std::size_t lights = volume.runtimeLights().size();
    std::vector<float> transmittance(lights * px.size());
    for (std::size_t i = 0; i < transmittance.size(); ++i) transmittance[i] = float(0.5 + 0.5 * std::sin(0.37 * double(i)));
    volume.inScatteringBatch(px, py, pz, nx, ny, nz, 0.6f, r, g, b, transmittance);
    std::size_t lit = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
        if (i == nanPoint) continue;
        std::vector<float> t(lights);
        for (std::size_t l = 0; l < lights; ++l) t[l] = transmittance[l * px.size() + i];
        const glm::vec3 one = volume.inScattering({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}, 0.6f, t);
        const glm::vec3 clear = volume.inScattering({px[i], py[i], pz[i]}, {nx[i], ny[i], nz[i]}, 0.6f);
        lit += glm::length(clear - one) > 1e-3f * glm::length(clear) ? 1 : 0;
        const double tol = kFogRounding * std::max(1.0, double(glm::length(one)));
        EXPECT_NEAR(double(r[i]), double(one.x), tol) << i;
        EXPECT_NEAR(double(b[i]), double(one.z), tol) << i;
    }
    EXPECT_GT(lit, px.size() / 4) << "the shadow must dim the light at many points, or this checks nothing";
}

TEST(Levels, FileRoundTripsAndIsValidated) {
    const lattice::ProbeField& f = levelField();
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "levels.nprobe");
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);
    ASSERT_EQ(back.levels.size(), f.levels.size());
    EXPECT_EQ(back.levels.back().sh, f.levels.back().sh);
    EXPECT_EQ(back.levels.back().flags, f.levels.back().flags);
    // A refined flag on level 0 is not a file nimbus writes.
    lattice::ProbeField bad = f;
    bad.flags[0] |= lattice::kProbeRefined;
    try {
        (void)lattice::parseProbeFile(lattice::serializeProbeFile(bad), "bad.nprobe");
        FAIL() << "a refined flag on level 0 was accepted";
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find("bad.nprobe: flags: probe 0: unknown bits"), std::string::npos) << e.what();
    }
    // A NaN in a finer level is named with its level.
    bad = f;
    bad.levels[0].sh[0] = std::numeric_limits<float>::quiet_NaN();
    try {
        (void)lattice::parseProbeFile(lattice::serializeProbeFile(bad), "bad.nprobe");
        FAIL() << "a NaN in level 1 was accepted";
    } catch (const FileError& e) {
        EXPECT_NE(std::string(e.what()).find("level 1: sh coefficients: value 0: expected a finite number"), std::string::npos) << e.what();
    }
    // Truncated inside the level sections.
    std::vector<std::uint8_t> cut(bytes.begin(), bytes.end() - 100);
    EXPECT_THROW((void)lattice::parseProbeFile(cut, "cut.nprobe"), FileError);
}

TEST(Levels, OutputDoesNotDependOnTheThreadCount) {
    const test::TracedScene traced("two_rooms");
    std::vector<std::uint8_t> bytes[2];
    for (int t = 0; t < 2; ++t) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(t + 1));
        bake::BakeOptions o = levelOptions();
        o.levels = 1;
        o.cubeRes = 8;
        o.bounces = 2;
        bytes[t] = lattice::serializeProbeFile(test::bakeField(traced.tracer, o));
    }
    EXPECT_EQ(bytes[0], bytes[1]);
}

// What refinement is for: where the coarse lattice interpolates across a change it cannot
// resolve — the doorway between the lit and the dark room — the bake's own error estimate
// falls, and overall it does not rise. (Under the area light the capture's aliasing of the
// light, not the interpolation, dominates: refinement cannot remove it.) kDoorwayGain: at
// a 10% target two levels must remove at least a third of the doorway's error (measured:
// 0.167 → 0.019 since the near-field gather and per-probe convergence; about half before).
TEST(Levels, RefinementReducesTheMeasuredError) {
    constexpr double kDoorwayGain = 2.0 / 3.0;
    const test::TracedScene traced("two_rooms");
    bake::BakeOptions o = levelOptions();
    o.levels = 0;
    const lattice::ProbeField coarse = test::bakeField(traced.tracer, o);
    const bake::ErrorPoints pts = bake::makeErrorPoints(traced.tracer, coarse, 48, 1024, 7);
    const bake::SampleOptions runtimeDefault{false, true, bake::Layer::Total};
    const bake::ErrorEstimate before = bake::estimateError(coarse, pts, runtimeDefault);
    const bake::ErrorEstimate after = bake::estimateError(levelField(), pts, runtimeDefault);
    EXPECT_LE(after.mean, before.mean) << "coarse " << before.mean << ", with levels " << after.mean;
    auto group = [](const bake::ErrorEstimate& e, bake::ErrorGroup g) {
        for (const bake::GroupError& x : e.groups)
            if (x.group == g) return x.mean;
        return -1.0;
    };
    const double doorBefore = group(before, bake::ErrorGroup::Doorway), doorAfter = group(after, bake::ErrorGroup::Doorway);
    ASSERT_GT(doorBefore, 0.0) << "two_rooms has a doorway group";
    std::printf("[ measure  ] doorway error: coarse %.3f, with levels %.3f (ratio %.2f); all %.3f -> %.3f\n", doorBefore, doorAfter, doorAfter / doorBefore,
                before.mean, after.mean);
    EXPECT_LT(doorAfter, kDoorwayGain * doorBefore) << "doorway: coarse " << doorBefore << ", with levels " << doorAfter;
}

TEST(Levels, BadOptionsAreNamed) {
    const test::TracedScene traced("two_rooms");
    bake::BakeOptions o = levelOptions();
    o.levels = 4;
    try {
        (void)test::bakeField(traced.tracer, o);
        FAIL();
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("BakeOptions::levels: expected 0 to 3"), std::string::npos) << e.what();
    }
    o = levelOptions();
    o.targetError = std::numeric_limits<double>::quiet_NaN();
    try {
        (void)test::bakeField(traced.tracer, o);
        FAIL();
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("BakeOptions::targetError"), std::string::npos) << e.what();
    }
    // A budget below the coarse lattice refines nothing, and says so.
    o = levelOptions();
    o.maxProbes = 1;
    bake::BakeReport report;
    const lattice::ProbeField f = bake::bake(traced.tracer, o, report);
    EXPECT_TRUE(f.levels.empty());
    ASSERT_FALSE(report.levels.empty());
    EXPECT_TRUE(report.levels[0].budgetReached);
    EXPECT_GT(report.levels[0].worstUnrefinedError, 0.1);
}

// The quality presets are targets: levels without a target error refine to the quality's
// (draft 25%, default 10%, high 5%); a target given wins. With nothing given the quality's
// spacing is refined by kQualityLevels to its target; a spacing given without levels or a
// target is a uniform lattice of that spacing.
TEST(Levels, TheQualityIsTheTargetOfLevels) {
    scene::Bounds domain;
    domain.extend(glm::dvec3(0.0));
    domain.extend(glm::dvec3(4.0, 3.0, 4.0));
    bake::BakeOptions o;
    o.levels = 1;
    for (const auto& [q, target] : {std::pair{bake::Quality::Draft, 0.25}, std::pair{bake::Quality::Default, 0.1}, std::pair{bake::Quality::High, 0.05}}) {
        o.quality = q;
        EXPECT_EQ(o.resolved(domain).targetError, target) << bake::qualityName(q);
    }
    o.targetError = 0.3;
    EXPECT_EQ(o.resolved(domain).targetError, 0.3);
    bake::BakeOptions defaults;
    EXPECT_EQ(defaults.resolved(domain).targetError, 0.1);
    EXPECT_EQ(defaults.resolved(domain).levels, bake::kQualityLevels);
    bake::BakeOptions uniform;
    uniform.spacing = 0.5;
    EXPECT_EQ(uniform.resolved(domain).targetError, 0.0);
    EXPECT_EQ(uniform.resolved(domain).levels, 0);
    uniform.levels = 0;
    uniform.spacing = 0.0;
    EXPECT_EQ(uniform.resolved(domain).levels, 0) << "--levels 0 keeps the quality's spacing uniform";
}

// The other budgets: --max-memory stops refinement where the levels' arrays would not fit
// beside the bake's own estimate, --time-budget where the bake has run out of time (a budget
// already spent refines nothing; one far above the bake changes nothing, byte for byte).
TEST(Levels, MemoryAndTimeBudgetsStopTheRefinement) {
    static const test::TracedScene traced("two_rooms");
    const lattice::ProbeField& full = levelField();
    ASSERT_FALSE(full.levels.empty());
    bake::BakeOptions o = levelOptions();
    bake::BakeReport fullReport;
    (void)bake::bake(traced.tracer, o, fullReport);
    std::uint64_t levelBytes = 0;
    for (const lattice::ProbeField& l : full.levels) levelBytes += l.bytes();

    o.maxMemory = fullReport.memoryEstimate + levelBytes / 2; // the bounce passes' caches are freed before refinement
    bake::BakeReport memReport;
    const lattice::ProbeField mem = bake::bake(traced.tracer, o, memReport);
    bool stopped = false;
    for (const bake::LevelReport& l : memReport.levels) stopped = stopped || (l.budgetReached && l.budget == "memory");
    EXPECT_TRUE(stopped) << "half the levels' memory must stop the refinement";
    std::uint64_t memBytes = 0;
    for (const lattice::ProbeField& l : mem.levels) memBytes += l.bytes();
    EXPECT_LE(memBytes, levelBytes / 2 + levelBytes / 20) << "within the budget (a brick table's entries are not counted: 5%)";
    EXPECT_GT(memBytes, 0u) << "the worst cells still fit";

    o = levelOptions();
    o.timeBudget = 1e-9; // spent before refinement starts
    bake::BakeReport late;
    const lattice::ProbeField none = bake::bake(traced.tracer, o, late);
    EXPECT_TRUE(none.levels.empty());
    ASSERT_FALSE(late.levels.empty());
    EXPECT_EQ(late.levels[0].budget, "time");
    o.timeBudget = 1e6;
    const lattice::ProbeField roomy = test::bakeField(traced.tracer, o);
    ASSERT_EQ(roomy.levels.size(), full.levels.size());
    for (std::size_t k = 0; k < full.levels.size(); ++k) {
        EXPECT_EQ(roomy.levels[k].sh, full.levels[k].sh) << "level " << k + 1;
        EXPECT_EQ(roomy.levels[k].flags, full.levels[k].flags) << "level " << k + 1;
    }
}

// A target without a spacing: bakes from the coarsest candidate spacing down, the first whose
// estimate meets the target is kept (the fewest probes that do); before it every
// candidate missed. Then that bake's cheaper representations (Note [Cheaper
// representations]: order 2, its runtime light in the SH) are measured at its points, and of
// the bake and those the fewest bytes that meet the target is chosen and returned. With a
// spacing given there is no search.
TEST(Levels, TargetWithoutASpacingBakesTheCoarsestCandidateThatMeetsIt) {
    static const test::TracedScene traced("two_rooms");
    bake::BakeOptions o;
    o.targetError = 0.05; // the coarsest candidate (1.0 m) misses it: 7.7%; 0.675 m meets it: 3.5%
    o.levels = 0;         // the search's candidates alone (with levels the same rule applies; 4× the time)
    o.errorPoints = 8;
    bake::BakeReport report;
    const lattice::ProbeField f = bake::bakeToTarget(traced.tracer, o, report);
    ASSERT_GE(report.candidates.size(), 2u) << "the coarsest candidate misses 5%, so the search goes on";
    std::size_t chosen = report.candidates.size(), bakes = 0;
    for (std::size_t k = 0; k < report.candidates.size(); ++k) {
        const bake::BakeReport::Candidate& c = report.candidates[k];
        if (c.representation.empty()) {
            EXPECT_EQ(bakes, k) << "the bakes come first";
            if (k > 0) {
                EXPECT_LT(c.spacing, report.candidates[k - 1].spacing) << "coarsest first";
            }
            ++bakes;
        }
        if (c.chosen) {
            EXPECT_EQ(chosen, report.candidates.size()) << "one candidate is chosen";
            chosen = k;
        }
        std::printf("[ measure  ] candidate %.4g m%s%s, order %d, %zu runtime lights: %zu probes, %zu bytes, %.2f s, %.1f%% mean%s\n", c.spacing,
                    c.representation.empty() ? "" : " as ", c.representation.c_str(), c.order, c.runtimeLights, c.probes, std::size_t(c.bytes),
                    c.seconds, 100 * c.meanError, c.chosen ? " (chosen)" : "");
    }
    ASSERT_LT(chosen, report.candidates.size());
    const bake::BakeReport::Candidate& c = report.candidates[chosen];
    const bake::BakeReport::Candidate& lastBake = report.candidates[bakes - 1];
    if (lastBake.meanError <= o.targetError) {
        for (std::size_t k = 0; k + 1 < bakes; ++k) EXPECT_GT(report.candidates[k].meanError, o.targetError);
        // The last bake at order 3 (its default) at 2, and its light in the SH at 3 and 2.
        ASSERT_EQ(report.candidates.size(), bakes + 3) << "the bake that met the target, in three cheaper forms";
        for (std::size_t k = bakes - 1; k < report.candidates.size(); ++k) {
            const bake::BakeReport::Candidate& r = report.candidates[k];
            EXPECT_DOUBLE_EQ(r.spacing, lastBake.spacing);
            EXPECT_EQ(r.probes, lastBake.probes);
            EXPECT_LE(r.bytes, lastBake.bytes);
            if (r.meanError <= o.targetError && r.p95Error <= bake::kSearchTailRatio * o.targetError) {
                EXPECT_GE(r.bytes, c.bytes) << "the fewest bytes that meet the target";
            }
        }
        EXPECT_LE(c.meanError, o.targetError);
        if (chosen >= bakes) {
            EXPECT_LE(c.p95Error, bake::kSearchTailRatio * o.targetError) << "a cheaper form keeps its tail";
        }
        EXPECT_GE(chosen, bakes - 1);
        EXPECT_LT(report.candidates[bakes].bytes, lastBake.bytes) << "order 2 is smaller";
    } else {
        EXPECT_EQ(report.candidates.size(), bakes) << "none met it: no representation is tried";
        for (const auto& other : report.candidates) EXPECT_GE(other.meanError, c.meanError) << "none met it: the lowest error";
    }
    EXPECT_DOUBLE_EQ(f.layout.spacing, c.spacing);
    EXPECT_DOUBLE_EQ(report.options.spacing, c.spacing);
    EXPECT_EQ(f.order, c.order);
    EXPECT_EQ(report.options.order, c.order);
    EXPECT_EQ(f.runtimeLights.size(), c.runtimeLights);
    EXPECT_DOUBLE_EQ(report.meanRelativeErrorLeakAware, c.meanError) << "the report is the chosen one's";

    // A finer candidate above --max-memory ends the search with what fitted; the coarsest
    // one above it is the bake's own memory error.
    bake::BakeOptions tight;
    tight.targetError = 0.01; // unreachable: only the budget stops the search
    tight.errorPoints = 8;
    tight.levels = 0;
    bake::BakeOptions coarsest = tight;
    coarsest.spacing = report.candidates[0].spacing;
    bake::BakeReport cr, nr;
    (void)bake::bake(traced.tracer, coarsest, cr);
    bake::BakeOptions next = coarsest;
    next.spacing = report.candidates[1].spacing;
    next.bounces = 0;
    next.errorPoints = 0;
    (void)bake::bake(traced.tracer, next, nr);
    ASSERT_GT(nr.memoryEstimate, cr.memoryEstimate);
    tight.maxMemory = (cr.memoryEstimate + nr.memoryEstimate) / 2; // the coarsest fits, the next does not
    bake::BakeReport fit;
    const lattice::ProbeField coarse = bake::bakeToTarget(traced.tracer, tight, fit);
    ASSERT_EQ(fit.candidates.size(), 1u) << "the memory budget ended the search";
    EXPECT_DOUBLE_EQ(coarse.layout.spacing, coarsest.spacing);
    tight.maxMemory = cr.memoryEstimate / 2;
    bake::BakeReport none;
    EXPECT_THROW((void)bake::bakeToTarget(traced.tracer, tight, none), Error);

    o.spacing = 0.9;
    bake::BakeReport given;
    (void)bake::bakeToTarget(traced.tracer, o, given);
    EXPECT_TRUE(given.candidates.empty());
}
