// The radiosity passes' state on disk (nimbus/bake/checkpoint.h).
#include <nimbus/bake/checkpoint.h>

#include <nimbus/core/atomic_file.h>
#include <nimbus/core/binary_io.h>
#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>

#include <nlohmann/json.hpp>

#include <cctype>
#include <cstdio>
#include <optional>
#include <string>
#include <span>

namespace nimbus::bake {

namespace {

constexpr std::string_view kMagic = "NIMBUSCK";      // the passes' state
constexpr std::string_view kStageMagic = "NIMBUSCS"; // a later stage's results
constexpr std::uint32_t kVersion = 1;

void putDoubles(nimbus::ByteWriter& w, std::span<const glm::dvec3> v) {
    for (const glm::dvec3& c : v)
        for (int ch = 0; ch < 3; ++ch) w.put(c[ch]);
}
void getDoubles(nimbus::ByteReader& r, std::span<glm::dvec3> v, const char* section) {
    r.need(v.size() * 24, section);
    for (glm::dvec3& c : v)
        for (int ch = 0; ch < 3; ++ch) c[ch] = r.get<double>(section);
}
void putFloats(nimbus::ByteWriter& w, const float* p, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) w.put(p[k]);
}
void getFloats(nimbus::ByteReader& r, float* p, std::size_t n, const char* section) {
    r.need(n * 4, section);
    for (std::size_t k = 0; k < n; ++k) p[k] = r.get<float>(section);
}

// Rank 0's bytes on every rank (the others send nothing).
std::vector<std::uint8_t> fromRankZero(Distribution* d, std::vector<std::uint8_t> mine) {
    if (!d || d->size() == 1) return mine;
    if (d->rank() != 0) mine.clear();
    std::vector<std::vector<std::uint8_t>> all = d->allGather(mine);
    if (all.empty()) throw InternalError("bake: the checkpoint's exchange returned no rank");
    return std::move(all[0]);
}

// The file at `path` as rank 0 reads it, on every rank: nothing when it does not exist; the
// same FileError on every rank when it cannot be read.
std::optional<std::vector<std::uint8_t>> readOnRankZero(Distribution* d, const std::filesystem::path& path) {
    // Rank 0 sends a status byte (0 none, 1 the file, 2 an error) and the file or the error's
    // text, so that all ranks go on or fail alike.
    std::vector<std::uint8_t> message;
    if (!d || d->rank() == 0) {
        std::error_code ec;
        if (!std::filesystem::exists(path, ec)) {
            message = {0};
        } else {
            try {
                message = readFileBytes(path, "bake checkpoint");
                message.insert(message.begin(), 1);
            } catch (const Error& e) {
                const std::string text = e.what();
                message.assign(1, 2);
                message.insert(message.end(), text.begin(), text.end());
            }
        }
    }
    message = fromRankZero(d, std::move(message));
    if (message.empty()) throw InternalError("bake: the checkpoint's exchange sent nothing");
    if (message[0] == 0) return std::nullopt;
    if (message[0] == 2) throw FileError(std::string(message.begin() + 1, message.end()));
    message.erase(message.begin());
    return message;
}

// Checks a checkpoint's magic, checksum, version and key, leaving `r` after the key.
void readHeader(nimbus::ByteReader& r, std::string_view magic, const std::string& key) {
    r.requireMagic(magic, "a bake checkpoint written by nimbus");
    if (!r.checksumMatches()) r.fail("checksum: mismatch (the checkpoint is corrupted or truncated)");
    const auto version = r.get<std::uint32_t>("header");
    if (version != kVersion) r.fail("version: expected " + std::to_string(kVersion) + ", got " + std::to_string(version));
    const auto keySize = r.get<std::uint64_t>("key");
    r.need(std::size_t(keySize), "key");
    const std::string stored(reinterpret_cast<const char*>(r.bytes().data() + r.position()), std::size_t(keySize));
    r.seek(r.position() + std::size_t(keySize));
    if (stored != key)
        r.fail("key: the checkpoint is another bake's (its options, lattice, scene or binary differ from this one's); "
               "remove it or give --checkpoint another folder");
}

// A 64-bit hash as 16 hex digits.
std::string hex16(std::uint64_t h) {
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
    return text;
}

void writeFile(const std::filesystem::path& path, const nimbus::ByteWriter& w) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) throw FileError(path.parent_path().string() + ": the checkpoint folder could not be created: " + ec.message());
    writeBytesAtomically(path, w.bytes());
}

} // namespace

std::string checkpointKey(const BakeOptions& o, const lattice::ProbeField& field) {
    // Everything the passes read: the resolved options (not the thread or rank count, which
    // change no bit, nor the stages after the passes), the lattice, and the caller's key.
    nlohmann::json k;
    k["format"] = kVersion;
    k["caller"] = o.checkpointKey;
    k["order"] = o.order;
    k["spacing"] = formatNumber(o.spacing);
    k["cube_res"] = o.cubeRes;
    k["supersample"] = o.supersample;
    k["bounces"] = o.bounces;
    k["tolerance"] = formatNumber(o.tolerance);
    k["seed"] = o.seed;
    k["sparse"] = o.sparse;
    k["sparse_distance"] = formatNumber(o.sparseDistance);
    k["back_face_threshold"] = formatNumber(o.backFaceThreshold);
    k["origin"] = {formatNumber(field.layout.origin.x), formatNumber(field.layout.origin.y), formatNumber(field.layout.origin.z)};
    k["dims"] = {field.layout.dims.x, field.layout.dims.y, field.layout.dims.z};
    std::uint64_t h = kFnv1a64Basis;
    for (const glm::ivec3& b : field.bricks)
        for (int a = 0; a < 3; ++a) {
            const std::int32_t v = b[a];
            h = fnv1a64(reinterpret_cast<const std::uint8_t*>(&v), sizeof v, h);
        }
    k["bricks"] = {{"count", field.bricks.size()}, {"hash", hex16(h)}};
    k["runtime_lights"] = field.runtimeLights.size();
    k["sky_layer"] = field.hasSky;
    return k.dump();
}

std::string stageKey(const BakeOptions& o, const std::string& passKey) {
    nlohmann::json k;
    k["passes"] = passKey;
    k["levels"] = o.levels;
    k["target_error"] = formatNumber(o.targetError);
    k["max_probes"] = o.maxProbes;
    k["max_memory"] = o.maxMemory;
    k["gradients"] = int(o.gradients);
    k["measured_gradients"] = o.measuredGradients;
    k["error_points"] = o.errorPoints;
    k["error_samples"] = o.errorSamples;
    return k.dump();
}

std::filesystem::path checkpointPath(const std::filesystem::path& dir, const std::string& key) {
    return dir / ("bake-" + hex16(fnv1a64(reinterpret_cast<const std::uint8_t*>(key.data()), key.size())) + ".nckpt");
}

void saveCheckpoint(const CaptureContext& ctx, const std::filesystem::path& path, const std::string& key, const lattice::ProbeField& field,
                    const RadiosityState& state, const CheckpointProgress& progress) {
    const Distribution* d = ctx.options.distribution;
    if (d && d->rank() != 0) return;
    const std::size_t n = std::size_t(field.coefficientCount()), lights = field.runtimeLights.size();
    nimbus::ByteWriter w(kMagic);
    w.put(kVersion);
    w.put(std::uint64_t(key.size()));
    w.putBytes(key.data(), key.size());
    w.put(std::uint32_t(field.order));
    w.put(std::uint64_t(field.probeCapacity()));
    w.put(std::uint64_t(ctx.probes.size()));
    w.put(std::uint32_t(lights));
    w.put(std::uint8_t(field.hasEdgeDistances));
    w.put(std::uint8_t(field.hasSky));
    w.put(std::uint32_t(progress.passes.size()));
    for (const PassReport& p : progress.passes) {
        w.put(std::int32_t(p.pass));
        w.put(p.seconds);
        w.put(p.rays);
        w.put(p.residual);
    }
    w.put(std::uint8_t(progress.converged));
    for (std::size_t i : ctx.probes) {
        w.put(field.flags[i]);
        putFloats(w, &field.offsets[3 * i], 3);
        putFloats(w, &field.distances[i * lattice::kDistanceBins * 2], lattice::kDistanceBins * 2);
        putDoubles(w, std::span<const glm::dvec3>(&state.delta[i * n], n));
        putDoubles(w, std::span<const glm::dvec3>(&state.current[i * n], n));
        putFloats(w, field.visibilityOf(i), lights);
        if (field.hasEdgeDistances) putFloats(w, field.edgeDistanceOf(i), lights);
        if (field.hasSky) putFloats(w, field.skyOf(i), 3 * n);
        w.put(state.firstRays[i]);
    }
    w.appendChecksum();
    writeFile(path, w);
}

bool loadCheckpoint(const CaptureContext& ctx, const std::filesystem::path& path, const std::string& key, lattice::ProbeField& field,
                    RadiosityState& state, CheckpointProgress& progress) {
    const std::optional<std::vector<std::uint8_t>> file = readOnRankZero(ctx.options.distribution, path);
    if (!file) return false;
    nimbus::ByteReader r(*file, path.string());
    readHeader(r, kMagic, key);
    const std::size_t n = std::size_t(field.coefficientCount()), lights = field.runtimeLights.size();
    auto expect = [&](std::uint64_t got, std::uint64_t want, const char* what) {
        if (got != want) r.fail(std::string(what) + ": expected " + std::to_string(want) + ", got " + std::to_string(got));
    };
    expect(r.get<std::uint32_t>("order"), std::uint64_t(field.order), "order");
    expect(r.get<std::uint64_t>("probe slots"), field.probeCapacity(), "probe slots");
    expect(r.get<std::uint64_t>("probes"), ctx.probes.size(), "probes");
    expect(r.get<std::uint32_t>("runtime lights"), lights, "runtime lights");
    expect(r.get<std::uint8_t>("edge distances"), field.hasEdgeDistances ? 1 : 0, "edge distances");
    expect(r.get<std::uint8_t>("sky layer"), field.hasSky ? 1 : 0, "sky layer");
    const auto passCount = r.get<std::uint32_t>("passes");
    if (passCount < 1 || passCount > std::uint32_t(ctx.options.bounces) + 1)
        r.fail("passes: expected 1 to " + std::to_string(ctx.options.bounces + 1) + ", got " + std::to_string(passCount));
    CheckpointProgress p;
    for (std::uint32_t k = 0; k < passCount; ++k) {
        PassReport pr;
        pr.pass = r.get<std::int32_t>("passes");
        pr.seconds = r.get<double>("passes");
        pr.rays = r.get<std::uint64_t>("passes");
        pr.residual = r.get<double>("passes");
        if (pr.pass != int(k)) r.fail("passes: expected pass " + std::to_string(k) + ", got " + std::to_string(pr.pass));
        p.passes.push_back(pr);
    }
    p.converged = r.get<std::uint8_t>("converged") != 0;
    // Read into copies, so that a file that fails half-way changes nothing.
    lattice::ProbeField f = field;
    RadiosityState s = state;
    for (std::size_t i : ctx.probes) {
        f.flags[i] = r.get<std::uint8_t>("probe flags");
        if (f.flags[i] & ~std::uint8_t(lattice::kProbeValid | lattice::kProbeRelocated)) r.fail("probe flags: expected valid and relocated bits only");
        getFloats(r, &f.offsets[3 * i], 3, "probe offsets");
        getFloats(r, &f.distances[i * lattice::kDistanceBins * 2], lattice::kDistanceBins * 2, "probe distances");
        getDoubles(r, std::span<glm::dvec3>(&s.delta[i * n], n), "direct lights");
        getDoubles(r, std::span<glm::dvec3>(&s.current[i * n], n), "last pass");
        getFloats(r, f.visibilityOf(i), lights, "light visibility");
        if (f.hasEdgeDistances) getFloats(r, f.edgeDistanceOf(i), lights, "edge distances");
        if (f.hasSky) getFloats(r, f.skyOf(i), 3 * n, "sky layer");
        s.firstRays[i] = r.get<std::uint64_t>("pass-0 rays");
    }
    if (r.position() + 8 != r.size()) r.fail("size: " + std::to_string(r.size() - 8 - r.position()) + " bytes after the last probe");
    s.previous = s.current;
    if (Distribution* d = ctx.options.distribution; d && d->size() > 1) s.owner = sharedByFirstPass(ctx, s, d->size());
    field = std::move(f);
    state = std::move(s);
    rebuildGather(ctx, field, state);
    progress = std::move(p);
    return true;
}

std::filesystem::path CheckpointStages::path(const std::string& stage) const {
    std::string slug;
    for (const char c : stage) slug += std::isalnum(static_cast<unsigned char>(c)) ? c : '-';
    std::filesystem::path p = checkpointPath(mDir, mKey);
    return p.replace_filename(p.stem().string() + "-" + slug + ".nckpt");
}

std::vector<std::uint8_t> CheckpointStages::load(const std::string& stage) {
    const std::filesystem::path p = path(stage);
    const std::optional<std::vector<std::uint8_t>> file = readOnRankZero(mDistribution, p);
    if (!file) return {};
    nimbus::ByteReader r(*file, p.string());
    readHeader(r, kStageMagic, mKey);
    const auto nameSize = r.get<std::uint64_t>("stage");
    r.need(std::size_t(nameSize), "stage");
    const std::string name(reinterpret_cast<const char*>(file->data() + r.position()), std::size_t(nameSize));
    r.seek(r.position() + std::size_t(nameSize));
    if (name != stage) r.fail("stage: expected '" + stage + "', got '" + name + "'");
    const auto size = r.get<std::uint64_t>("results");
    if (size == 0 || size != r.size() - r.position() - 8) r.fail("results: expected " + std::to_string(r.size() - r.position() - 8) + " bytes, the header says " + std::to_string(size));
    return std::vector<std::uint8_t>(file->begin() + std::ptrdiff_t(r.position()), file->end() - 8);
}

void CheckpointStages::save(const std::string& stage, const std::vector<std::uint8_t>& results) {
    if (mDistribution && mDistribution->rank() != 0) return;
    nimbus::ByteWriter w(kStageMagic);
    w.put(kVersion);
    w.put(std::uint64_t(mKey.size()));
    w.putBytes(mKey.data(), mKey.size());
    w.put(std::uint64_t(stage.size()));
    w.putBytes(stage.data(), stage.size());
    w.put(std::uint64_t(results.size()));
    w.putBytes(results.data(), results.size());
    w.appendChecksum();
    writeFile(path(stage), w);
}

} // namespace nimbus::bake
