#include <nimbus/lattice/probe_field.h>

#include <nimbus/core/binary_io.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/half.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace nimbus::lattice {

namespace {

constexpr char kMagic[8] = {'N', 'I', 'M', 'B', 'U', 'S', 'P', 'R'};
constexpr std::uint32_t kVersion = 9;          // newest: version 8 with its values encoded (Encoding), levels' span and edges optional
constexpr std::uint32_t kVersionSpanCells = 8; // version 7 with finer levels spanning level 0's cells, edges optional
constexpr std::uint32_t kVersionEdges = 7;     // version 6 plus shadow-edge distances, area lights optional
constexpr std::uint32_t kVersionAreaLights = 6; // version 5 plus sphere and rect runtime lights, the sky layer optional
constexpr std::uint32_t kVersionSky = 5;        // version 4 plus the sky layer (required)
constexpr std::uint32_t kVersionNoSky = 4;      // version 3 with 3×3 distance bins a face, any levels
constexpr std::uint32_t kVersionLegacyBins = 3; // version 2 plus finer levels (2×2 distance bins)
constexpr std::uint32_t kVersionNoLevels = 2;   // version 1 plus the runtime lights
constexpr std::uint32_t kVersionNoLayers = 1; // neither: what such a field is written as
constexpr std::uint32_t kFlagGradients = 1u << 0;
constexpr std::uint32_t kFlagDistances = 1u << 1;
constexpr std::uint32_t kFlagSky = 1u << 2; // versions 5 to 8
constexpr std::uint32_t kFlagEdges = 1u << 3; // version 7, where it is required, and 8
constexpr std::uint32_t kFlagLevelsSpanCells = 1u << 4; // version 8, where it is required, and 9
// A light's type in the file: RuntimeLightType, and 5 for a two-sided rect (version 6).
constexpr std::uint32_t kFileRectTwoSided = 5;

constexpr int kMaxDim = kMaxLatticeDim; // nimbus/core/limits.h
constexpr double kMaxLatticeExtent = 1e30; // [m], far inside float range (3.4e38)
constexpr std::uint32_t kHeaderBytes = 8 + 4 * 4 + 8 * 4 + 4 * 3 + 4 * 3;
constexpr std::uint32_t kHeaderBytesEncoded = kHeaderBytes + 4; // version 9: and the encoding

// Half: the power-of-two scale of a section (Encoding): its largest magnitude lands in
// [2¹⁴, 2¹⁵), or 1 for a section of zeros.
float halfScale(std::span<const float> values) {
    float largest = 0.0f;
    for (const float v : values) largest = std::max(largest, std::abs(v));
    if (!(largest > 0.0f)) return 1.0f;
    // A hair above the largest (2⁻²⁰): a section whose top value was rounded to exactly 2¹⁴
    // times its scale, and came back a rounding below it (a ZH3 row rebuilt and projected
    // again), keeps its scale, so that a rewrite is byte for byte.
    return std::ldexp(1.0f, std::clamp(std::ilogb(double(largest) * (1.0 + 0x1p-20)) - 14, -126, 127));
}
// A value as a half of `scale`, rounded to nearest, at most 32752 (the largest half below 2¹⁵)
// in magnitude: the top of the section cannot round up into the next power of two, so that
// a rounded section keeps its scale and rounds to itself.
std::uint16_t toHalf(float v, float scale) {
    std::uint16_t h = floatToHalf(v / scale);
    if ((h & 0x7fffu) > 0x77ffu) h = std::uint16_t((h & 0x8000u) | 0x77ffu);
    return h;
}
void putSection(ByteWriter& w, std::span<const float> values, Encoding e) {
    if (e == Encoding::Float32 || values.empty()) {
        for (const float v : values) w.put(v);
        return;
    }
    const float scale = halfScale(values);
    w.put(scale);
    for (const float v : values) w.put(toHalf(v, scale));
}
// `n` values of a section into `out`, as encoded; Half's scale must be a power of two.
bool readSection(CheckedReader& r, Array<float>& out, std::size_t n, const char* section, Encoding e) {
    if (e == Encoding::Float32) return r.floats(out, n, section);
    if (n == 0) {
        out.clear();
        return r.ok();
    }
    const float scale = r.get<float>(section);
    int exponent = 0;
    if (r && !(std::isfinite(scale) && scale > 0.0f && std::frexp(scale, &exponent) == 0.5f && exponent >= -125))
        return r.fail(std::string(section) + ": scale: expected a power of two from 2^-126 to 2^127, got " + formatNumber(double(scale)));
    if (n > std::numeric_limits<std::size_t>::max() / 2)
        return r.fail(std::string(section) + ": truncated (expected " + std::to_string(n) + " half values at offset " + std::to_string(r.position()) + ")");
    if (!r.need(2 * n, section)) return false;
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = halfToFloat(r.get<std::uint16_t>(section)) * scale;
    return true;
}
void roundSection(std::span<float> values, Encoding e) {
    if (e == Encoding::Float32 || values.empty()) return;
    const float scale = halfScale(values);
    for (float& v : values) v = halfToFloat(toHalf(v, scale)) * scale;
}

// ShLayout::Zh3: per probe, rows 0…3 (L0, L1) of the nine and one zonal row z (the header).
constexpr int kZh3Rows = 5;
constexpr double kLuminance[3] = {0.2126, 0.7152, 0.0722}; // Rec. 709
// The probe's luminance-weighted L1 direction from its rows `sh` ([coefficient][channel], the
// field's convention: Y₁₋₁ ∝ −y, Y₁₀ ∝ z, Y₁₁ ∝ −x, nimbus/sh/basis.h), or +Y without one.
glm::dvec3 zh3Axis(const float* sh) {
    glm::dvec3 a(0.0);
    for (int ch = 0; ch < 3; ++ch) a += kLuminance[ch] * glm::dvec3(-double(sh[9 + ch]), -double(sh[3 + ch]), double(sh[6 + ch]));
    const double len = glm::length(a);
    return len > 0.0 && std::isfinite(len) ? a / len : glm::dvec3(0.0, 1.0, 0.0);
}
// √(4π/5) Y₂ₘ(d), m = −2…2: the L2 coefficients of the unit zonal lobe along d (their squares
// sum to 1, the addition theorem).
void zonalRow(const glm::dvec3& d, double out[5]) {
    const double k = std::sqrt(4.0 * kPi / 5.0);
    out[0] = k * 1.092548430592079 * d.x * d.y;
    out[1] = k * -1.092548430592079 * d.y * d.z;
    out[2] = k * 0.315391565252520 * (3.0 * d.z * d.z - 1.0);
    out[3] = k * -1.092548430592079 * d.x * d.z;
    out[4] = k * 0.546274215296040 * (d.x * d.x - d.y * d.y);
}
// An SH-shaped section (`width` values per coefficient and probe: 3 for SH and sky, 9 for
// gradients) in ZH3 rows, each probe's axis taken from `axes` (its SH, 27 values a probe).
std::vector<float> packZh3(std::span<const float> values, std::span<const float> axes, int width) {
    const std::size_t probes = values.size() / std::size_t(9 * width);
    std::vector<float> out(probes * std::size_t(kZh3Rows * width));
    for (std::size_t i = 0; i < probes; ++i) {
        const float* in = values.data() + i * std::size_t(9 * width);
        float* o = out.data() + i * std::size_t(kZh3Rows * width);
        for (int j = 0; j < 4 * width; ++j) o[j] = in[j]; // L0 and L1
        double y[5];
        zonalRow(zh3Axis(axes.data() + i * 27), y);
        for (int j = 0; j < width; ++j) {
            double z = 0.0;
            for (int m = 0; m < 5; ++m) z += y[m] * double(in[(4 + m) * width + j]);
            o[4 * width + j] = float(z);
        }
    }
    return out;
}
// packZh3 back: the nine rows from the five, the L2 band as z along each probe's axis, taken
// from `axes`, or (null) from `out` itself, whose rows 0…3 are then in place.
void unpackZh3(std::span<const float> packed, Array<float>& out, int width, const Array<float>* axes) {
    const std::size_t probes = packed.size() / std::size_t(kZh3Rows * width);
    out.resize(probes * std::size_t(9 * width));
    for (std::size_t i = 0; i < probes; ++i) {
        const float* in = packed.data() + i * std::size_t(kZh3Rows * width);
        float* o = out.data() + i * std::size_t(9 * width);
        for (int j = 0; j < 4 * width; ++j) o[j] = in[j]; // L0 and L1
        double y[5];
        zonalRow(zh3Axis((axes ? axes->data() : out.data()) + i * 27), y);
        for (int m = 0; m < 5; ++m)
            for (int j = 0; j < width; ++j) o[(4 + m) * width + j] = float(y[m] * double(in[4 * width + j]));
    }
}
// Q8D8's SH and sky sections (Encoding): per probe and channel the L0 row as a Half section,
// the other rows as 8-bit codes of their ratio to that probe's decoded L0, a power-of-two
// scale per brick, row and channel (its exponent a byte, kZeroRatioScale for a scale of 0).
constexpr int kRatioSteps = 127;
constexpr int kZeroRatioScale = -128;
constexpr int kMinRatioExponent = -126, kMaxRatioExponent = 127;
bool ratioSections(Encoding e) { return e == Encoding::Q8D8; }
float ratioValue(int code, int exponent, float l0) {
    return exponent == kZeroRatioScale ? 0.0f : float(code) * (std::ldexp(1.0f, exponent) / float(kRatioSteps)) * l0;
}
struct Ratios {
    std::vector<float> l0;            // probes × 3, decoded
    std::vector<std::int8_t> exponents; // per brick, (rows − 1) × 3
    std::vector<std::int8_t> codes;     // per probe, (rows − 1) × 3
};
// `values` (probes × rows × 3, probes a multiple of a brick's) as Q8D8 holds them. Each scale
// is the smallest power of two at least a hair (2⁻¹⁶) below the largest ratio's magnitude: so
// the brick's largest code is at least 64, and a decoded brick, whose ratios come back within
// a rounding of code × scale / 127, gets the same scale and codes again (a rewrite is byte for
// byte). A probe without a positive L0 has ratios 0.
Ratios encodeRatios(std::span<const float> values, int rows) {
    const std::size_t probes = values.size() / std::size_t(rows * 3), per = std::size_t(rows - 1) * 3;
    Ratios q;
    q.l0.resize(probes * 3);
    for (std::size_t i = 0; i < probes; ++i)
        for (int ch = 0; ch < 3; ++ch) q.l0[i * 3 + std::size_t(ch)] = values[i * std::size_t(rows * 3) + std::size_t(ch)];
    roundSection(q.l0, Encoding::Half);
    const auto ratio = [&](std::size_t i, std::size_t j) {
        const double l0 = double(q.l0[i * 3 + j % 3]), r = double(values[i * std::size_t(rows * 3) + 3 + j]) / l0;
        return l0 > 0.0 && std::abs(r) <= std::numeric_limits<double>::max() ? r : 0.0;
    };
    q.exponents.resize(probes / kProbesPerBrick * per);
    q.codes.resize(probes * per);
    for (std::size_t b = 0; b < probes / kProbesPerBrick; ++b)
        for (std::size_t j = 0; j < per; ++j) {
            double largest = 0.0;
            for (std::size_t i = b * kProbesPerBrick; i < (b + 1) * kProbesPerBrick; ++i) largest = std::max(largest, std::abs(ratio(i, j)));
            int e = kZeroRatioScale;
            if (largest > 0.0) {
                const double target = largest * (1.0 - 0x1p-16);
                e = std::ilogb(target);
                if (std::ldexp(1.0, e) < target) ++e;
                e = std::clamp(e, kMinRatioExponent, kMaxRatioExponent);
            }
            q.exponents[b * per + j] = std::int8_t(e);
            for (std::size_t i = b * kProbesPerBrick; i < (b + 1) * kProbesPerBrick; ++i) {
                const double code = e == kZeroRatioScale ? 0.0 : std::nearbyint(ratio(i, j) / std::ldexp(1.0, e) * kRatioSteps);
                q.codes[i * per + j] = std::int8_t(std::clamp(code, double(-kRatioSteps), double(kRatioSteps)));
            }
        }
    return q;
}
void decodeRatios(const Ratios& q, int rows, std::span<float> out) {
    const std::size_t probes = q.l0.size() / 3, per = std::size_t(rows - 1) * 3;
    for (std::size_t i = 0; i < probes; ++i) {
        float* o = out.data() + i * std::size_t(rows * 3);
        for (int ch = 0; ch < 3; ++ch) o[ch] = q.l0[i * 3 + std::size_t(ch)];
        const std::size_t b = i / kProbesPerBrick;
        for (std::size_t j = 0; j < per; ++j) o[3 + j] = ratioValue(q.codes[i * per + j], q.exponents[b * per + j], q.l0[i * 3 + j % 3]);
    }
}
void putRatioSection(ByteWriter& w, std::span<const float> values, int rows) {
    if (values.empty()) return;
    const Ratios q = encodeRatios(values, rows);
    putSection(w, q.l0, Encoding::Half);
    const std::size_t per = std::size_t(rows - 1) * 3, bricks = q.l0.size() / 3 / kProbesPerBrick; // (order 1: L0 alone)
    for (std::size_t b = 0; b < bricks; ++b) {
        for (std::size_t j = 0; j < per; ++j) w.put(std::uint8_t(q.exponents[b * per + j])); // two's complement
        for (std::size_t k = b * kProbesPerBrick * per; k < (b + 1) * kProbesPerBrick * per; ++k) w.put(std::uint8_t(q.codes[k]));
    }
}
bool readRatioSection(CheckedReader& r, Array<float>& out, std::size_t probes, int rows, const char* section) {
    if (probes == 0) {
        out.clear();
        return r.ok();
    }
    Ratios q;
    Array<float> l0;
    if (!readSection(r, l0, probes * 3, section, Encoding::Half)) return false;
    q.l0.assign(l0.begin(), l0.end());
    const std::size_t per = std::size_t(rows - 1) * 3, bricks = probes / kProbesPerBrick;
    if (!r.need(bricks * per * (1 + kProbesPerBrick), section)) return false;
    q.exponents.resize(bricks * per);
    q.codes.resize(probes * per);
    for (std::size_t b = 0; b < bricks; ++b) {
        for (std::size_t j = 0; j < per; ++j) {
            const int e = std::int8_t(r.get<std::uint8_t>(section));
            if (e != kZeroRatioScale && (e < kMinRatioExponent || e > kMaxRatioExponent))
                return r.fail(std::string(section) + ": brick " + std::to_string(b) + ": ratio scale exponent: expected -126 to 127, or -128 for none, got " +
                              std::to_string(e));
            q.exponents[b * per + j] = std::int8_t(e);
        }
        for (std::size_t k = b * kProbesPerBrick * per; k < (b + 1) * kProbesPerBrick * per; ++k) {
            const int c = std::int8_t(r.get<std::uint8_t>(section));
            if (c < -kRatioSteps) return r.fail(std::string(section) + ": brick " + std::to_string(b) + ": ratio code: expected -127 to 127, got " + std::to_string(c));
            q.codes[k] = std::int8_t(c);
        }
    }
    out.resize(probes * std::size_t(rows * 3));
    decodeRatios(q, rows, out);
    return true;
}

// Zh3 is for order-3 fields stored in Half or HalfD8 (ShLayout).
void checkLayout(const ProbeField& f, const char* what) {
    if (f.shLayout == ShLayout::Zh3 && (f.order != 3 || f.encoding == Encoding::Float32))
        NIMBUS_THROW(InvalidArgument(std::string(what) + ": the ZH3 layout: expected an order-3 field with the f16, f16-d8 or q8-d8 encoding, got order " +
                                     std::to_string(f.order) + " with " + encodingName(f.encoding)));
}

// HalfD8's distance statistics (Encoding): per bin (μ, μ₂) as μ in [0, 2s] and σ in [0, s],
// 255 steps each, s the level's spacing; μ₂ = μ² + σ² back.
constexpr float kDistanceSteps = 255.0f;
std::uint8_t distanceCode(float v, float range) {
    const float steps = std::nearbyint(v / range * kDistanceSteps);
    return steps >= kDistanceSteps ? std::uint8_t(255) : steps > 0.0f ? std::uint8_t(steps) : std::uint8_t(0); // NaN: 0, never undefined
}
void encodeMoments(float mean, float meanSquare, float spacing, std::uint8_t& meanCode, std::uint8_t& deviationCode) {
    meanCode = distanceCode(mean, 2.0f * spacing);
    deviationCode = distanceCode(std::sqrt(std::max(meanSquare - mean * mean, 0.0f)), spacing);
}
void decodeMoments(std::uint8_t meanCode, std::uint8_t deviationCode, float spacing, float& mean, float& meanSquare) {
    mean = float(meanCode) * (2.0f * spacing / kDistanceSteps);
    const float deviation = float(deviationCode) * (spacing / kDistanceSteps);
    meanSquare = mean * mean + deviation * deviation;
}
bool compactDistances(Encoding e) { return e == Encoding::HalfD8 || e == Encoding::Q8D8; }
void putDistances(ByteWriter& w, std::span<const float> distances, double spacing, Encoding e) {
    if (!compactDistances(e)) return putSection(w, distances, e);
    for (std::size_t i = 0; i + 1 < distances.size(); i += 2) {
        std::uint8_t m = 0, d = 0;
        encodeMoments(distances[i], distances[i + 1], float(spacing), m, d);
        w.put(m);
        w.put(d);
    }
}
bool readDistances(CheckedReader& r, Array<float>& out, std::size_t n, const char* section, double spacing, Encoding e) {
    if (!compactDistances(e)) return readSection(r, out, n, section, e);
    if (!r.need(n, section)) return false; // one byte a value
    out.resize(n);
    for (std::size_t i = 0; i + 1 < n; i += 2) {
        const std::uint8_t m = r.get<std::uint8_t>(section), d = r.get<std::uint8_t>(section);
        decodeMoments(m, d, float(spacing), out[i], out[i + 1]);
    }
    return true;
}
void roundDistances(Array<float>& distances, double spacing, Encoding e) {
    if (!compactDistances(e)) return roundSection(std::span<float>(distances), e);
    for (std::size_t i = 0; i + 1 < distances.size(); i += 2) {
        std::uint8_t m = 0, d = 0;
        encodeMoments(distances[i], distances[i + 1], float(spacing), m, d);
        decodeMoments(m, d, float(spacing), distances[i], distances[i + 1]);
    }
}

} // namespace

void ProbeField::allocate(std::span<const glm::ivec3> allocated) {
    const glm::ivec3 bd = layout.brickDims();
    brickTable.assign(std::size_t(bd.x) * std::size_t(bd.y) * std::size_t(bd.z), -1);
    bricks.assign(allocated.begin(), allocated.end());
    for (std::size_t s = 0; s < bricks.size(); ++s) {
        const glm::ivec3 b = bricks[s];
        brickTable[LatticeLayout::brickIndex(b, bd)] = std::int32_t(s);
    }
    const std::size_t probes = probeCapacity();
    const std::size_t n = std::size_t(coefficientCount());
    sh.assign(probes * n * 3, 0.0f);
    gradients.assign(hasGradients ? probes * n * 9 : 0, 0.0f);
    flags.assign(probes, 0);
    offsets.assign(probes * 3, 0.0f);
    distances.assign(hasDistances ? probes * kDistanceBins * 2 : 0, 0.0f);
    visibility.assign(probes * runtimeLights.size(), 0.0f);
    edgeDistance.assign(hasEdgeDistances ? probes * runtimeLights.size() : 0, 0.0f);
    sky.assign(hasSky ? probes * n * 3 : 0, 0.0f);
}

std::int64_t ProbeField::probeIndex(const glm::ivec3& p) const {
    if (!layout.contains(p)) return -1;
    const glm::ivec3 bd = layout.brickDims();
    const glm::ivec3 b = p / kBrickSize, l = p % kBrickSize;
    const std::int32_t slot = brickTable[LatticeLayout::brickIndex(b, bd)];
    if (slot < 0) return -1;
    return std::int64_t(slot) * kProbesPerBrick + l.x + kBrickSize * (l.y + kBrickSize * l.z);
}

glm::ivec3 ProbeField::probeCoord(std::size_t index) const {
    const glm::ivec3 b = bricks[index / kProbesPerBrick];
    const int l = int(index % kProbesPerBrick);
    return b * kBrickSize + glm::ivec3(l % kBrickSize, (l / kBrickSize) % kBrickSize, l / (kBrickSize * kBrickSize));
}

std::size_t ProbeField::bytes() const {
    std::size_t b = sh.size() * 4 + gradients.size() * 4 + flags.size() + offsets.size() * 4 + distances.size() * 4 +
                    visibility.size() * 4 + edgeDistance.size() * 4 + sky.size() * 4 + brickTable.size() * 4 + bricks.size() * 12 + runtimeLights.size() * sizeof(RuntimeLight);
    for (const ProbeField& l : levels) b += l.bytes();
    return b;
}

LatticeLayout ProbeField::levelLayout(int k) const {
    LatticeLayout L = layout;
    L.spacing = layout.spacing / double(1 << k);
    if (levelsSpanCells && k >= 1) {
        L.origin = layout.origin - 0.5 * layout.spacing;
        L.dims = layout.dims * (1 << k) + 1;
    } else {
        L.dims = (layout.dims - 1) * (1 << k) + 1;
    }
    return L;
}

namespace {

// A direction's cube face and its coordinates on the face before the division by the major
// axis `m` (right u, up v; u/m and v/m lie in [−1, 1]): the bins compare, never divide.
int faceCoordinates(const glm::dvec3& d, double& u, double& v, double& m) {
    const double ax = std::abs(d.x), ay = std::abs(d.y), az = std::abs(d.z);
    if (!(std::max({ax, ay, az}) > 0.0)) { // zero or NaN: no direction, the centre of face 0
        u = v = 0.0;
        m = 1.0;
        return 0;
    }
    if (ax >= ay && ax >= az) {
        u = d.x >= 0 ? d.z : -d.z;
        v = d.y;
        m = ax;
        return d.x >= 0 ? 0 : 1;
    }
    if (ay >= az) {
        u = d.x;
        v = d.y >= 0 ? d.z : -d.z;
        m = ay;
        return d.y >= 0 ? 2 : 3;
    }
    u = d.z >= 0 ? -d.x : d.x;
    v = d.y;
    m = az;
    return d.z >= 0 ? 4 : 5;
}

// The direction through face coordinates (a, b) of `face` (faceCoordinates' inverse, unnormalised).
glm::dvec3 faceDirection(int face, double a, double b) {
    switch (face) {
    case 0: return {1.0, b, a};
    case 1: return {-1.0, b, -a};
    case 2: return {a, 1.0, b};
    case 3: return {a, -1.0, -b};
    case 4: return {-a, b, 1.0};
    default: return {a, b, -1.0};
    }
}

} // namespace

int distanceBin(const glm::dvec3& d) {
    static_assert(kDistanceBinsPerEdge == 3, "distanceBin compares against the thirds of a face");
    double u, v, m;
    const int face = faceCoordinates(d, u, v, m);
    // Thirds of the face: column 0 left of u/m = −1/3, 2 from +1/3; row 0 above v/m = +1/3
    // (the top row first), 2 from −1/3 down.
    const int col = int(3.0 * u >= -m) + int(3.0 * u >= m);
    const int row = int(3.0 * v <= m) + int(3.0 * v <= -m);
    return (face * 3 + row) * 3 + col;
}

int legacyDistanceBin(const glm::dvec3& d) {
    double u, v, m;
    const int face = faceCoordinates(d, u, v, m);
    return face * 4 + (v >= 0 ? 0 : 2) + (u >= 0 ? 1 : 0);
}

namespace {

// Versions 1–3 kept 2×2 quadrants a face: each of today's bins takes the mean of the moments
// of the quadrants its area covers (4×4 directions through it), so a middle bin averages two
// quadrants and the centre four.
void spreadLegacyDistances(Array<float>& distances, std::size_t probes) {
    static const std::vector<std::vector<int>> cover = [] {
        std::vector<std::vector<int>> c(kDistanceBins);
        constexpr int k = kDistanceBinsPerEdge, m = 4;
        for (int face = 0; face < 6; ++face)
            for (int row = 0; row < k; ++row)
                for (int col = 0; col < k; ++col)
                    for (int i = 0; i < m; ++i)
                        for (int j = 0; j < m; ++j) {
                            const double a = -1.0 + 2.0 * (col + (i + 0.5) / m) / k, b = 1.0 - 2.0 * (row + (j + 0.5) / m) / k;
                            c[std::size_t((face * k + row) * k + col)].push_back(legacyDistanceBin(faceDirection(face, a, b)));
                        }
        return c;
    }();
    Array<float> out(probes * kDistanceBins * 2);
    for (std::size_t i = 0; i < probes; ++i)
        for (int bin = 0; bin < kDistanceBins; ++bin) {
            double m1 = 0.0, m2 = 0.0;
            for (int old : cover[std::size_t(bin)]) {
                m1 += double(distances[(i * kLegacyDistanceBins + std::size_t(old)) * 2]);
                m2 += double(distances[(i * kLegacyDistanceBins + std::size_t(old)) * 2 + 1]);
            }
            const double count = double(cover[std::size_t(bin)].size());
            out[(i * kDistanceBins + std::size_t(bin)) * 2] = float(m1 / count);
            out[(i * kDistanceBins + std::size_t(bin)) * 2 + 1] = float(m2 / count);
        }
    distances = std::move(out);
}

} // namespace

std::vector<std::uint8_t> serializeProbeFile(const ProbeField& f) {
    checkLayout(f, "serializeProbeFile");
    ByteWriter w(std::string_view(kMagic, 8));
    // The oldest version that holds the field: a sphere or rect runtime light needs version 6,
    // a sky layer version 5, distances version 4 (their bins changed).
    const bool edges = f.hasEdgeDistances && !f.runtimeLights.empty();
    const bool spanCells = f.levelsSpanCells && !f.levels.empty();
    const Encoding e = f.encoding;
    const bool zh3 = f.shLayout == ShLayout::Zh3;
    // An SH-shaped section (`width` values a coefficient), in ZH3 rows when the layout says so.
    // Q8D8's ratios for the SH and the sky layer (width 3).
    const auto putShaped = [&](const Array<float>& values, const Array<float>& axes, int width) {
        std::vector<float> packed;
        if (zh3 && !values.empty()) packed = packZh3(values, axes, width);
        const std::span<const float> v = zh3 ? std::span<const float>(packed) : std::span<const float>(values);
        if (width == 3 && ratioSections(e))
            putRatioSection(w, v, zh3 ? kZh3Rows : f.coefficientCount());
        else
            putSection(w, v, e);
    };
    const std::uint32_t version = e != Encoding::Float32         ? kVersion
                                  : spanCells                    ? kVersionSpanCells
                                  : edges                        ? kVersionEdges
                                  : hasAreaLight(f.runtimeLights) ? kVersionAreaLights
                                  : f.hasSky         ? kVersionSky
                                  : f.hasDistances ? kVersionNoSky
                                  : !f.levels.empty() ? kVersionLegacyBins
                                  : f.runtimeLights.empty() ? kVersionNoLayers
                                                            : kVersionNoLevels;
    w.put(version);
    w.put(version == kVersion ? kHeaderBytesEncoded : kHeaderBytes);
    w.put(std::uint32_t(f.order));
    w.put(std::uint32_t((f.hasGradients ? kFlagGradients : 0) | (f.hasDistances ? kFlagDistances : 0) | (f.hasSky ? kFlagSky : 0) | (edges ? kFlagEdges : 0) |
                          (spanCells ? kFlagLevelsSpanCells : 0)));
    w.put(f.layout.origin.x);
    w.put(f.layout.origin.y);
    w.put(f.layout.origin.z);
    w.put(f.layout.spacing);
    w.put(std::int32_t(f.layout.dims.x));
    w.put(std::int32_t(f.layout.dims.y));
    w.put(std::int32_t(f.layout.dims.z));
    w.put(std::uint32_t(f.bricks.size()));
    w.put(std::uint32_t(f.bakeParameters.size()));
    w.put(std::uint32_t(f.runtimeLights.size())); // reserved (0) in version 1
    if (version == kVersion) w.put(std::uint32_t(e) | std::uint32_t(f.shLayout) << 8);
    for (std::int32_t s : f.brickTable) w.put(s);
    for (const glm::ivec3& b : f.bricks) {
        w.put(std::int32_t(b.x));
        w.put(std::int32_t(b.y));
        w.put(std::int32_t(b.z));
    }
    w.putBytes(f.bakeParameters.data(), f.bakeParameters.size());
    putShaped(f.sh, f.sh, 3);
    putShaped(f.gradients, f.sh, 9);
    w.putBytes(f.flags.data(), f.flags.size());
    for (float v : f.offsets) w.put(v);
    putDistances(w, f.distances, f.layout.spacing, e);
    for (const RuntimeLight& l : f.runtimeLights) {
        w.put(l.type == RuntimeLightType::Rect && l.twoSided ? kFileRectTwoSided : std::uint32_t(l.type));
        w.put(std::uint32_t(l.name.size()));
        w.putBytes(l.name.data(), l.name.size());
        // 12 floats: position, A, intensity, B (docs/probe-format.md): A the direction and B the
        // cone and disc of a delta light; a sphere's radius in B.x; a rect's edges in A and B.
        const bool area = isAreaLight(l.type);
        const glm::vec3 a = l.type == RuntimeLightType::Rect ? l.edgeU : area ? glm::vec3(0.0f) : l.direction;
        const glm::vec3 b = l.type == RuntimeLightType::Rect     ? l.edgeV
                            : l.type == RuntimeLightType::Sphere ? glm::vec3(l.radius, 0.0f, 0.0f)
                                                                 : glm::vec3(l.cosInner, l.cosOuter, l.angularRadius);
        for (const glm::vec3& v : {l.position, a, l.intensity, b})
            for (int k = 0; k < 3; ++k) w.put(v[k]);
    }
    putSection(w, f.visibility, e);
    if (edges) putSection(w, f.edgeDistance, e);
    putShaped(f.sky, f.sky, 3);
    if (version >= kVersionLegacyBins) {
        w.put(std::uint32_t(f.levels.size()));
        for (const ProbeField& l : f.levels) {
            w.put(std::uint32_t(l.bricks.size()));
            for (std::int32_t s : l.brickTable) w.put(s);
            for (const glm::ivec3& b : l.bricks) {
                w.put(std::int32_t(b.x));
                w.put(std::int32_t(b.y));
                w.put(std::int32_t(b.z));
            }
            putShaped(l.sh, l.sh, 3);
            w.putBytes(l.flags.data(), l.flags.size());
            for (float v : l.offsets) w.put(v);
            putDistances(w, l.distances, l.layout.spacing, e);
            putSection(w, l.visibility, e);
            if (edges) putSection(w, l.edgeDistance, e);
            putShaped(l.sky, l.sky, 3);
        }
    }
    w.appendChecksum();
    return w.take();
}

namespace {

// The brick table and brick list of `f` (its layout set), `at` prefixing every section name
// ("" for level 0, "level K: " for the finer ones).
bool readBricks(CheckedReader& r, ProbeField& f, std::uint32_t brickCount, const std::string& at) {
    const glm::ivec3 bd = f.layout.brickDims();
    const std::size_t tableSize = std::size_t(bd.x) * std::size_t(bd.y) * std::size_t(bd.z);
    if (brickCount > tableSize) return r.fail(at + "header: brick count " + std::to_string(brickCount) + " exceeds the lattice's " + std::to_string(tableSize));
    const std::string table = at + "brick table", list = at + "bricks";
    if (!r.need(tableSize * 4, table.c_str())) return false;
    f.brickTable.resize(tableSize);
    std::vector<std::uint8_t> seen(brickCount, 0);
    for (std::size_t i = 0; i < tableSize; ++i) {
        f.brickTable[i] = r.get<std::int32_t>(table.c_str());
        if (f.brickTable[i] < -1 || f.brickTable[i] >= std::int32_t(brickCount))
            return r.fail(table + ": entry " + std::to_string(i) + ": expected -1 or a slot below " + std::to_string(brickCount) + ", got " + std::to_string(f.brickTable[i]));
        if (f.brickTable[i] >= 0 && seen[std::size_t(f.brickTable[i])]++) return r.fail(table + ": slot " + std::to_string(f.brickTable[i]) + " used twice");
    }
    if (!r.need(std::size_t(brickCount) * 12, list.c_str())) return false;
    f.bricks.resize(brickCount);
    for (std::size_t s = 0; s < brickCount; ++s) {
        glm::ivec3 b;
        b.x = r.get<std::int32_t>(list.c_str());
        b.y = r.get<std::int32_t>(list.c_str());
        b.z = r.get<std::int32_t>(list.c_str());
        if (b.x < 0 || b.y < 0 || b.z < 0 || b.x >= bd.x || b.y >= bd.y || b.z >= bd.z ||
            f.brickTable[LatticeLayout::brickIndex(b, bd)] != std::int32_t(s))
            return r.fail(list + ": slot " + std::to_string(s) + ": coordinates disagree with the brick table");
        f.bricks[s] = b;
    }
    return true;
}

// Every value of one level is checked, not only the SH: a NaN gradient, offset or distance
// statistic would make every sample near that probe NaN. Relocation offsets are bounded by
// `maxOffset` (level 0's spacing: a finer level reuses the coarser levels' probes).
bool validateValues(CheckedReader& r, const ProbeField& f, const std::string& at, double maxOffset, std::uint8_t knownFlags) {
    auto finite = [&](const Array<float>& values, const char* section) {
        for (std::size_t i = 0; i < values.size(); ++i)
            if (!std::isfinite(values[i])) return r.fail(at + section + ": value " + std::to_string(i) + ": expected a finite number");
        return true;
    };
    if (!finite(f.sh, "sh coefficients") || !finite(f.gradients, "gradients") || !finite(f.offsets, "offsets") ||
        !finite(f.distances, "distances") || !finite(f.sky, "sky layer"))
        return false;
    for (std::size_t i = 0; i < f.flags.size(); ++i)
        if (f.flags[i] & ~knownFlags) return r.fail(at + "flags: probe " + std::to_string(i) + ": unknown bits " + std::to_string(int(f.flags[i])));
    for (std::size_t i = 0; i < f.offsets.size(); ++i)
        if (std::abs(double(f.offsets[i])) > maxOffset)
            return r.fail(at + "offsets: value " + std::to_string(i) + ": expected a relocation within one spacing (" + std::to_string(maxOffset) + " m)");
    for (std::size_t i = 0; i < f.distances.size(); ++i)
        if (f.distances[i] < 0.0f) return r.fail(at + "distances: value " + std::to_string(i) + ": expected a distance >= 0");
    for (std::size_t i = 0; i < f.visibility.size(); ++i)
        if (!(f.visibility[i] >= 0.0f && f.visibility[i] <= 1.0f)) return r.fail(at + "visibility: value " + std::to_string(i) + ": expected a fraction from 0 to 1");
    const float maxEdge = float(f.layout.spacing);
    for (std::size_t i = 0; i < f.edgeDistance.size(); ++i)
        if (!(f.edgeDistance[i] >= -maxEdge && f.edgeDistance[i] <= maxEdge))
            return r.fail(at + "shadow-edge distances: value " + std::to_string(i) + ": expected a distance within one spacing (" + std::to_string(maxEdge) + " m)");
    return true;
}

bool parseInto(CheckedReader& r, ProbeField& f) {
    const std::span<const std::uint8_t> bytes = r.bytes();
    if (!r.need(8, "header")) return false;
    if (std::memcmp(bytes.data(), kMagic, 8) != 0) return r.fail("header: not a nimbus probe file (expected magic NIMBUSPR)");
    r.seek(8);
    const std::uint32_t version = r.get<std::uint32_t>("header");
    if (version < kVersionNoLayers || version > kVersion)
        return r.fail("header: version: expected 1 to 9 (the versions this nimbus reads), got " + std::to_string(version));
    const std::size_t bins = version >= kVersionNoSky ? std::size_t(kDistanceBins) : std::size_t(kLegacyDistanceBins);
    const std::uint32_t headerBytes = r.get<std::uint32_t>("header");
    const std::uint32_t wantHeader = version == kVersion ? kHeaderBytesEncoded : kHeaderBytes;
    if (headerBytes != wantHeader) return r.fail("header: size: expected " + std::to_string(wantHeader) + ", got " + std::to_string(headerBytes));
    // The checksum first: everything else is then known to be what the writer wrote.
    if (bytes.size() < wantHeader + 8) return r.fail("truncated: the file is shorter than its header and checksum");
    if (!r.checksumMatches()) return r.fail("checksum: mismatch (the file is corrupted or truncated)");

    f.order = int(r.get<std::uint32_t>("header"));
    if (f.order < 1 || f.order > kMaxFileOrder)
        return r.fail("header: order: expected 1 to " + std::to_string(kMaxFileOrder) + ", got " + std::to_string(f.order));
    const std::uint32_t flags = r.get<std::uint32_t>("header");
    if (flags & ~(kFlagGradients | kFlagDistances | (version >= kVersionSky ? kFlagSky : 0u) | (version >= kVersionEdges ? kFlagEdges : 0u) |
                  (version >= kVersionSpanCells ? kFlagLevelsSpanCells : 0u)))
        return r.fail("header: flags: unknown bits " + std::to_string(flags));
    f.hasGradients = flags & kFlagGradients;
    f.hasDistances = flags & kFlagDistances;
    f.hasSky = flags & kFlagSky;
    if (version == kVersionSky && !f.hasSky) return r.fail("header: flags: expected the sky layer (bit 2) in a version 5 file");
    f.hasEdgeDistances = flags & kFlagEdges;
    if (version == kVersionEdges && !f.hasEdgeDistances)
        return r.fail("header: flags: expected the shadow-edge distances (bit 3) in a version 7 file (else it is written as version 6 or older)");
    f.levelsSpanCells = flags & kFlagLevelsSpanCells;
    if (version == kVersionSpanCells && !f.levelsSpanCells)
        return r.fail("header: flags: expected finer levels spanning level 0's cells (bit 4) in a version 8 file (else it is written as version 7 or older)");
    f.layout.origin.x = r.get<double>("header");
    f.layout.origin.y = r.get<double>("header");
    f.layout.origin.z = r.get<double>("header");
    f.layout.spacing = r.get<double>("header");
    if (!std::isfinite(f.layout.origin.x) || !std::isfinite(f.layout.origin.y) || !std::isfinite(f.layout.origin.z))
        return r.fail("header: origin: expected finite numbers");
    if (!(f.layout.spacing > 0.0) || !std::isfinite(f.layout.spacing)) return r.fail("header: spacing: expected a finite number > 0");
    // Positions are computed in float by the runtime: the whole lattice must lie well inside
    // float range (kMaxLatticeExtent) so that no sample position overflows.
    for (int a = 0; a < 3; ++a) {
        f.layout.dims[a] = r.get<std::int32_t>("header");
        if (f.layout.dims[a] < 1 || f.layout.dims[a] > kMaxDim)
            return r.fail("header: dims: expected 1 to " + std::to_string(kMaxDim) + " probes per axis, got " + std::to_string(f.layout.dims[a]));
        const double far = std::abs(f.layout.origin[a]) + f.layout.spacing * double(f.layout.dims[a]);
        if (!(far <= kMaxLatticeExtent))
            return r.fail("header: origin and spacing: expected a lattice within " + formatNumber(kMaxLatticeExtent) + " m of the origin");
    }
    const std::uint32_t brickCount = r.get<std::uint32_t>("header");
    const std::uint32_t paramBytes = r.get<std::uint32_t>("header");
    const std::uint32_t lightCount = r.get<std::uint32_t>("header"); // reserved in version 1
    // Version 1 has none, version 2 at least one (else it is written as version 1), versions 3 and 4 any.
    const std::uint32_t minLights = version == kVersionNoLevels ? 1 : 0;
    const std::uint32_t maxLights = version == kVersionNoLayers ? 0 : std::uint32_t(kMaxRuntimeLights);
    if (lightCount < minLights || lightCount > maxLights)
        return r.fail("header: runtime lights: expected " + (version == kVersionNoLayers ? std::string("0 in a version 1 file") : std::to_string(minLights) + " to " + std::to_string(kMaxRuntimeLights)) +
               ", got " + std::to_string(lightCount));
    if (version == kVersion) {
        // The values' encoding in the low byte, the SH layout in the next (ShLayout).
        const std::uint32_t encoding = r.get<std::uint32_t>("header");
        const std::uint32_t values = encoding & 0xffu, layout = encoding >> 8;
        if (r && values != std::uint32_t(Encoding::Half) && values != std::uint32_t(Encoding::HalfD8) && values != std::uint32_t(Encoding::Q8D8))
            return r.fail("header: encoding: expected 1 (half), 2 (half, 8-bit distances) or 3 (8-bit SH ratios, half, 8-bit distances) in a version 9 file "
                          "(float32 is written as version 8 or older), got " +
                          std::to_string(values));
        if (r && layout > std::uint32_t(ShLayout::Zh3))
            return r.fail("header: encoding: SH layout (bits 8 and up): expected 0 (all coefficients) or 1 (ZH3), got " + std::to_string(layout));
        if (r && layout == std::uint32_t(ShLayout::Zh3) && f.order != 3)
            return r.fail("header: encoding: the ZH3 layout needs SH order 3, got order " + std::to_string(f.order));
        f.encoding = Encoding(values);
        f.shLayout = ShLayout(layout);
    }
    if (!r || !readBricks(r, f, brickCount, "")) return false;
    if (!r.need(paramBytes, "bake parameters")) return false;
    f.bakeParameters.assign(reinterpret_cast<const char*>(bytes.data() + r.position()), paramBytes);
    r.seek(r.position() + paramBytes);
    const std::size_t probes = f.probeCapacity();
    const std::size_t n = std::size_t(f.coefficientCount());
    const Encoding e = f.encoding;
    const bool zh3 = f.shLayout == ShLayout::Zh3;
    // An SH-shaped section of `count` probes (`width` values a coefficient), rebuilt from its
    // ZH3 rows when the layout says so, each probe's axis from `axes` (null: its own L1).
    // Q8D8's ratios for the SH and the sky layer (width 3).
    const auto readShaped = [&](Array<float>& out, std::size_t count, int width, const char* section, const Array<float>* axes) {
        const int rows = zh3 ? kZh3Rows : int(n);
        Array<float> packed;
        Array<float>& target = zh3 ? packed : out;
        const bool read = width == 3 && ratioSections(e) ? readRatioSection(r, target, count, rows, section)
                                                         : readSection(r, target, count * std::size_t(rows * width), section, e);
        if (!read) return false;
        if (zh3) unpackZh3(packed, out, width, axes);
        return true;
    };
    if (!readShaped(f.sh, probes, 3, "sh coefficients", nullptr)) return false;
    if (f.hasGradients && !readShaped(f.gradients, probes, 9, "gradients", &f.sh)) return false;
    if (!r.need(probes, "flags")) return false;
    f.flags.assign(bytes.begin() + std::ptrdiff_t(r.position()), bytes.begin() + std::ptrdiff_t(r.position() + probes));
    r.seek(r.position() + probes);
    if (!r.floats(f.offsets, probes * 3, "offsets")) return false;
    if (f.hasDistances && !readDistances(r, f.distances, probes * bins * 2, "distances", f.layout.spacing, e)) return false;
    for (std::uint32_t li = 0; li < lightCount; ++li) {
        const std::string at = "runtime lights: light " + std::to_string(li);
        RuntimeLight l;
        const std::uint32_t type = r.get<std::uint32_t>(at.c_str());
        const std::uint32_t maxType = version >= kVersionAreaLights ? kFileRectTwoSided : std::uint32_t(RuntimeLightType::Directional);
        if (type > maxType)
            return r.fail(at + ": type: expected 0 (point), 1 (spot), 2 (directional)" +
                   (version >= kVersionAreaLights ? std::string(", 3 (sphere), 4 (rect) or 5 (two-sided rect)") : std::string(" (sphere and rect lights need version 6)")) +
                   ", got " + std::to_string(type));
        l.type = type == kFileRectTwoSided ? RuntimeLightType::Rect : RuntimeLightType(type);
        l.twoSided = type == kFileRectTwoSided;
        const std::uint32_t nameBytes = r.get<std::uint32_t>(at.c_str());
        if (nameBytes > std::uint32_t(kMaxLightNameBytes)) return r.fail(at + ": name: expected at most " + std::to_string(kMaxLightNameBytes) + " bytes, got " + std::to_string(nameBytes));
        if (!r.need(nameBytes, at.c_str())) return false;
        l.name.assign(reinterpret_cast<const char*>(bytes.data() + r.position()), nameBytes);
        r.seek(r.position() + nameBytes);
        std::vector<float> v;
        if (!r.floats(v, 12, at.c_str())) return false;
        for (std::size_t k = 0; k < v.size(); ++k)
            if (!std::isfinite(v[k])) return r.fail(at + ": value " + std::to_string(k) + ": expected a finite number");
        l.position = {v[0], v[1], v[2]};
        const glm::vec3 a{v[3], v[4], v[5]}, b{v[9], v[10], v[11]};
        l.intensity = {v[6], v[7], v[8]};
        for (int k = 0; k < 3; ++k) {
            if (!(std::abs(double(l.position[k])) <= kMaxSceneCoordinate)) return r.fail(at + ": position: expected coordinates within ±1e7 m");
            if (!(l.intensity[k] >= 0.0f && double(l.intensity[k]) <= kMaxRadiometricValue))
                return r.fail(at + ": intensity: expected values from 0 to " + formatNumber(kMaxRadiometricValue));
        }
        if (l.type == RuntimeLightType::Sphere) {
            l.radius = b.x;
            if (!(l.radius > 0.0f && double(l.radius) <= kMaxSceneCoordinate)) return r.fail(at + ": radius: expected a radius > 0 m and at most 1e7 m");
            if (a != glm::vec3(0.0f) || b.y != 0.0f || b.z != 0.0f) return r.fail(at + ": values 3 to 5, 10 and 11: expected 0 (unused by a sphere light)");
        } else if (l.type == RuntimeLightType::Rect) {
            l.edgeU = a;
            l.edgeV = b;
            for (int k = 0; k < 3; ++k)
                if (!(std::abs(double(a[k])) <= kMaxSceneCoordinate && std::abs(double(b[k])) <= kMaxSceneCoordinate))
                    return r.fail(at + ": edges: expected components within ±1e7 m");
            if (!(glm::length(glm::cross(l.edgeU, l.edgeV)) > 0.0f)) return r.fail(at + ": edges: expected edges spanning a non-zero area");
        } else {
            l.direction = a;
            l.cosInner = b.x;
            l.cosOuter = b.y;
            l.angularRadius = b.z;
            if (!(std::abs(double(glm::length(l.direction)) - 1.0) <= 1e-4)) return r.fail(at + ": direction: expected a unit vector");
            if (!(l.cosOuter >= -1.0f && l.cosInner <= 1.0f && l.cosOuter <= l.cosInner))
                return r.fail(at + ": spot cone: expected -1 <= cos(outer) <= cos(inner) <= 1");
            if (!(l.angularRadius >= 0.0f && l.angularRadius < 0.7854f))
                return r.fail(at + ": angular radius: expected 0 to pi/4 (an angular diameter below 90 degrees)");
        }
        f.runtimeLights.push_back(std::move(l));
    }
    if (version == kVersionAreaLights && !hasAreaLight(f.runtimeLights)) return r.fail("runtime lights: expected a sphere or rect light in a version 6 file (else it is written as version 5 or older)");
    if (f.hasEdgeDistances && lightCount == 0) return r.fail("header: flags: shadow-edge distances (bit 3) without runtime lights");
    if (lightCount > 0 && !readSection(r, f.visibility, probes * lightCount, "visibility", e)) return false;
    if (f.hasEdgeDistances && !readSection(r, f.edgeDistance, probes * lightCount, "shadow-edge distances", e)) return false;
    if (f.hasSky && !readShaped(f.sky, probes, 3, "sky layer", nullptr)) return false;
    if (version >= kVersionLegacyBins) {
        const std::uint32_t levelCount = r.get<std::uint32_t>("levels");
        const std::uint32_t minLevels = version == kVersionLegacyBins ? 1 : 0;
        if (levelCount < minLevels || levelCount > std::uint32_t(kMaxProbeLevels))
            return r.fail("levels: count: expected " + std::to_string(minLevels) + " to " + std::to_string(kMaxProbeLevels) + " finer levels in a version " +
                   std::to_string(version) + " file, got " + std::to_string(levelCount));
        for (std::uint32_t k = 1; k <= levelCount; ++k) {
            const std::string at = "level " + std::to_string(k) + ": ";
            ProbeField l;
            l.order = f.order;
            l.hasDistances = f.hasDistances;
            l.hasSky = f.hasSky;
            l.hasEdgeDistances = f.hasEdgeDistances;
            l.encoding = e;
            l.shLayout = f.shLayout;
            l.runtimeLights = f.runtimeLights;
            l.layout = f.levelLayout(int(k));
            for (int a = 0; a < 3; ++a)
                if (l.layout.dims[a] > kMaxDim)
                    return r.fail(at + "dims: expected at most " + std::to_string(kMaxDim) + " probes per axis, got " + std::to_string(l.layout.dims[a]) + " (the lattice's dims refined " + std::to_string(k) + " times)");
            if (!readBricks(r, l, r.get<std::uint32_t>((at + "header").c_str()), at)) return false;
            const std::size_t lp = l.probeCapacity();
            if (!readShaped(l.sh, lp, 3, (at + "sh coefficients").c_str(), nullptr)) return false;
            if (!r.need(lp, (at + "flags").c_str())) return false;
            l.flags.assign(bytes.begin() + std::ptrdiff_t(r.position()), bytes.begin() + std::ptrdiff_t(r.position() + lp));
            r.seek(r.position() + lp);
            if (!r.floats(l.offsets, lp * 3, (at + "offsets").c_str())) return false;
            if (l.hasDistances && !readDistances(r, l.distances, lp * bins * 2, (at + "distances").c_str(), l.layout.spacing, e)) return false;
            if (lightCount > 0 && !readSection(r, l.visibility, lp * lightCount, (at + "visibility").c_str(), e)) return false;
            if (l.hasEdgeDistances && !readSection(r, l.edgeDistance, lp * lightCount, (at + "shadow-edge distances").c_str(), e)) return false;
            if (l.hasSky && !readShaped(l.sky, lp, 3, (at + "sky layer").c_str(), nullptr)) return false;
            f.levels.push_back(std::move(l));
        }
    }
    if (r.position() + 8 != bytes.size())
        return r.fail("size: expected " + std::to_string(r.position() + 8) + " bytes for this header, got " + std::to_string(bytes.size()));
    if (!r || !validateValues(r, f, "", f.layout.spacing, kProbeValid | kProbeRelocated | kProbeFilled)) return false;
    for (std::size_t k = 0; k < f.levels.size(); ++k)
        if (!validateValues(r, f.levels[k], "level " + std::to_string(k + 1) + ": ", f.layout.spacing, kProbeValid | kProbeRelocated | kProbeFilled | kProbeRefined))
            return false;
    if (f.hasDistances && version < kVersionNoSky) {
        spreadLegacyDistances(f.distances, f.probeCapacity());
        for (ProbeField& l : f.levels) spreadLegacyDistances(l.distances, l.probeCapacity());
    }
    return true;
}

} // namespace

ParseResult tryParseProbeFile(std::span<const std::uint8_t> bytes, const std::string& name) {
    CheckedReader r(bytes, name);
    ParseResult result;
    ProbeField f;
    if (parseInto(r, f))
        result.field = std::move(f);
    else
        result.error = r.error();
    return result;
}

ProbeField parseProbeFile(std::span<const std::uint8_t> bytes, const std::string& name) {
    ParseResult parsed = tryParseProbeFile(bytes, name);
    if (!parsed) NIMBUS_THROW(FileError(parsed.error));
    return std::move(*parsed.field);
}

const char* encodingName(Encoding e) {
    return e == Encoding::Q8D8 ? "q8-d8" : e == Encoding::HalfD8 ? "f16-d8" : e == Encoding::Half ? "f16" : "f32";
}
const char* shLayoutName(ShLayout l) { return l == ShLayout::Zh3 ? "zh3" : "l2"; }
std::string encodingLabel(Encoding e, ShLayout l) {
    return l == ShLayout::Zh3 ? std::string(shLayoutName(l)) + "-" + encodingName(e) : std::string(encodingName(e));
}

void applyEncoding(ProbeField& field) {
    checkLayout(field, "applyEncoding");
    const Encoding e = field.encoding;
    const bool zh3 = field.shLayout == ShLayout::Zh3;
    for (std::size_t k = 0; k <= field.levels.size(); ++k) {
        ProbeField& f = field.level(k);
        f.encoding = e;
        f.shLayout = field.shLayout;
        // The SH-shaped sections as the reader rebuilds them: packed, rounded, unpacked, the
        // gradients along the rounded SH's axes (read before them).
        const auto roundShaped = [&](Array<float>& values, int width, const Array<float>* axes) {
            const bool ratios = width == 3 && ratioSections(e);
            if ((!zh3 && !ratios) || values.empty()) return roundSection(std::span<float>(values), e);
            std::vector<float> packed = zh3 ? packZh3(values, axes ? *axes : values, width) : std::vector<float>(values.begin(), values.end());
            const int rows = zh3 ? kZh3Rows : f.coefficientCount();
            if (ratios)
                decodeRatios(encodeRatios(packed, rows), rows, packed);
            else
                roundSection(packed, e);
            if (zh3)
                unpackZh3(packed, values, width, axes);
            else
                std::copy(packed.begin(), packed.end(), values.begin());
        };
        roundShaped(f.sh, 3, nullptr);
        roundShaped(f.gradients, 9, &f.sh);
        roundShaped(f.sky, 3, nullptr);
        for (Array<float>* section : {&f.visibility, &f.edgeDistance}) roundSection(*section, e);
        roundDistances(f.distances, f.layout.spacing, e);
    }
}

Array<Array<float>> levelSH(const ProbeField& field) {
    Array<Array<float>> out;
    for (std::size_t k = 0; k <= field.levels.size(); ++k) out.push_back(field.level(k).sh);
    return out;
}

void relightSky(ProbeField& field, const Array<Array<float>>& baked, const glm::vec3& scale) {
    if (!field.hasSky) NIMBUS_THROW(InvalidArgument("relightSky: the field has no sky layer (bake it with the environment's \"bake\": \"layer\")"));
    for (int c = 0; c < 3; ++c)
        if (!(scale[c] >= 0.0f) || !std::isfinite(scale[c]))
            NIMBUS_THROW(InvalidArgument("relightSky: scale: expected finite numbers >= 0, got " + formatNumber(double(scale[c]))));
    if (baked.size() != field.levels.size() + 1) NIMBUS_THROW(InvalidArgument("relightSky: baked: expected the SH of every level"));
    for (std::size_t k = 0; k < baked.size(); ++k) {
        ProbeField& f = field.level(k);
        if (baked[k].size() != f.sh.size() || f.sky.size() != f.sh.size())
            NIMBUS_THROW(InvalidArgument("relightSky: baked: level " + std::to_string(k) + " differs in size from the field"));
        for (std::size_t i = 0; i < f.sh.size(); ++i) f.sh[i] = relitCoefficient(baked[k][i], f.sky[i], scale[int(i % 3)]);
    }
}

ParseResult tryReadProbeFile(const std::filesystem::path& path) {
    Array<std::uint8_t> bytes; // through the caller's allocator too (nimbus/core/allocator.h)
    ParseResult result;
    if (!tryReadFileBytes(path, "probe", bytes, result.error)) return result;
    return tryParseProbeFile(bytes, path.string());
}

ProbeField readProbeFile(const std::filesystem::path& path) {
    return parseProbeFile(readFileBytes(path, "probe"), path.string());
}

} // namespace nimbus::lattice
