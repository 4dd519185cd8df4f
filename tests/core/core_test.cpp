// nimbus::core: the binary encoding and checksum of nimbus files, atomic output, frames and
// direction samplers, the random-number generator — each against what it promises.
#include "test_data.h"

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/fast_exp.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/limits.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

using namespace nimbus;

// The published FNV-1a 64 test vectors (Fowler, Noll, Vo): "" and "a".
TEST(Checksum, MatchesTheFnv1aTestVectors) {
    EXPECT_EQ(fnv1a64(nullptr, 0), 0xcbf29ce484222325ull);
    const std::uint8_t a = 'a';
    EXPECT_EQ(fnv1a64(&a, 1), 0xaf63dc4c8601ec8cull);
}

// Little-endian whatever the host: the bytes are spelled out, and read back to the same bits.
TEST(BinaryIo, WritesLittleEndianAndReadsBack) {
    ByteWriter w("NIMBUSXX");
    w.put(std::uint32_t(0x01020304u));
    w.put(std::int32_t(-2));
    w.put(1.5f);
    w.put(-0.0);
    w.put(std::uint64_t(0x1122334455667788ull));
    const std::vector<std::uint8_t>& b = w.bytes();
    ASSERT_EQ(b.size(), 8u + 4 + 4 + 4 + 8 + 8);
    EXPECT_EQ(std::vector<std::uint8_t>(b.begin() + 8, b.begin() + 12), (std::vector<std::uint8_t>{4, 3, 2, 1}));
    EXPECT_EQ(std::vector<std::uint8_t>(b.begin() + 12, b.begin() + 16), (std::vector<std::uint8_t>{0xfe, 0xff, 0xff, 0xff}));
    EXPECT_EQ(std::vector<std::uint8_t>(b.begin() + 16, b.begin() + 20), (std::vector<std::uint8_t>{0, 0, 0xc0, 0x3f})); // 1.5f
    EXPECT_EQ(b[27], 0x80); // the sign bit of −0.0, last byte
    w.appendChecksum();
    const std::vector<std::uint8_t> bytes = w.take();
    ByteReader r(bytes, "x.bin");
    r.requireMagic("NIMBUSXX", "a test file");
    EXPECT_EQ(r.get<std::uint32_t>("header"), 0x01020304u);
    EXPECT_EQ(r.get<std::int32_t>("header"), -2);
    EXPECT_EQ(r.get<float>("header"), 1.5f);
    const double z = r.get<double>("header");
    EXPECT_EQ(z, 0.0);
    EXPECT_TRUE(std::signbit(z));
    EXPECT_EQ(r.get<std::uint64_t>("header"), 0x1122334455667788ull);
    EXPECT_TRUE(r.checksumMatches());
}

// Every failure names the file and the section; nothing is read past the end.
TEST(BinaryIo, ErrorsNameTheFileAndTheSection) {
    ByteWriter w("NIMBUSXX");
    w.put(std::uint32_t(7));
    w.appendChecksum();
    std::vector<std::uint8_t> bytes = w.take();
    auto message = [](auto&& f) {
        try {
            f();
        } catch (const FileError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    ByteReader r(bytes, "x.bin");
    EXPECT_NE(message([&] { r.requireMagic("NIMBUSYY", "a Y file"); }).find("x.bin: magic: expected NIMBUSYY (a Y file)"), std::string::npos);
    r.seek(8);
    (void)r.get<std::uint32_t>("header");
    (void)r.get<std::uint64_t>("checksum");
    const std::string past = message([&] { (void)r.get<float>("sh coefficients"); });
    EXPECT_NE(past.find("x.bin: sh coefficients: truncated"), std::string::npos) << past;
    bytes[9] ^= 1;
    EXPECT_FALSE(ByteReader(bytes, "x.bin").checksumMatches());
    const std::string size = message([&] { ByteReader(bytes, "x.bin").requireSizeAndChecksum(bytes.size() + 1, "a Y file"); });
    EXPECT_NE(size.find("size: expected"), std::string::npos) << size;
}

// All or nothing: the destination appears only on commit, an uncommitted temporary is
// removed, and a missing folder is refused before anything is written.
TEST(AtomicOutput, CommitsAllOrNothing) {
    const auto dir = test::scratchDir("core-atomic");
    const std::vector<std::uint8_t> data = {1, 2, 3};
    writeBytesAtomically(dir / "a.bin", data);
    EXPECT_EQ(readFileBytes(dir / "a.bin", "test"), data);
    {
        AtomicOutput out(dir / "b.bin");
        std::ofstream(out.path()) << "half";
        EXPECT_TRUE(std::filesystem::exists(out.path()));
    } // not committed
    EXPECT_FALSE(std::filesystem::exists(dir / "b.bin"));
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), std::filesystem::directory_iterator()), 1);
    EXPECT_THROW(writeBytesAtomically(dir / "no/such/c.bin", data), FileError);
    EXPECT_THROW(readFileBytes(dir / "missing.bin", "test"), FileError);
    std::filesystem::remove_all(dir);
}

// Frames are orthonormal and right-handed for every z, at the poles and on the seam of
// Duff et al.'s construction (z.z = ±0) too; fromZX keeps x in the plane of the hint.
TEST(Frame, OrthonormalRightHandedEverywhere) {
    constexpr double kTol = 1e-12; // a few ulps of unit vectors
    std::vector<glm::dvec3> zs = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {1, 0, -0.0}, {0.6, 0.8, 0.0}};
    SplitMix64 rng(3);
    for (int i = 0; i < 200; ++i) zs.push_back(uniformSphereDirection(rng));
    for (const glm::dvec3& z : zs) {
        const Frame f = Frame::fromZ(z);
        EXPECT_NEAR(glm::length(f.x), 1.0, kTol);
        EXPECT_NEAR(glm::length(f.y), 1.0, kTol);
        EXPECT_NEAR(glm::dot(f.x, f.y), 0.0, kTol);
        EXPECT_NEAR(glm::dot(f.x, f.z), 0.0, kTol);
        EXPECT_NEAR(glm::dot(glm::cross(f.x, f.y), z), 1.0, kTol) << z.x << " " << z.y << " " << z.z;
        const glm::dvec3 v(0.3, -0.5, 0.8);
        EXPECT_NEAR(glm::length(f.toLocal(f.toWorld(v)) - v), 0.0, kTol);
    }
    const Frame a = Frame::fromZX(glm::dvec3(0, 0, 1), glm::dvec3(1, 1, 5));
    EXPECT_NEAR(glm::length(a.x - glm::normalize(glm::dvec3(1, 1, 0))), 0.0, kTol);
    EXPECT_NEAR(glm::dot(glm::cross(a.x, a.y), a.z), 1.0, kTol);
}

// The samplers against their densities' moments, with N = 200,000 draws: the standard error
// of a mean of values in [−1, 1] is below 1/√N ≈ 0.0022, so 0.01 is over four of them.
TEST(Sampling, MomentsMatchTheirDensities) {
    constexpr int kN = 200000;
    constexpr double kTol = 0.01;
    SplitMix64 rng(11);
    const glm::dvec3 n = glm::normalize(glm::dvec3(0.2, -0.7, 0.4));
    glm::dvec3 sphereMean(0.0);
    double cosMean = 0.0, cos2Mean = 0.0, coneMin = 1.0, coneMean = 0.0;
    const double cosMax = std::cos(0.3);
    for (int i = 0; i < kN; ++i) {
        sphereMean += uniformSphereDirection(rng) / double(kN);
        const glm::dvec3 c = cosineHemisphereDirection(n, rng);
        const double ct = glm::dot(c, n);
        ASSERT_GE(ct, -1e-12);
        cosMean += ct / kN;        // E[cos θ] = 2/3 under cos θ / π
        cos2Mean += ct * ct / kN;  // E[cos² θ] = 1/2
        const double k = glm::dot(uniformConeDirection(n, cosMax, rng), n);
        coneMin = std::min(coneMin, k);
        coneMean += k / kN;        // cos θ uniform in [cosMax, 1]
    }
    EXPECT_NEAR(glm::length(sphereMean), 0.0, kTol);
    EXPECT_NEAR(cosMean, 2.0 / 3.0, kTol);
    EXPECT_NEAR(cos2Mean, 0.5, kTol);
    EXPECT_GE(coneMin, cosMax - 1e-12);
    EXPECT_NEAR(coneMean, 0.5 * (1.0 + cosMax), kTol * (1.0 - cosMax));
    // The Fibonacci cap: every direction inside the cap, equal solid angle per direction
    // (so the mean of cos θ is the cap's, (1 + cos β) / 2, to O(1/n²)).
    std::vector<glm::dvec3> cap;
    fibonacciCapDirections(1000, 0.5, 0.7, cap);
    double capMean = 0.0;
    for (const glm::dvec3& d : cap) {
        EXPECT_GE(d.z, 0.5 - 1e-12);
        capMean += d.z / 1000.0;
    }
    EXPECT_NEAR(capMean, 0.75, 1e-6);
}

// The generator is the same sequence everywhere (the reference values of SplitMix64 from
// seed 0, Vigna's splitmix64.c) and streams do not depend on the order they are made in.
TEST(Random, SplitMix64IsTheReferenceSequence) {
    SplitMix64 r(0);
    EXPECT_EQ(r.next(), 0xe220a8397b1dcdafull);
    EXPECT_EQ(r.next(), 0x6e789e6aa1b965f4ull);
    EXPECT_EQ(streamSeed(5, 3), streamSeed(5, 3));
    EXPECT_NE(streamSeed(5, 3), streamSeed(5, 4));
}

// The limits the rest of nimbus sizes buffers by (compile-time in limits.h; restated so a
// change of any of them is a visible decision).
TEST(Limits, AreTheDocumentedOnes) {
    EXPECT_EQ(kMaxFileOrder, 8);
    EXPECT_EQ(kMaxRuntimeCoefficients, 64);
    EXPECT_EQ(kMaxZyzOrder, 16);
    EXPECT_EQ(kMaxShOrder, 4096);
}

// The camera frame exists for every view direction, straight up and down included, and is
// refused for a camera whose eye is its target.
TEST(Frame, LookAtHasAFrameForEveryViewDirection) {
    constexpr double kTol = 1e-12;
    for (const glm::dvec3 target : {glm::dvec3(0, 5, 0), glm::dvec3(0, -5, 0), glm::dvec3(3, 0, 1), glm::dvec3(1e-9, 7, 0)}) {
        const ViewFrame v = lookAt(glm::dvec3(0.0), target, "test");
        EXPECT_NEAR(glm::length(v.right), 1.0, kTol);
        EXPECT_NEAR(glm::length(v.up), 1.0, kTol);
        EXPECT_NEAR(glm::dot(v.right, v.forward), 0.0, kTol);
        EXPECT_NEAR(glm::dot(v.up, v.forward), 0.0, kTol);
        EXPECT_NEAR(glm::dot(glm::normalize(target), v.forward), 1.0, kTol);
    }
    const ViewFrame level = lookAt(glm::dvec3(0.0), glm::dvec3(0, 0, -1), "test"); // up stays +Y
    EXPECT_NEAR(level.up.y, 1.0, kTol);
    EXPECT_THROW(lookAt(glm::dvec3(1.0), glm::dvec3(1.0), "test"), InvalidArgument);
    EXPECT_THROW(lookAt(glm::dvec3(0.0), glm::dvec3(1e308, 1e308, 0.0) * 10.0, "test"), InvalidArgument);
}

// expNegative against the correctly rounded e^{−t} (double exp, rounded to float): at most
// kUlp = 2 units in the last place over 10⁶ arguments spread evenly over [0, 87] and 10⁶ spread
// logarithmically over [1e-8, 1] (where optical depths of thin voxels fall), exact at 0,
// non-increasing (the sweep's weights stay a convex combination only if e^{−τ} never exceeds
// the exact value by more than rounding), and at the extremes 0 from 87 on, 0 at infinity,
// finite at NaN.
TEST(FastExp, WithinTwoUlpOfTheCorrectlyRoundedValue) {
    constexpr std::int64_t kUlp = 2;
    auto ulps = [](float a, float b) {
        std::int32_t ia = 0, ib = 0;
        std::memcpy(&ia, &a, sizeof a);
        std::memcpy(&ib, &b, sizeof b);
        return std::abs(std::int64_t(ia) - std::int64_t(ib));
    };
    std::int64_t worst = 0;
    float previous = 2.0f;
    bool monotone = true;
    constexpr int kCount = 1000000;
    for (int i = 0; i < kCount; ++i) {
        const float t = 87.0f * float(i) / float(kCount);
        const float e = expNegative(t);
        worst = std::max(worst, ulps(e, float(std::exp(-double(t)))));
        monotone = monotone && e <= previous;
        previous = e;
    }
    for (int i = 0; i < kCount; ++i) {
        const float t = float(std::pow(10.0, -8.0 + 8.0 * double(i) / kCount));
        worst = std::max(worst, ulps(expNegative(t), float(std::exp(-double(t)))));
    }
    EXPECT_LE(worst, kUlp);
    EXPECT_TRUE(monotone);
    EXPECT_EQ(expNegative(0.0f), 1.0f);
    EXPECT_EQ(expNegative(87.0f), 0.0f);
    EXPECT_EQ(expNegative(std::numeric_limits<float>::infinity()), 0.0f);
    EXPECT_EQ(expNegative(-1.0f), 1.0f);
    EXPECT_TRUE(std::isfinite(expNegative(std::numeric_limits<float>::quiet_NaN())));
    std::printf("expNegative: worst %lld ulp\n", static_cast<long long>(worst));
}
