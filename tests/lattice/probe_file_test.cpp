// The .nprobe format: round trips, and clear errors for corrupted, truncated and
// wrong-version files (never a crash, never a partial read).
#include "file_edits.h"
#include "probe_builders.h"
#include "test_data.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/lattice/probe_file_writer.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

using namespace nimbus;
using test::rechecksum;

namespace {
lattice::ProbeField sampleField() {
    lattice::ProbeField f;
    f.order = 3;
    f.layout.origin = {1, 2, 3};
    f.layout.spacing = 0.5;
    f.layout.dims = {5, 3, 6};
    f.hasGradients = true;
    f.hasDistances = true;
    f.bakeParameters = R"({"scene": "x.json"})";
    f.allocate({{0, 0, 0}, {1, 0, 1}});
    for (std::size_t i = 0; i < f.sh.size(); ++i) f.sh[i] = float(i) * 0.25f;
    for (std::size_t i = 0; i < f.gradients.size(); ++i) f.gradients[i] = -float(i);
    for (std::size_t i = 0; i < f.flags.size(); ++i) f.flags[i] = std::uint8_t(i % 3);
    for (std::size_t i = 0; i < f.distances.size(); ++i) f.distances[i] = float(i % 7);
    return f;
}

std::string error(const std::vector<std::uint8_t>& bytes) {
    try {
        lattice::parseProbeFile(bytes, "bad.nprobe");
    } catch (const FileError& e) {
        return e.what();
    }
    return "";
}

// Level 1 of `f` (its layout as `f` derives it) with one brick, its first probe valid and the
// lowest corner of a refined cell; the caller fills the values.
lattice::ProbeField oneBrickLevel(const lattice::ProbeField& f) {
    lattice::ProbeField level;
    level.order = f.order;
    level.hasDistances = true;
    level.hasSky = f.hasSky;
    level.layout = f.levelLayout(1);
    level.allocate({{0, 0, 0}});
    level.flags[0] = lattice::kProbeValid | lattice::kProbeRefined;
    return level;
}
} // namespace

TEST(ProbeFile, RoundTrip) {
    const lattice::ProbeField f = sampleField();
    const auto dir = test::scratchDir("nprobe");
    lattice::writeProbeFile(dir / "f.nprobe", f);
    const lattice::ProbeField g = lattice::readProbeFile(dir / "f.nprobe");
    EXPECT_EQ(g.order, f.order);
    EXPECT_EQ(g.layout.dims, f.layout.dims);
    EXPECT_EQ(g.layout.origin, f.layout.origin);
    EXPECT_EQ(g.sh, f.sh);
    EXPECT_EQ(g.gradients, f.gradients);
    EXPECT_EQ(g.flags, f.flags);
    EXPECT_EQ(g.distances, f.distances);
    EXPECT_EQ(g.bakeParameters, f.bakeParameters);
    EXPECT_EQ(g.brickTable, f.brickTable);
    EXPECT_EQ(g.probeIndex({4, 1, 5}), f.probeIndex({4, 1, 5}));
    EXPECT_EQ(g.probeIndex({4, 1, 1}), -1); // brick (1, 0, 0) is not allocated
    std::filesystem::remove_all(dir);
}

// The writer runs the loader's checks on the bytes it is about to write: a value that
// overflowed float is refused naming the file, and the old file stays as it was.
TEST(ProbeFile, WriterRefusesWhatTheLoaderWould) {
    const auto dir = test::scratchDir("nprobe-refuse");
    const lattice::ProbeField good = sampleField();
    lattice::writeProbeFile(dir / "f.nprobe", good);
    for (int which = 0; which < 3; ++which) {
        lattice::ProbeField bad = sampleField();
        (which == 0 ? bad.sh : which == 1 ? bad.gradients : bad.distances)[5] = std::numeric_limits<float>::infinity();
        try {
            lattice::writeProbeFile(dir / "f.nprobe", bad);
            ADD_FAILURE() << "wrote a non-finite field " << which;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find("f.nprobe"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("nothing was written"), std::string::npos) << e.what();
        }
        EXPECT_EQ(lattice::readProbeFile(dir / "f.nprobe").sh, good.sh);
    }
    std::filesystem::remove_all(dir);
}

TEST(ProbeFile, CorruptedTruncatedAndWrongVersionAreRejected) {
    const std::vector<std::uint8_t> good = lattice::serializeProbeFile(sampleField());
    // Every single-byte corruption is caught (by the checksum or an earlier header check).
    for (std::size_t pos : {std::size_t(0), std::size_t(9), std::size_t(40), good.size() / 2, good.size() - 1}) {
        std::vector<std::uint8_t> bad = good;
        bad[pos] ^= 0x5a;
        EXPECT_FALSE(error(bad).empty()) << "corruption at byte " << pos;
        EXPECT_NE(error(bad).find("bad.nprobe"), std::string::npos);
    }
    // Truncation anywhere.
    for (std::size_t len : {std::size_t(0), std::size_t(7), std::size_t(20), good.size() / 3, good.size() - 1}) {
        const std::vector<std::uint8_t> bad(good.begin(), good.begin() + std::ptrdiff_t(len));
        const std::string msg = error(bad);
        EXPECT_FALSE(msg.empty()) << "truncated to " << len;
    }
    // A version this nimbus does not read (1 to 9 it does): named.
    std::vector<std::uint8_t> v10 = good;
    v10[8] = 10;
    EXPECT_NE(error(v10).find("version: expected 1 to 9"), std::string::npos) << error(v10);
    // Wrong magic.
    std::vector<std::uint8_t> notOurs = good;
    notOurs[0] = 'X';
    EXPECT_NE(error(notOurs).find("not a nimbus probe file"), std::string::npos);
    // A missing file.
    EXPECT_THROW(lattice::readProbeFile("/nonexistent/x.nprobe"), FileError);
}

TEST(ProbeFile, DistanceBinsFollowTheCubeFaces) {
    static_assert(lattice::kDistanceBins == 54);
    const glm::dvec3 faces[6] = {{1, 0.1, 0.1}, {-1, 0.1, 0.1}, {0.1, 1, 0.1}, {0.1, -1, 0.1}, {0.1, 0.1, 1}, {0.1, 0.1, -1}};
    for (int f = 0; f < 6; ++f) {
        EXPECT_EQ(lattice::distanceBin(faces[f]) / 9, f);
        EXPECT_EQ(lattice::distanceBin(faces[f]) % 9, 4) << "near the axis: the face's centre bin";
        EXPECT_EQ(lattice::legacyDistanceBin(faces[f]) / 4, f);
    }
    // On +X, right is +Z and up is +Y: rows from the top, columns from the left, a third each.
    EXPECT_EQ(lattice::distanceBin({1, 0.5, 0.5}) % 9, 2);   // top right
    EXPECT_EQ(lattice::distanceBin({1, -0.5, -0.5}) % 9, 6); // bottom left
    EXPECT_EQ(lattice::distanceBin({1, 0.0, -0.5}) % 9, 3);  // middle left
    EXPECT_EQ(lattice::legacyDistanceBin({1, 0.3, 0.3}) % 4, 1);
    EXPECT_EQ(lattice::legacyDistanceBin({1, -0.3, -0.3}) % 4, 2);
    // Every bin is reached, each by its share of a fine cube map's texels (a ninth of a face,
    // the middle bins' solid angle larger: within 0.5× to 2× of the mean).
    // A texel at face coordinates (u, v) subtends du dv / (1 + u² + v²)^(3/2); the faces are
    // the axis directions ± with the texel's offsets in the other two coordinates.
    std::vector<double> omega(lattice::kDistanceBins, 0.0);
    const int res = 48;
    for (int axis = 0; axis < 3; ++axis)
        for (const double sign : {1.0, -1.0})
            for (int j = 0; j < res; ++j)
                for (int i = 0; i < res; ++i) {
                    const double u = -1.0 + 2.0 * (i + 0.5) / res, v = -1.0 + 2.0 * (j + 0.5) / res;
                    glm::dvec3 d(0.0);
                    d[axis] = sign;
                    d[(axis + 1) % 3] = u;
                    d[(axis + 2) % 3] = v;
                    omega[std::size_t(lattice::distanceBin(d))] += (4.0 / (res * res)) / std::pow(1.0 + u * u + v * v, 1.5);
                }
    for (double w : omega) {
        EXPECT_GT(w, 0.5 * 4 * kPi / lattice::kDistanceBins);
        EXPECT_LT(w, 2.0 * 4 * kPi / lattice::kDistanceBins);
    }
    // No direction (zero, NaN) has a defined bin, face 0's centre, not undefined behaviour.
    EXPECT_EQ(lattice::distanceBin({0, 0, 0}), 4);
    EXPECT_EQ(lattice::distanceBin({std::nan(""), 0, 0}), 4);
}

// Versions 1–3 kept 2×2 distance bins a face; such a file still loads, each of today's 3×3
// bins taking the mean moments of the quadrants it covers (a corner bin its quadrant's, the
// centre all four's).
TEST(ProbeFile, VersionOneDistancesAreSpreadOntoTodaysBins) {
    lattice::ProbeField f = sampleField();
    f.levels.clear();
    f.runtimeLights.clear();
    f.visibility.clear();
    const std::size_t probes = f.probeCapacity();
    std::vector<float> legacy(probes * lattice::kLegacyDistanceBins * 2);
    for (std::size_t i = 0; i < probes; ++i)
        for (int q = 0; q < lattice::kLegacyDistanceBins; ++q) {
            legacy[(i * lattice::kLegacyDistanceBins + std::size_t(q)) * 2] = float(1 + q) + 0.001f * float(i);
            legacy[(i * lattice::kLegacyDistanceBins + std::size_t(q)) * 2 + 1] = float((1 + q) * (1 + q)) + 0.5f;
        }
    ASSERT_EQ(lattice::serializeProbeFile(f)[8], 4);
    const lattice::ProbeField g = lattice::parseProbeFile(test::versionOneBytes(f, legacy), "v1.nprobe");
    ASSERT_EQ(g.distances.size(), probes * lattice::kDistanceBins * 2);
    EXPECT_EQ(g.sh, f.sh);
    for (std::size_t i = 0; i < probes; i += 7)
        for (int face = 0; face < 6; ++face) {
            auto mean = [&](int bin) { return g.distances[(i * lattice::kDistanceBins + std::size_t(face * 9 + bin)) * 2]; };
            auto was = [&](int q) { return legacy[(i * lattice::kLegacyDistanceBins + std::size_t(face * 4 + q)) * 2]; };
            EXPECT_FLOAT_EQ(mean(0), was(0));                    // top left: its quadrant
            EXPECT_FLOAT_EQ(mean(8), was(3));                    // bottom right
            EXPECT_FLOAT_EQ(mean(1), 0.5f * (was(0) + was(1))); // top middle: two quadrants
            EXPECT_FLOAT_EQ(mean(4), 0.25f * (was(0) + was(1) + was(2) + was(3)));
        }
    // Written again, it is a version 4 file with today's bins.
    EXPECT_EQ(lattice::serializeProbeFile(g)[8], 4);
}

// Every field is validated, not only the SH: a non-finite gradient, offset or distance, an
// unknown flag, a relocation beyond a spacing or a lattice beyond float range is refused
// with its section named (each file is otherwise well formed, checksum included).
TEST(ProbeFile, EveryFieldIsValidated) {
    auto expectRefused = [](const lattice::ProbeField& f, const std::string& section) {
        try {
            (void)lattice::parseProbeFile(lattice::serializeProbeFile(f), "bad.nprobe");
            ADD_FAILURE() << "no error for a bad " << section;
        } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find("bad.nprobe: " + section), std::string::npos) << e.what();
        }
    };
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    lattice::ProbeField f = sampleField();
    f.gradients[7] = nan;
    expectRefused(f, "gradients");
    f = sampleField();
    f.offsets[5] = inf;
    expectRefused(f, "offsets");
    f = sampleField();
    f.offsets[5] = float(2.0 * f.layout.spacing);
    expectRefused(f, "offsets");
    f = sampleField();
    f.distances[3] = nan;
    expectRefused(f, "distances");
    f = sampleField();
    f.distances[3] = -1.0f;
    expectRefused(f, "distances");
    f = sampleField();
    f.flags[2] = 0x80;
    expectRefused(f, "flags");
    f = sampleField();
    f.layout.origin.x = 1e300;
    expectRefused(f, "header: origin and spacing");
    f = sampleField();
    f.layout.spacing = 1e36;
    expectRefused(f, "header: origin and spacing");
    (void)lattice::parseProbeFile(lattice::serializeProbeFile(sampleField()), "good.nprobe"); // and the good one loads
}

// Light layers (version 2): a field with runtime lights round-trips byte for byte; without
// distance statistics (which need version 4) one without lights is still written as version
// 1 and one with them as version 2; and every value of the new section is validated with a
// message naming it.
TEST(ProbeFile, LightLayersRoundTripAndAreValidated) {
    lattice::ProbeField f = sampleField();
    EXPECT_EQ(lattice::serializeProbeFile(f)[8], 4);
    lattice::ProbeField plain = f;
    plain.hasDistances = false;
    plain.distances.clear();
    EXPECT_EQ(lattice::serializeProbeFile(plain)[8], 1);
    test::addRuntimeLights(plain, 5);
    EXPECT_EQ(lattice::serializeProbeFile(plain)[8], 2);
    EXPECT_EQ(lattice::serializeProbeFile(lattice::parseProbeFile(lattice::serializeProbeFile(plain), "v2.nprobe")), lattice::serializeProbeFile(plain));
    test::addRuntimeLights(f, 5);
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    EXPECT_EQ(bytes[8], 4);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "layers.nprobe");
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);
    ASSERT_EQ(back.runtimeLights.size(), 3u);
    EXPECT_EQ(back.runtimeLights[2].name, "sun");
    EXPECT_EQ(back.visibility, f.visibility);
    auto refused = [](lattice::ProbeField g) {
        try {
            (void)lattice::parseProbeFile(lattice::serializeProbeFile(g), "bad.nprobe");
        } catch (const FileError& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    struct Bad {
        void (*mutate)(lattice::ProbeField&);
        const char* message;
    };
    for (const Bad b : {Bad{[](lattice::ProbeField& g) { g.visibility[3] = 1.5f; }, "visibility: value 3: expected a fraction from 0 to 1"},
                        Bad{[](lattice::ProbeField& g) { g.visibility[0] = std::nanf(""); }, "visibility: value 0"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[0].type = lattice::RuntimeLightType(7); }, "light 0: type: expected 0 (point)"},
                        Bad{[](lattice::ProbeField& g) { std::swap(g.runtimeLights[1].cosInner, g.runtimeLights[1].cosOuter); }, "light 1: spot cone"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[2].direction *= 2.0f; }, "light 2: direction: expected a unit vector"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[0].intensity.y = -1.0f; }, "light 0: intensity"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[0].position.x = 1e9f; }, "light 0: position"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[2].angularRadius = 1.0f; }, "light 2: angular radius"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[1].name.assign(300, 'x'); }, "light 1: name: expected at most 256 bytes"}}) {
        lattice::ProbeField g = f;
        b.mutate(g);
        const std::string msg = refused(g);
        EXPECT_NE(msg.find("bad.nprobe"), std::string::npos) << msg;
        EXPECT_NE(msg.find(b.message), std::string::npos) << msg;
    }
    // Too many lights for a file: named in the header.
    lattice::ProbeField many = f;
    many.runtimeLights.resize(std::size_t(kMaxRuntimeLights) + 1, f.runtimeLights[0]);
    many.visibility.assign(many.probeCapacity() * many.runtimeLights.size(), 1.0f);
    EXPECT_NE(refused(many).find("header: runtime lights: expected 0 to 32"), std::string::npos) << refused(many);
    plain.runtimeLights.resize(std::size_t(kMaxRuntimeLights) + 1, plain.runtimeLights[0]);
    plain.visibility.assign(plain.probeCapacity() * plain.runtimeLights.size(), 1.0f);
    EXPECT_NE(refused(plain).find("header: runtime lights: expected 1 to 32"), std::string::npos) << refused(plain) << " (version 2)";
}

// Finer levels spanning level 0's cells (version 8): the layout reaches half a spacing beyond
// level 0's outer probes, round-trips, and the flag is refused before version 8 and required in
// it. Older files keep the levels that span level 0's probes.
TEST(ProbeFile, LevelsSpanningTheCellsAreVersionEight) {
    lattice::ProbeField f = sampleField();
    const lattice::LatticeLayout old = f.levelLayout(2);
    EXPECT_EQ(old.origin, f.layout.origin);
    EXPECT_EQ(old.dims, (f.layout.dims - 1) * 4 + 1);
    f.levelsSpanCells = true;
    for (int k = 1; k <= 3; ++k) {
        const lattice::LatticeLayout L = f.levelLayout(k);
        // Level k's first and last probes on the faces of level 0's cells, exactly.
        EXPECT_EQ(L.origin, f.layout.origin - 0.5 * f.layout.spacing) << k;
        EXPECT_EQ(L.position(L.dims - 1), f.layout.position(f.layout.dims - 1) + 0.5 * f.layout.spacing) << k;
        // Level 0's probe q is level k's q·2^k + levelShift(k).
        EXPECT_EQ(L.position(glm::ivec3(3 * (1 << k) + f.levelShift(k))), f.layout.position(glm::ivec3(3))) << k;
    }
    lattice::ProbeField level = oneBrickLevel(f);
    for (std::size_t i = 0; i < level.sh.size(); ++i) level.sh[i] = float(i % 7);
    f.levels.push_back(level);
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    EXPECT_EQ(bytes[8], 8);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "span.nprobe");
    EXPECT_TRUE(back.levelsSpanCells);
    ASSERT_EQ(back.levels.size(), 1u);
    EXPECT_EQ(back.levels[0].layout.origin, level.layout.origin);
    EXPECT_EQ(back.levels[0].layout.dims, level.layout.dims);
    EXPECT_EQ(back.levels[0].sh, level.sh);
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);

    lattice::ProbeField older = f; // the same levels spanning the probes: version 4, no flag
    older.levelsSpanCells = false;
    older.levels[0] = oneBrickLevel(older);
    const std::vector<std::uint8_t> v4 = lattice::serializeProbeFile(older);
    ASSERT_EQ(v4[8], 4);
    EXPECT_FALSE(lattice::parseProbeFile(v4, "v4.nprobe").levelsSpanCells);
    std::vector<std::uint8_t> flagged = v4;
    flagged[20] |= 16; // the header's flags (offset 20): bit 4
    rechecksum(flagged);
    EXPECT_NE(error(flagged).find("header: flags: unknown bits"), std::string::npos) << error(flagged);
    std::vector<std::uint8_t> unflagged = bytes;
    unflagged[20] &= std::uint8_t(~16u);
    rechecksum(unflagged);
    EXPECT_NE(error(unflagged).find("header: flags: expected finer levels spanning level 0's cells (bit 4) in a version 8 file"), std::string::npos)
        << error(unflagged);
}

// The sky layer (version 5): written only when the field has one, round-trips with its
// levels, and is validated like the SH; the sky flag is refused in older versions and
// required in version 5.
TEST(ProbeFile, SkyLayerRoundTripsAndIsValidated) {
    lattice::ProbeField f = sampleField();
    EXPECT_EQ(lattice::serializeProbeFile(f)[8], 4) << "a field without a sky layer keeps version 4";
    f.hasSky = true;
    f.sky.resize(f.sh.size());
    for (std::size_t i = 0; i < f.sky.size(); ++i) f.sky[i] = 0.5f * f.sh[i];
    lattice::ProbeField level = oneBrickLevel(f);
    for (std::size_t i = 0; i < level.sh.size(); ++i) level.sh[i] = float(i % 11), level.sky[i] = float(i % 5);
    f.levels.push_back(level);
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    EXPECT_EQ(bytes[8], 5);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "sky.nprobe");
    EXPECT_TRUE(back.hasSky);
    EXPECT_EQ(back.sky, f.sky);
    ASSERT_EQ(back.levels.size(), 1u);
    EXPECT_EQ(back.levels[0].sky, level.sky);
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);

    lattice::ProbeField bad = f;
    bad.levels[0].sky[7] = std::numeric_limits<float>::infinity();
    EXPECT_NE(error(lattice::serializeProbeFile(bad)).find("level 1: sky layer: value 7: expected a finite number"), std::string::npos)
        << error(lattice::serializeProbeFile(bad));
    bad = f;
    bad.sky[2] = std::nanf("");
    EXPECT_NE(error(lattice::serializeProbeFile(bad)).find("bad.nprobe: sky layer: value 2"), std::string::npos);
    // The version byte changed alone (the checksum covers it, so redo the checksum by hand
    // through a field): a version 4 header with the sky flag, a version 5 one without.
    lattice::ProbeField noSky = f;
    noSky.hasSky = false;
    noSky.sky.clear();
    for (lattice::ProbeField& l : noSky.levels) l.hasSky = false, l.sky.clear();
    const std::vector<std::uint8_t> v4 = lattice::serializeProbeFile(noSky);
    ASSERT_EQ(v4[8], 4);
    std::vector<std::uint8_t> flagged = v4;
    flagged[20] |= 4; // the header's flags (offset 20): bit 2, the sky layer
    rechecksum(flagged);
    EXPECT_NE(error(flagged).find("header: flags: unknown bits 7"), std::string::npos) << error(flagged);
    std::vector<std::uint8_t> unflagged = v4;
    unflagged[8] = 5;
    rechecksum(unflagged);
    EXPECT_NE(error(unflagged).find("header: flags: expected the sky layer (bit 2) in a version 5 file"), std::string::npos) << error(unflagged);

    // Relighting: baked + (scale − 1) · sky on every level, from the SH as baked; refused
    // without a sky layer or for a negative or non-finite scale.
    lattice::ProbeField relit = back;
    const Array<Array<float>> baked = lattice::levelSH(back);
    lattice::relightSky(relit, baked, glm::vec3(2.0f, 0.5f, 1.0f));
    lattice::relightSky(relit, baked, glm::vec3(3.0f, 0.0f, 1.0f)); // from the baked SH, not the last relight
    for (std::size_t k = 0; k < 2; ++k)
        for (std::size_t i = 0; i < relit.level(k).sh.size(); ++i) {
            const float scale = i % 3 == 0 ? 3.0f : i % 3 == 1 ? 0.0f : 1.0f;
            EXPECT_EQ(relit.level(k).sh[i], float(double(baked[k][i]) + (double(scale) - 1.0) * double(back.level(k).sky[i])))
                << "level " << k << " value " << i;
        }
    EXPECT_THROW(lattice::relightSky(relit, baked, glm::vec3(-1.0f, 1.0f, 1.0f)), InvalidArgument);
    EXPECT_THROW(lattice::relightSky(relit, baked, glm::vec3(std::nanf(""), 1.0f, 1.0f)), InvalidArgument);
    EXPECT_THROW(lattice::relightSky(noSky, lattice::levelSH(noSky), glm::vec3(1.0f)), InvalidArgument);
}

// Shadow-edge distances (version 7, lattice/runtime_light.h Note [Shadow edges]): written only
// when the field has them, round-trip, are validated (within one spacing, finite), are refused
// by older versions and required by version 7, and need runtime lights.
TEST(ProbeFile, ShadowEdgeDistancesNeedVersionSeven) {
    lattice::ProbeField f = sampleField();
    const std::vector<std::uint8_t> unlit = lattice::serializeProbeFile(f);
    test::addRuntimeLights(f, 5);
    const std::vector<std::uint8_t> v4 = lattice::serializeProbeFile(f);
    ASSERT_EQ(v4[8], 4) << "without the distances, version 4 as before";
    test::addEdgeDistances(f, 6);
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    EXPECT_EQ(bytes[8], 7);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "edges.nprobe");
    EXPECT_TRUE(back.hasEdgeDistances);
    EXPECT_EQ(back.edgeDistance, f.edgeDistance);
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);
    for (const float bad : {1.01f * float(f.layout.spacing), -2.0f, std::nanf("")}) {
        lattice::ProbeField g = f;
        g.edgeDistance[3] = bad;
        const std::string msg = error(lattice::serializeProbeFile(g));
        EXPECT_NE(msg.find("shadow-edge distances: value 3: expected a distance within one spacing"), std::string::npos) << bad << ": " << msg;
    }
    // The version byte changed alone: the flag in a version 6 file, a version 7 file without it.
    std::vector<std::uint8_t> older = bytes;
    older[8] = 6;
    rechecksum(older);
    EXPECT_NE(error(older).find("header: flags: unknown bits"), std::string::npos) << error(older);
    std::vector<std::uint8_t> newer = v4;
    newer[8] = 7;
    rechecksum(newer);
    EXPECT_NE(error(newer).find("expected the shadow-edge distances (bit 3) in a version 7 file"), std::string::npos) << error(newer);
    // The flag without runtime lights.
    std::vector<std::uint8_t> lightless = unlit;
    lightless[8] = 7;
    lightless[20] |= 8;
    rechecksum(lightless);
    EXPECT_NE(error(lightless).find("shadow-edge distances (bit 3) without runtime lights"), std::string::npos) << error(lightless);
}

// Sphere and rect runtime lights (version 6): written only when the field has one, round-trip
// with their radius, edges and sidedness, and are validated; their types are refused in older
// versions, and a version 6 file must hold one.
TEST(ProbeFile, AreaRuntimeLightsNeedVersionSix) {
    lattice::ProbeField f = sampleField();
    test::addRuntimeLights(f, 5);
    const std::vector<std::uint8_t> v4 = lattice::serializeProbeFile(f);
    ASSERT_EQ(v4[8], 4) << "delta lights alone keep version 4";
    test::addAreaRuntimeLights(f);
    const lattice::RuntimeLight ball = f.runtimeLights[3], panel = f.runtimeLights[4], sheet = f.runtimeLights[5];
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(f);
    EXPECT_EQ(bytes[8], 6);
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "area.nprobe");
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);
    ASSERT_EQ(back.runtimeLights.size(), 6u);
    EXPECT_EQ(back.runtimeLights[3].type, lattice::RuntimeLightType::Sphere);
    EXPECT_EQ(back.runtimeLights[3].radius, 0.2f);
    EXPECT_EQ(back.runtimeLights[3].position, ball.position);
    EXPECT_EQ(back.runtimeLights[4].type, lattice::RuntimeLightType::Rect);
    EXPECT_FALSE(back.runtimeLights[4].twoSided);
    EXPECT_EQ(back.runtimeLights[4].edgeU, panel.edgeU);
    EXPECT_EQ(back.runtimeLights[4].edgeV, panel.edgeV);
    EXPECT_TRUE(back.runtimeLights[5].twoSided);
    EXPECT_EQ(back.runtimeLights[5].intensity, sheet.intensity);
    EXPECT_EQ(back.runtimeLights[1].cosOuter, f.runtimeLights[1].cosOuter) << "the delta lights beside them are unchanged";

    struct Bad {
        void (*mutate)(lattice::ProbeField&);
        const char* message;
    };
    for (const Bad b : {Bad{[](lattice::ProbeField& g) { g.runtimeLights[3].radius = 0.0f; }, "light 3: radius: expected a radius > 0"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[3].radius = -1.0f; }, "light 3: radius"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[4].edgeV = 2.0f * g.runtimeLights[4].edgeU; }, "light 4: edges: expected edges spanning a non-zero area"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[5].edgeU.x = 1e9f; }, "light 5: edges: expected components within"},
                        Bad{[](lattice::ProbeField& g) { g.runtimeLights[4].intensity.z = -2.0f; }, "light 4: intensity"}}) {
        lattice::ProbeField g = f;
        b.mutate(g);
        const std::string msg = error(lattice::serializeProbeFile(g));
        EXPECT_NE(msg.find(b.message), std::string::npos) << msg;
    }
    // The version byte changed alone: a sphere in a version 4 file, a version 6 file of delta lights.
    std::vector<std::uint8_t> older = bytes;
    older[8] = 4;
    rechecksum(older);
    EXPECT_NE(error(older).find("light 3: type: expected 0 (point), 1 (spot), 2 (directional) (sphere and rect lights need version 6), got 3"),
              std::string::npos)
        << error(older);
    std::vector<std::uint8_t> newer = v4;
    newer[8] = 6;
    rechecksum(newer);
    EXPECT_NE(error(newer).find("expected a sphere or rect light in a version 6 file"), std::string::npos) << error(newer);
}

// The half encoding (version 9, docs/probe-format.md "Encodings"): every encoded section is
// within the encoding's stated error of the float field (2⁻¹¹ relative, 2⁻²⁸ of the section's
// maximum absolute), whatever the units; the file is what applyEncoding leaves in memory, bit
// for bit, and rewrites to the same bytes; it is half the size of the float sections plus a
// scale each; and a bad scale, encoding field or half value is refused by name.
TEST(ProbeFile, HalfEncodingIsVersionNineAndWithinItsBound) {
    for (const float units : {1.0f, 1e-6f, 1e30f}) {
        lattice::ProbeField f = sampleField();
        for (float& v : f.sh) v *= units;
        lattice::ProbeField h = f;
        h.encoding = lattice::Encoding::Half;
        lattice::applyEncoding(h);
        auto within = [&](const Array<float>& exact, const Array<float>& rounded, const char* what) {
            ASSERT_EQ(exact.size(), rounded.size()) << what;
            float largest = 0.0f;
            for (const float v : exact) largest = std::max(largest, std::abs(v));
            for (std::size_t i = 0; i < exact.size(); ++i)
                ASSERT_LE(std::abs(double(rounded[i]) - double(exact[i])), std::ldexp(std::abs(double(exact[i])), -11) + std::ldexp(double(largest), -28))
                    << what << " " << i << " (units " << units << ")";
        };
        within(f.sh, h.sh, "sh");
        within(f.gradients, h.gradients, "gradients");
        within(f.distances, h.distances, "distances");
        EXPECT_EQ(h.offsets, f.offsets) << "offsets are not encoded";

        const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(h);
        ASSERT_EQ(bytes[8], 9);
        const std::vector<std::uint8_t> plain = lattice::serializeProbeFile(f);
        const std::size_t halved = f.sh.size() + f.gradients.size() + f.distances.size();
        EXPECT_EQ(bytes.size(), plain.size() - 2 * halved + 3 * 4 + 4) << "2 bytes a value, a scale a section, the header's encoding";
        const lattice::ProbeField back = lattice::parseProbeFile(bytes, "half.nprobe");
        EXPECT_EQ(back.encoding, lattice::Encoding::Half);
        EXPECT_EQ(back.sh, h.sh);
        EXPECT_EQ(back.gradients, h.gradients);
        EXPECT_EQ(back.distances, h.distances);
        EXPECT_EQ(back.offsets, f.offsets);
        EXPECT_EQ(lattice::serializeProbeFile(back), bytes) << "a rewrite is byte for byte";
        lattice::ProbeField twice = h;
        lattice::applyEncoding(twice);
        EXPECT_EQ(twice.sh, h.sh) << "rounding a rounded field changes nothing";
    }

    lattice::ProbeField h = sampleField();
    h.encoding = lattice::Encoding::Half;
    lattice::applyEncoding(h);
    const std::vector<std::uint8_t> good = lattice::serializeProbeFile(h);
    // The SH section's scale follows the header (84 bytes), the brick table (2 × 1 × 2 bricks),
    // the two bricks' coordinates and the bake parameters.
    const std::size_t shScale = 84 + 4 * 4 + 2 * 12 + h.bakeParameters.size();
    std::vector<std::uint8_t> badScale = good;
    const std::uint32_t three = std::bit_cast<std::uint32_t>(3.0f);
    for (int k = 0; k < 4; ++k) badScale[shScale + std::size_t(k)] = std::uint8_t(three >> (8 * k));
    rechecksum(badScale);
    EXPECT_NE(error(badScale).find("bad.nprobe: sh coefficients: scale: expected a power of two"), std::string::npos) << error(badScale);
    std::vector<std::uint8_t> infinite = good;
    infinite[shScale + 4] = 0x00;
    infinite[shScale + 5] = 0x7c; // the first coefficient: half infinity
    rechecksum(infinite);
    EXPECT_NE(error(infinite).find("sh coefficients: value 0: expected a finite number"), std::string::npos) << error(infinite);
    std::vector<std::uint8_t> unencoded = good;
    unencoded[80] = 0;
    rechecksum(unencoded);
    EXPECT_NE(error(unencoded).find("header: encoding: expected 1 (half), 2 (half, 8-bit distances) or 3 (8-bit SH ratios, half, 8-bit distances) in a version 9 file"),
              std::string::npos)
        << error(unencoded);
    const lattice::ParseResult tried = lattice::tryParseProbeFile(badScale, "bad.nprobe");
    EXPECT_FALSE(tried);
    EXPECT_EQ(tried.error, error(badScale));
}

// HalfD8: the distance statistics as an 8-bit mean over [0, 2s] and an 8-bit standard
// deviation over [0, s] (s the level's spacing), each within half a step of the exact
// moments; the rest as Half; one byte a distance value in the file; rounds to itself.
TEST(ProbeFile, CompactDistancesAreWithinHalfAStep) {
    lattice::ProbeField f = sampleField();
    const double s = f.layout.spacing;
    SplitMix64 rng(9);
    for (std::size_t i = 0; i + 1 < f.distances.size(); i += 2) {
        const double mean = 2 * s * rng.uniform(), deviation = s * rng.uniform() * std::min(1.0, mean / s);
        f.distances[i] = float(mean);
        f.distances[i + 1] = float(mean * mean + deviation * deviation);
    }
    lattice::ProbeField c = f;
    c.encoding = lattice::Encoding::HalfD8;
    lattice::applyEncoding(c);
    for (std::size_t i = 0; i + 1 < f.distances.size(); i += 2) {
        const double mean = f.distances[i], deviation = std::sqrt(std::max(0.0, double(f.distances[i + 1]) - mean * mean));
        const double mean8 = c.distances[i], deviation8 = std::sqrt(std::max(0.0, double(c.distances[i + 1]) - mean8 * mean8));
        // Half a step, plus float rounding of the moments (μ₂ − μ² loses ~1e-7 · μ² to cancellation).
        ASSERT_LE(std::abs(mean8 - mean), s / 255 + 1e-6) << i;
        ASSERT_LE(std::abs(deviation8 - deviation), s / 510 + std::sqrt(2e-7) * 2 * s) << i;
    }
    Array<float> halfSH = f.sh;
    {
        lattice::ProbeField h = f;
        h.encoding = lattice::Encoding::Half;
        lattice::applyEncoding(h);
        halfSH = h.sh;
    }
    EXPECT_EQ(c.sh, halfSH) << "the rest is Half";
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(c);
    lattice::ProbeField h = f;
    h.encoding = lattice::Encoding::Half;
    lattice::applyEncoding(h);
    EXPECT_EQ(bytes.size(), lattice::serializeProbeFile(h).size() - f.distances.size() - 4) << "a byte a value, no scale";
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "compact.nprobe");
    EXPECT_EQ(back.encoding, lattice::Encoding::HalfD8);
    EXPECT_EQ(back.distances, c.distances);
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes);
    lattice::ProbeField twice = c;
    lattice::applyEncoding(twice);
    EXPECT_EQ(twice.distances, c.distances) << "rounding a rounded field changes nothing";
    EXPECT_STREQ(lattice::encodingName(lattice::Encoding::HalfD8), "f16-d8");
}

// ZH3 (docs/probe-format.md "ZH3"): the SH, gradient and sky rows of an order-3 field kept as
// L0, L1 and one zonal L2 row along each probe's luminance-weighted L1 axis d. Closed forms:
// an L2 band that is already zonal along d comes back as it was (to Half's rounding); any
// other band comes back as its projection onto that lobe (a multiple of √(4π/5) Y₂ₘ(d), with
// no more energy and a residual orthogonal to it); L0 and L1 are Half's; the file holds 5 of
// the 9 rows and rewrites byte for byte; a bad layout is refused by name.
TEST(ProbeFile, Zh3KeepsItsZonalLobeAndProjectsTheRest) {
    constexpr double kLuminance[3] = {0.2126, 0.7152, 0.0722};
    const double k5 = std::sqrt(4 * kPi / 5);
    // √(4π/5) Y₂ₘ(d) in nimbus's convention (nimbus/sh/basis.h).
    const auto lobe = [&](const glm::dvec3& d) {
        return std::array<double, 5>{k5 * 1.092548430592079 * d.x * d.y, k5 * -1.092548430592079 * d.y * d.z, k5 * 0.315391565252520 * (3 * d.z * d.z - 1),
                                     k5 * -1.092548430592079 * d.x * d.z, k5 * 0.546274215296040 * (d.x * d.x - d.y * d.y)};
    };
    const auto axis = [&](const float* sh) {
        glm::dvec3 a(0.0);
        for (int ch = 0; ch < 3; ++ch) a += kLuminance[ch] * glm::dvec3(-double(sh[9 + ch]), -double(sh[3 + ch]), double(sh[6 + ch]));
        return glm::normalize(a);
    };
    for (const bool zonal : {true, false}) {
        lattice::ProbeField f = sampleField();
        SplitMix64 rng(zonal ? 3 : 4);
        const std::size_t probes = f.probeCapacity();
        for (std::size_t i = 0; i < probes; ++i) {
            float* sh = f.sh.data() + i * 27;
            for (int k = 0; k < 27; ++k) sh[k] = float(k < 3 ? 2 + rng.uniform() : rng.uniform() - 0.5);
            if (zonal) { // the L2 band a zonal lobe along the axis, a weight per channel
                const std::array<double, 5> y = lobe(axis(sh));
                for (int ch = 0; ch < 3; ++ch) {
                    const double z = rng.uniform() - 0.5;
                    for (int m = 0; m < 5; ++m) sh[(4 + m) * 3 + ch] = float(z * y[std::size_t(m)]);
                }
            }
        }
        for (float& g : f.gradients) g = float(rng.uniform() - 0.5);
        lattice::ProbeField half = f, z = f;
        half.encoding = z.encoding = lattice::Encoding::Half;
        z.shLayout = lattice::ShLayout::Zh3;
        lattice::applyEncoding(half);
        lattice::applyEncoding(z);
        for (std::size_t i = 0; i < probes; ++i) {
            const float* exact = f.sh.data() + i * 27;
            const float* got = z.sh.data() + i * 27;
            for (int k = 0; k < 12; ++k) ASSERT_EQ(got[k], half.sh[i * 27 + std::size_t(k)]) << "L0 and L1 are Half's, probe " << i;
            const std::array<double, 5> y = lobe(axis(got)); // the reader's axis: the stored L1's
            for (int ch = 0; ch < 3; ++ch) {
                double projection = 0, energy = 0, kept = 0, residual = 0;
                for (int m = 0; m < 5; ++m) {
                    projection += y[std::size_t(m)] * double(exact[(4 + m) * 3 + ch]);
                    energy += double(exact[(4 + m) * 3 + ch]) * double(exact[(4 + m) * 3 + ch]);
                    kept += double(got[(4 + m) * 3 + ch]) * double(got[(4 + m) * 3 + ch]);
                }
                for (int m = 0; m < 5; ++m) residual += y[std::size_t(m)] * (double(exact[(4 + m) * 3 + ch]) - double(got[(4 + m) * 3 + ch]));
                // Half's rounding of z (2⁻¹¹ relative, 2⁻²⁸ of the section's top, about 3) and
                // of the L1 that sets the axis (2⁻¹¹ of L1 ≈ 0.5 against L1 itself: the axis
                // moves by about 1e-3 rad, the lobe by twice that).
                const double tolerance = 4e-3;
                for (int m = 0; m < 5; ++m) {
                    ASSERT_NEAR(double(got[(4 + m) * 3 + ch]), projection * y[std::size_t(m)], tolerance) << "a multiple of the lobe, probe " << i;
                    if (zonal) {
                        ASSERT_NEAR(double(got[(4 + m) * 3 + ch]), double(exact[(4 + m) * 3 + ch]), tolerance) << "a zonal band comes back, probe " << i;
                    }
                }
                ASSERT_NEAR(residual, 0.0, tolerance) << "the residual is orthogonal to the lobe, probe " << i;
                ASSERT_LE(kept, energy + tolerance) << "no more energy, probe " << i;
            }
        }
        const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(z), halfBytes = lattice::serializeProbeFile(half);
        EXPECT_EQ(halfBytes.size() - bytes.size(), 2 * 4 * (probes * 3 + probes * 9)) << "4 of 9 rows fewer, 2 bytes a value, in the SH and the gradients";
        const lattice::ProbeField back = lattice::parseProbeFile(bytes, "zh3.nprobe");
        EXPECT_EQ(back.shLayout, lattice::ShLayout::Zh3);
        EXPECT_EQ(back.sh, z.sh) << "the file gives back what applyEncoding left";
        EXPECT_EQ(back.gradients, z.gradients);
        EXPECT_EQ(lattice::serializeProbeFile(back), bytes) << "a rewrite is byte for byte";
        lattice::ProbeField twice = z;
        lattice::applyEncoding(twice);
        EXPECT_EQ(twice.sh, z.sh) << "a ZH3 field is its own projection";
        EXPECT_EQ(twice.gradients, z.gradients);
    }

    lattice::ProbeField z = sampleField();
    z.encoding = lattice::Encoding::HalfD8;
    z.shLayout = lattice::ShLayout::Zh3;
    lattice::applyEncoding(z);
    const std::vector<std::uint8_t> good = lattice::serializeProbeFile(z);
    std::vector<std::uint8_t> badLayout = good;
    badLayout[81] = 2;
    rechecksum(badLayout);
    EXPECT_NE(error(badLayout).find("header: encoding: SH layout (bits 8 and up): expected 0 (all coefficients) or 1 (ZH3), got 2"), std::string::npos)
        << error(badLayout);
    std::vector<std::uint8_t> lowOrder = good;
    lowOrder[16] = 2; // the header's order
    rechecksum(lowOrder);
    EXPECT_NE(error(lowOrder).find("header: encoding: the ZH3 layout needs SH order 3, got order 2"), std::string::npos) << error(lowOrder);
    lattice::ProbeField plain = sampleField();
    plain.shLayout = lattice::ShLayout::Zh3;
    EXPECT_THROW(lattice::applyEncoding(plain), InvalidArgument) << "ZH3 needs Half or HalfD8";
    EXPECT_THROW(lattice::serializeProbeFile(plain), InvalidArgument);
    EXPECT_STREQ(lattice::shLayoutName(lattice::ShLayout::Zh3), "zh3");
}

// Q8D8 (docs/probe-format.md "Encodings"): the SH as 8-bit codes of each coefficient's ratio to
// its probe's own L0, a power-of-two scale per brick, coefficient and channel. Each coefficient
// is within half a code step of the exact one, a step being at most 2 × the brick's largest
// ratio / 127 of the probe's own L0: so a probe 10⁶ times darker than its neighbour keeps its
// relative precision. L0 and the gradients are Half's, the distances HalfD8's; the file gives
// back what applyEncoding left and rewrites byte for byte, with ZH3 too; bad scales and codes
// are refused by name.
TEST(ProbeFile, RatioEncodingKeepsEachProbesOwnPrecision) {
    lattice::ProbeField f = sampleField();
    SplitMix64 rng(12);
    const std::size_t probes = f.probeCapacity();
    for (std::size_t i = 0; i < probes; ++i) {
        const double brightness = std::pow(10.0, -6.0 * double(i % 2)); // every other probe a million times darker
        for (int k = 0; k < 27; ++k)
            f.sh[i * 27 + std::size_t(k)] = float(brightness * (k < 3 ? 1 + rng.uniform() : (k < 12 ? 1.7 : 2.2) * (2 * rng.uniform() - 1)));
    }
    lattice::ProbeField q = f, half = f, d8 = f;
    q.encoding = lattice::Encoding::Q8D8;
    half.encoding = lattice::Encoding::Half;
    d8.encoding = lattice::Encoding::HalfD8;
    for (lattice::ProbeField* g : {&q, &half, &d8}) lattice::applyEncoding(*g);
    EXPECT_EQ(q.gradients, half.gradients) << "gradients as Half";
    EXPECT_EQ(q.distances, d8.distances) << "distances as HalfD8";
    for (std::size_t b = 0; b < probes / lattice::kProbesPerBrick; ++b)
        for (int k = 1; k < 9; ++k)
            for (int ch = 0; ch < 3; ++ch) {
                double largest = 0; // the brick's largest ratio to the decoded L0
                for (std::size_t i = b * lattice::kProbesPerBrick; i < (b + 1) * lattice::kProbesPerBrick; ++i)
                    largest = std::max(largest, std::abs(double(f.sh[i * 27 + std::size_t(3 * k + ch)]) / double(q.sh[i * 27 + std::size_t(ch)])));
                for (std::size_t i = b * lattice::kProbesPerBrick; i < (b + 1) * lattice::kProbesPerBrick; ++i) {
                    const double l0 = q.sh[i * 27 + std::size_t(ch)];
                    ASSERT_EQ(q.sh[i * 27 + std::size_t(ch)], half.sh[i * 27 + std::size_t(ch)]) << "L0 is Half's, probe " << i;
                    const double exact = f.sh[i * 27 + std::size_t(3 * k + ch)], got = q.sh[i * 27 + std::size_t(3 * k + ch)];
                    // Half a step of 2 × largest / 127 (the power of two above the largest), plus
                    // float rounding of the decode (3 roundings).
                    ASSERT_LE(std::abs(got - exact), (largest / 127 + 1e-6) * l0) << "probe " << i << " coefficient " << k << " channel " << ch;
                }
            }
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(q), d8Bytes = lattice::serializeProbeFile(d8);
    const std::size_t bricks = probes / lattice::kProbesPerBrick;
    EXPECT_EQ(d8Bytes.size() - bytes.size(), 2 * probes * 24 - probes * 24 - bricks * 24) << "a byte a ratio and one a brick's scale, for two";
    const lattice::ProbeField back = lattice::parseProbeFile(bytes, "q8.nprobe");
    EXPECT_EQ(back.encoding, lattice::Encoding::Q8D8);
    EXPECT_EQ(back.sh, q.sh) << "the file gives back what applyEncoding left";
    EXPECT_EQ(lattice::serializeProbeFile(back), bytes) << "a rewrite is byte for byte";
    lattice::ProbeField twice = q;
    lattice::applyEncoding(twice);
    EXPECT_EQ(twice.sh, q.sh) << "rounding a rounded field changes nothing";
    lattice::ProbeField z = f; // with ZH3: 4 ratio rows
    z.encoding = lattice::Encoding::Q8D8;
    z.shLayout = lattice::ShLayout::Zh3;
    lattice::applyEncoding(z);
    const std::vector<std::uint8_t> zBytes = lattice::serializeProbeFile(z);
    const lattice::ProbeField zBack = lattice::parseProbeFile(zBytes, "zh3-q8.nprobe");
    EXPECT_EQ(zBack.sh, z.sh);
    EXPECT_EQ(zBack.gradients, z.gradients);
    EXPECT_EQ(lattice::serializeProbeFile(zBack), zBytes) << "zh3-q8-d8 rewrites byte for byte";
    EXPECT_STREQ(lattice::encodingName(lattice::Encoding::Q8D8), "q8-d8");

    // Brick 0's first scale exponent follows the header, brick table, coordinates, parameters
    // and the L0 section (a scale and 3 halves a probe); its first code 24 bytes later.
    const std::size_t exponent = 84 + 4 * 4 + 2 * 12 + q.bakeParameters.size() + 4 + 2 * 3 * probes;
    std::vector<std::uint8_t> badScale = bytes;
    badScale[exponent] = std::uint8_t(-127);
    rechecksum(badScale);
    EXPECT_NE(error(badScale).find("bad.nprobe: sh coefficients: brick 0: ratio scale exponent: expected -126 to 127, or -128 for none, got -127"), std::string::npos)
        << error(badScale);
    std::vector<std::uint8_t> badCode = bytes;
    badCode[exponent + 24] = 0x80;
    rechecksum(badCode);
    EXPECT_NE(error(badCode).find("sh coefficients: brick 0: ratio code: expected -127 to 127, got -128"), std::string::npos) << error(badCode);
}
