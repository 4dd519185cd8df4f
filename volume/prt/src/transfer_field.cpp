// The .nprt file and shading (nimbus/prt/transfer_field.h).
#include <nimbus/prt/transfer_field.h>

#include "packed_blocks.h"

#include <nimbus/core/binary_io.h>
#include <nimbus/core/cpu_dispatch.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/sh/rotation.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

namespace nimbus::prt {

const char* transferKindName(TransferKind kind) {
    return kind == TransferKind::Unshadowed ? "unshadowed" : kind == TransferKind::Interreflected ? "interreflected" : "shadowed";
}

namespace {

constexpr char kMagic[8] = {'N', 'I', 'M', 'B', 'U', 'S', 'P', 'T'};
// Version 2 adds the triangles (version 1, without them, is still read: a field with none).
constexpr std::uint32_t kVersion = 2;
constexpr std::uint32_t kHeaderBytesV1 = 48, kHeaderBytes = 56;
constexpr std::uint32_t kFlagConverged = 1u << 0;
constexpr std::uint32_t kFlagLobes = 1u << 1;         // version 2: a lobe section follows the transfer
constexpr std::uint32_t kFlagNeighbourhood = 1u << 2; // version 2: a neighbourhood section follows (after the lobes)
constexpr std::uint32_t kFlagGround = 1u << 3;        // version 2: the neighbourhood's ground coupling follows it
constexpr std::uint64_t kMaxVertices = 1ull << 28; // 268 M: far above any mesh an object is
constexpr std::uint64_t kMaxTriangles = 1ull << 29;
constexpr int kMaxFileBounces = 100000;

// What a transfer value can be: one bounce adds at most ρ/π ∫ |Y_k| cos ≤ 1.4 (orders ≤ 8), and
// a file holds at most 100,000 bounces: 1e6 bounds whatever the precompute writes, and keeps a
// shading sum finite. Lobe coefficients, a least-squares fit with a ridge, get 1e9.
constexpr float kMaxTransferValue = 1e6f, kMaxLobeCoefficient = 1e9f;
bool inRange(float x, float bound) { return std::abs(x) <= bound; } // false for NaN

std::size_t transferFloats(const TransferField& f) { return f.vertexCount() * std::size_t(f.coefficientCount()) * 3; }

} // namespace

std::vector<std::uint8_t> serializeTransferFile(const TransferField& f) {
    const std::size_t v = f.vertexCount();
    if (f.order < 1 || f.order > kMaxTransferOrder) NIMBUS_THROW(InvalidArgument("serializeTransferFile: order: expected 1 to 8, got " + std::to_string(f.order)));
    if (f.normals.size() != v || f.albedo.size() != v || f.transfer.size() != transferFloats(f))
        NIMBUS_THROW(InvalidArgument("serializeTransferFile: the field's arrays disagree with its " + std::to_string(v) + " vertices"));
    for (const float t : f.transfer)
        if (!inRange(t, kMaxTransferValue)) NIMBUS_THROW(InvalidArgument("serializeTransferFile: a transfer value is not a finite number of magnitude at most 1e6"));
    for (const float g : f.lobes.coefficients)
        if (!inRange(g, kMaxLobeCoefficient)) NIMBUS_THROW(InvalidArgument("serializeTransferFile: a lobe coefficient is not a finite number of magnitude at most 1e9"));
    for (const glm::uvec3& t : f.triangles)
        if (t.x >= v || t.y >= v || t.z >= v) NIMBUS_THROW(InvalidArgument("serializeTransferFile: a triangle indexes past the " + std::to_string(v) + " vertices"));
    const LobeTransfer& lobes = f.lobes;
    const std::size_t lobeCount = std::size_t(std::max(lobes.lobes, 0));
    if (lobeCount > 0 && (lobes.lobes > kMaxLobes || lobes.order != f.order || lobes.axes.size() != v * lobeCount ||
                          lobes.coefficients.size() != v * lobeCount * std::size_t(f.order) * 3))
        NIMBUS_THROW(InvalidArgument("serializeTransferFile: the field's lobes disagree with its " + std::to_string(v) + " vertices at order " + std::to_string(f.order)));
    ByteWriter w(std::string_view(kMagic, 8));
    w.put(kVersion);
    w.put(kHeaderBytes);
    w.put(std::uint32_t(f.order));
    w.put(std::uint32_t(f.kind));
    w.put(std::uint64_t(v));
    w.put(std::uint32_t(f.bounces));
    const NeighbourhoodTransfer& nb = f.neighbourhood;
    const bool hasNeighbourhood = nb.resolution > 0;
    if (hasNeighbourhood &&
        (nb.order != f.order || nb.resolution < 2 || nb.resolution > 1024 || !(nb.size > 0.0f) || !std::isfinite(nb.size) || !std::isfinite(nb.planeY) ||
         !std::isfinite(nb.centreX) || !std::isfinite(nb.centreZ) ||
         nb.transfer.size() != std::size_t(nb.resolution) * std::size_t(nb.resolution) * std::size_t(f.coefficientCount()) * 3))
        NIMBUS_THROW(InvalidArgument("serializeTransferFile: the field's neighbourhood transfer disagrees with its order or sizes"));
    for (const float t : nb.transfer)
        if (!inRange(t, kMaxTransferValue)) NIMBUS_THROW(InvalidArgument("serializeTransferFile: a neighbourhood value is not a finite number of magnitude at most 1e6"));
    const bool hasGround = hasNeighbourhood && !nb.ground.empty();
    if (!nb.ground.empty() && (!hasNeighbourhood || nb.ground.size() != v * std::size_t(f.coefficientCount()) * 3))
        NIMBUS_THROW(InvalidArgument("serializeTransferFile: the field's ground coupling disagrees with its neighbourhood transfer or its " + std::to_string(v) + " vertices"));
    for (const float g : nb.ground)
        if (!inRange(g, kMaxTransferValue)) NIMBUS_THROW(InvalidArgument("serializeTransferFile: a ground coupling value is not a finite number of magnitude at most 1e6"));
    w.put(std::uint32_t((f.converged ? kFlagConverged : 0) | (lobeCount > 0 ? kFlagLobes : 0) | (hasNeighbourhood ? kFlagNeighbourhood : 0) |
                        (hasGround ? kFlagGround : 0)));
    w.put(f.lastChange);
    w.put(std::uint64_t(f.triangles.size()));
    for (const std::vector<glm::vec3>* a : {&f.positions, &f.normals, &f.albedo})
        for (const glm::vec3& p : *a)
            for (int k = 0; k < 3; ++k) w.put(p[k]);
    for (const glm::uvec3& t : f.triangles)
        for (int k = 0; k < 3; ++k) w.put(std::uint32_t(t[k]));
    for (const float t : f.transfer) w.put(t);
    if (lobeCount > 0) {
        w.put(std::uint32_t(lobeCount));
        for (const glm::vec3& a : lobes.axes)
            for (int c = 0; c < 3; ++c) w.put(a[c]);
        for (const float g : lobes.coefficients) w.put(g);
    }
    if (hasNeighbourhood) {
        w.put(std::uint32_t(nb.resolution));
        for (const float x : {nb.planeY, nb.centreX, nb.centreZ, nb.size}) w.put(x);
        for (const float t : nb.transfer) w.put(t);
        for (const float g : nb.ground) w.put(g);
    }
    w.appendChecksum();
    return w.take();
}

namespace {

// The reader behind parseTransferFile and tryParseTransferFile: false at the first check that
// fails, its message kept in `r` (builds without exceptions).
bool parseInto(CheckedReader& r, TransferField& f) {
    const std::span<const std::uint8_t> bytes = r.bytes();
    if (!r.need(8, "header")) return false;
    if (std::memcmp(bytes.data(), kMagic, 8) != 0) return r.fail("magic: expected NIMBUSPT (a nimbus PRT transfer file, .nprt)");
    r.seek(8);
    const std::uint32_t version = r.get<std::uint32_t>("header");
    if (version != 1 && version != kVersion) return r.fail("header: version: expected 1 or 2, got " + std::to_string(version));
    const std::uint32_t header = r.get<std::uint32_t>("header"), headerBytes = version == 1 ? kHeaderBytesV1 : kHeaderBytes;
    if (header != headerBytes)
        return r.fail("header: size: expected " + std::to_string(headerBytes) + " for version " + std::to_string(version) + ", got " + std::to_string(header));
    const std::uint32_t order = r.get<std::uint32_t>("header");
    if (order < 1 || order > std::uint32_t(kMaxTransferOrder)) return r.fail("header: order: expected 1 to 8, got " + std::to_string(order));
    f.order = int(order);
    const std::uint32_t kind = r.get<std::uint32_t>("header");
    if (kind > std::uint32_t(TransferKind::Interreflected))
        return r.fail("header: kind: expected 0 (unshadowed), 1 (shadowed) or 2 (interreflected), got " + std::to_string(kind));
    f.kind = TransferKind(kind);
    const std::uint64_t vertices = r.get<std::uint64_t>("header");
    if (vertices > kMaxVertices) return r.fail("header: vertices: expected at most " + std::to_string(kMaxVertices) + ", got " + std::to_string(vertices));
    const std::uint32_t bounces = r.get<std::uint32_t>("header");
    if (bounces > std::uint32_t(kMaxFileBounces)) return r.fail("header: bounces: expected at most 100000, got " + std::to_string(bounces));
    f.bounces = int(bounces);
    const std::uint32_t flags = r.get<std::uint32_t>("header");
    const std::uint32_t known = version == 1 ? kFlagConverged : kFlagConverged | kFlagLobes | kFlagNeighbourhood | kFlagGround;
    if (flags & ~known) return r.fail("header: flags: unknown bits " + std::to_string(flags & ~known));
    if ((flags & kFlagGround) && !(flags & kFlagNeighbourhood)) return r.fail("header: flags: a ground coupling (bit 3) needs the neighbourhood transfer (bit 2)");
    f.converged = flags & kFlagConverged;
    f.lastChange = r.get<double>("header");
    if (!(f.lastChange >= 0.0) || !std::isfinite(f.lastChange)) return r.fail("header: last change: expected a finite number >= 0");
    const std::uint64_t triangles = version == 1 ? 0 : r.get<std::uint64_t>("header");
    if (triangles > kMaxTriangles) return r.fail("header: triangles: expected at most " + std::to_string(kMaxTriangles) + ", got " + std::to_string(triangles));
    const std::size_t v = std::size_t(vertices), n = std::size_t(f.coefficientCount()), t = std::size_t(triangles);
    // With lobes, their count sits right after the transfer; the size check needs it first.
    const std::size_t base = headerBytes + v * 4 * (9 + 3 * n) + 12 * t;
    // A section's u32 at `at`, read ahead of its place (little-endian), once `at` is in the file.
    const auto peek = [&](std::size_t at) {
        std::uint32_t x = 0;
        for (int b = 0; b < 4; ++b) x |= std::uint32_t(bytes[at + std::size_t(b)]) << (8 * b);
        return x;
    };
    std::size_t lobeCount = 0;
    if (flags & kFlagLobes) {
        if (bytes.size() < base + 4 + 8) return r.fail("size: expected at least " + std::to_string(base + 12) + " bytes with lobes, got " + std::to_string(bytes.size()));
        const std::uint32_t count = peek(base);
        if (count < 1 || count > std::uint32_t(kMaxLobes)) return r.fail("lobes: count: expected 1 to " + std::to_string(kMaxLobes) + ", got " + std::to_string(count));
        lobeCount = count;
    }
    const std::size_t lobeBytes = lobeCount > 0 ? 4 + v * lobeCount * 12 + v * lobeCount * std::size_t(f.order) * 12 : 0;
    // The neighbourhood's resolution sits right after the lobes.
    std::size_t resolution = 0;
    if (flags & kFlagNeighbourhood) {
        const std::size_t at = base + lobeBytes;
        if (bytes.size() < at + 4 + 8)
            return r.fail("size: expected at least " + std::to_string(at + 12) + " bytes with a neighbourhood transfer, got " + std::to_string(bytes.size()));
        const std::uint32_t res = peek(at);
        if (res < 2 || res > 1024) return r.fail("neighbourhood: resolution: expected 2 to 1024, got " + std::to_string(res));
        resolution = res;
    }
    const std::size_t neighbourhoodBytes = resolution > 0 ? 4 + 16 + resolution * resolution * n * 12 + (flags & kFlagGround ? v * n * 12 : 0) : 0;
    if (!r) return false;
    const std::size_t want = base + lobeBytes + neighbourhoodBytes + 8;
    if (bytes.size() != want)
        return r.fail("size: expected " + std::to_string(want) + " bytes for " + std::to_string(v) + " vertices and " + std::to_string(t) +
                      " triangles at order " + std::to_string(f.order) + (lobeCount > 0 ? " with " + std::to_string(lobeCount) + " lobes" : "") +
                      (resolution > 0 ? " with a " + std::to_string(resolution) + "² neighbourhood transfer" : "") +
                      (flags & kFlagGround ? " and its ground coupling" : "") + ", got " + std::to_string(bytes.size()));
    if (!r.checksumMatches()) return r.fail("checksum: mismatch (the file is corrupted or truncated)");
    std::vector<float> values;
    const char* sections[3] = {"positions", "normals", "albedo"};
    std::vector<glm::vec3>* arrays[3] = {&f.positions, &f.normals, &f.albedo};
    for (int a = 0; a < 3; ++a) {
        if (!r.floats(values, 3 * v, sections[a])) return false;
        arrays[a]->resize(v);
        for (std::size_t i = 0; i < v; ++i) {
            const glm::vec3 p(values[3 * i], values[3 * i + 1], values[3 * i + 2]);
            if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
                return r.fail(std::string(sections[a]) + ": vertex " + std::to_string(i) + ": expected finite numbers");
            (*arrays[a])[i] = p;
        }
    }
    for (std::size_t i = 0; i < v; ++i) {
        const double len = glm::length(glm::dvec3(f.normals[i]));
        if (len != 0.0 && std::abs(len - 1.0) > 1e-3) return r.fail("normals: vertex " + std::to_string(i) + ": expected a unit vector or zero, length " + formatNumber(len));
        for (int c = 0; c < 3; ++c)
            if (!(f.albedo[i][c] >= 0.0f && f.albedo[i][c] <= 1.0f)) return r.fail("albedo: vertex " + std::to_string(i) + ": expected values from 0 to 1");
    }
    f.triangles.resize(t);
    for (std::size_t i = 0; i < t; ++i)
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t index = r.get<std::uint32_t>("triangles");
            if (index >= v) return r.fail("triangles: triangle " + std::to_string(i) + ": vertex " + std::to_string(index) + ": expected less than " + std::to_string(v));
            f.triangles[i][k] = index;
        }
    if (!r.floats(f.transfer, v * n * 3, "transfer")) return false;
    for (std::size_t i = 0; i < f.transfer.size(); ++i)
        if (!inRange(f.transfer[i], kMaxTransferValue)) return r.fail("transfer: value " + std::to_string(i) + ": expected a finite number of magnitude at most 1e6");
    if (lobeCount > 0) {
        (void)r.get<std::uint32_t>("lobes");
        LobeTransfer& lobes = f.lobes;
        lobes.order = f.order;
        lobes.lobes = int(lobeCount);
        lobes.normals = f.normals;
        std::vector<float> axes;
        if (!r.floats(axes, 3 * v * lobeCount, "lobes: axes")) return false;
        lobes.axes.resize(v * lobeCount);
        for (std::size_t i = 0; i < v * lobeCount; ++i) {
            const glm::vec3 a(axes[3 * i], axes[3 * i + 1], axes[3 * i + 2]);
            const double len = glm::length(glm::dvec3(a));
            if (!(std::abs(len - 1.0) <= 1e-3)) return r.fail("lobes: axes: axis " + std::to_string(i) + ": expected a unit vector");
            lobes.axes[i] = a;
        }
        if (!r.floats(lobes.coefficients, v * lobeCount * std::size_t(f.order) * 3, "lobes: coefficients")) return false;
        for (std::size_t i = 0; i < lobes.coefficients.size(); ++i)
            if (!inRange(lobes.coefficients[i], kMaxLobeCoefficient))
                return r.fail("lobes: coefficients: value " + std::to_string(i) + ": expected a finite number of magnitude at most 1e9");
    }
    if (resolution > 0) {
        NeighbourhoodTransfer& nb = f.neighbourhood;
        (void)r.get<std::uint32_t>("neighbourhood");
        nb.order = f.order;
        nb.resolution = int(resolution);
        nb.planeY = r.get<float>("neighbourhood");
        nb.centreX = r.get<float>("neighbourhood");
        nb.centreZ = r.get<float>("neighbourhood");
        nb.size = r.get<float>("neighbourhood");
        if (!std::isfinite(nb.planeY) || !std::isfinite(nb.centreX) || !std::isfinite(nb.centreZ))
            return r.fail("neighbourhood: plane: expected finite numbers");
        if (!(nb.size > 0.0f) || !std::isfinite(nb.size)) return r.fail("neighbourhood: size: expected a finite number > 0");
        if (!r.floats(nb.transfer, resolution * resolution * n * 3, "neighbourhood: transfer")) return false;
        for (std::size_t i = 0; i < nb.transfer.size(); ++i)
            if (!inRange(nb.transfer[i], kMaxTransferValue))
                return r.fail("neighbourhood: transfer: value " + std::to_string(i) + ": expected a finite number of magnitude at most 1e6");
        if (flags & kFlagGround) {
            if (!r.floats(nb.ground, v * n * 3, "neighbourhood: ground coupling")) return false;
            for (std::size_t i = 0; i < nb.ground.size(); ++i)
                if (!inRange(nb.ground[i], kMaxTransferValue))
                    return r.fail("neighbourhood: ground coupling: value " + std::to_string(i) + ": expected a finite number of magnitude at most 1e6");
        }
    }
    return r.ok();
}

} // namespace

TransferParseResult tryParseTransferFile(std::span<const std::uint8_t> bytes, const std::string& name) {
    CheckedReader r(bytes, name);
    TransferParseResult result;
    TransferField f;
    if (parseInto(r, f))
        result.field = std::move(f);
    else
        result.error = r.error();
    return result;
}

TransferField parseTransferFile(std::span<const std::uint8_t> bytes, const std::string& name) {
    TransferParseResult parsed = tryParseTransferFile(bytes, name);
    if (!parsed) NIMBUS_THROW(FileError(parsed.error));
    return std::move(*parsed.field);
}

std::vector<glm::vec3> lightingInObjectFrame(std::span<const glm::vec3> world, const glm::dmat3& objectToWorld) {
    const int order = int(std::lround(std::sqrt(double(world.size()))));
    if (order < 1 || std::size_t(order * order) != world.size())
        NIMBUS_THROW(InvalidArgument("lightingInObjectFrame: world: expected order² coefficients, got " + std::to_string(world.size())));
    const glm::dmat3 worldToObject = glm::transpose(objectToWorld);
    const sh::ZyzRotator rotator(order);
    std::vector<double> in(world.size()), out(world.size());
    std::vector<glm::vec3> result(world.size());
    for (int c = 0; c < 3; ++c) {
        for (std::size_t k = 0; k < world.size(); ++k) in[k] = double(world[k][c]);
        rotator.apply(worldToObject, in, out);
        for (std::size_t k = 0; k < world.size(); ++k) result[k][c] = float(out[k]);
    }
    return result;
}

VertexBounds vertexBounds(std::span<const glm::vec3> positions) {
    VertexBounds b;
    if (positions.empty()) return b;
    b.lo = b.hi = positions.front();
    for (const glm::vec3& p : positions) {
        b.lo = glm::min(b.lo, p);
        b.hi = glm::max(b.hi, p);
    }
    return b;
}

PackedTransfer packTransfer(const TransferField& f) {
    const std::size_t n = std::size_t(f.coefficientCount()), v = f.vertexCount();
    if (f.transfer.size() != v * n * 3) NIMBUS_THROW(InvalidArgument("packTransfer: the field's transfer disagrees with its " + std::to_string(v) + " vertices"));
    PackedTransfer p;
    p.order = f.order;
    p.vertices = v;
    p.positions = f.positions;
    const VertexBounds box = vertexBounds(f.positions);
    p.boxLo = box.lo;
    p.boxHi = box.hi;
    const std::size_t blocks = (v + kShadeBlock - 1) / kShadeBlock;
    p.data.assign(blocks * n * 3 * kShadeBlock, 0.0f);
    for (std::size_t i = 0; i < v; ++i) {
        const std::size_t b = i / kShadeBlock, lane = i % kShadeBlock;
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t c = 0; c < 3; ++c) p.data[((b * n + k) * 3 + c) * kShadeBlock + lane] = f.transfer[(i * n + k) * 3 + c];
    }
    return p;
}

namespace {

// Note [Packed shading]
// One block: acc[c][i] = Σ_k L[k][c] · T[k][c][i]. The lanes are independent, so compilers
// vectorise the inner loops as they stand; the lighting is a broadcast. 32 lanes a block are
// 3 × 4 independent multiply-add chains of AVX2 registers (3 × 2 of AVX-512), enough to hide
// their latency: with 8 lanes (3 chains) the loop ran at two thirds of the speed of reading
// its bytes, with 32 at that speed (bench_prt). Per vertex it reads 12 n² bytes and does 3 n²
// multiply-adds.
NIMBUS_CPU_CLONES
void shadeBlocks(const float* data, std::size_t blocks, std::size_t n, const float* lighting, float* rgb) {
    for (std::size_t b = 0; b < blocks; ++b) {
        float acc[3][kShadeBlock] = {};
        const float* t = data + b * n * 3 * kShadeBlock;
        for (std::size_t k = 0; k < n; ++k)
            for (std::size_t c = 0; c < 3; ++c) {
                const float l = lighting[3 * k + c];
                const float* tc = t + (k * 3 + c) * kShadeBlock;
                for (std::size_t i = 0; i < kShadeBlock; ++i) acc[c][i] += l * tc[i];
            }
        float* o = rgb + b * 3 * kShadeBlock;
        for (std::size_t i = 0; i < kShadeBlock; ++i)
            for (std::size_t c = 0; c < 3; ++c) o[3 * i + c] = acc[c][i];
    }
}

} // namespace

void shade(const PackedTransfer& p, std::span<const glm::vec3> lighting, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(p.coefficientCount()), v = p.vertices;
    if (lighting.size() < n) NIMBUS_THROW(InvalidArgument("prt::shade: lighting: expected at least " + std::to_string(n) + " coefficients, got " + std::to_string(lighting.size())));
    if (out.size() < v) NIMBUS_THROW(InvalidArgument("prt::shade: out: expected room for " + std::to_string(v) + " vertices"));
    detail::forEachBlockRun(v, out, [&](std::size_t first, std::size_t blocks, float* rgb) {
        shadeBlocks(p.data.data() + first * n * 3 * kShadeBlock, blocks, n, &lighting[0].x, rgb);
    });
}

void shade(const TransferField& f, std::span<const glm::vec3> lighting, std::span<glm::vec3> out) {
    const std::size_t n = std::size_t(f.coefficientCount()), v = f.vertexCount();
    if (lighting.size() < n) NIMBUS_THROW(InvalidArgument("prt::shade: lighting: expected at least " + std::to_string(n) + " coefficients, got " + std::to_string(lighting.size())));
    if (out.size() < v) NIMBUS_THROW(InvalidArgument("prt::shade: out: expected room for " + std::to_string(v) + " vertices"));
    for (std::size_t i = 0; i < v; ++i) {
        const float* t = f.transfer.data() + i * n * 3;
        glm::vec3 e(0.0f);
        for (std::size_t k = 0; k < n; ++k) e += glm::vec3(t[3 * k], t[3 * k + 1], t[3 * k + 2]) * lighting[k];
        out[i] = e;
    }
}

} // namespace nimbus::prt
