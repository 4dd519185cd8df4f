// libFuzzer target for the .nprobe loader and the runtime sampler behind it.
//
// Every input must either be rejected with a clear message naming the file and the section
// (by the exception-free parser, and as the same nimbus::FileError by the throwing one) or
// load; a file that loads is then sampled at points in, on and outside its lattice with
// every option, so an accepted-but-inconsistent file that would read out of
// bounds is caught too (ASan/UBSan in this build). Anything else — a crash, a sanitizer
// report, another exception type — is a bug; its input goes to tests/fuzz/regressions/.
#include <nimbus/core/error.h>
#include <nimbus/lattice/probe_field.h>
#include <nimbus/runtime/probe_volume.h>

#include <glm/vec3.hpp>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

void sampleEverywhere(nimbus::lattice::ProbeField field) {
    nimbus::runtime::ProbeVolume volume(std::move(field));
    if (volume.hasSky()) volume.relightSky(glm::vec3(0.5f, 1.0f, 2.0f)); // the sky layer relit
    const auto& L = volume.field().layout;
    const glm::vec3 lo(L.origin), hi = lo + float(L.spacing) * glm::vec3(L.dims - 1);
    const glm::vec3 points[] = {lo, hi, 0.5f * (lo + hi), lo - 1.0f, hi + 1.0f, glm::vec3(0.0f), 0.3f * lo + 0.7f * hi};
    std::vector<glm::vec3> sh(std::size_t(volume.order() * volume.order()));
    float sum = 0.0f;
    for (const glm::vec3& p : points)
        for (bool gradients : {false, true})
            for (bool leak : {false, true})
                for (auto outside : {nimbus::runtime::Outside::Clamp, nimbus::runtime::Outside::Fade}) {
                    const nimbus::runtime::SampleOptions o{gradients, leak, outside, 0.5f};
                    sum += volume.irradiance(p, {0.0f, 1.0f, 0.0f}, o).x;
                    sum += volume.irradianceScalar(p, {0.3f, -0.2f, 0.9f}, o).y;
                    volume.radianceSH(p, {1.0f, 0.0f, 0.0f}, o, sh);
                    sum += volume.skyIrradiance(p, {0.0f, 0.0f, 1.0f}, o).x;
                    sum += sh[0].z;
                }
    volatile float sink = sum; // keep the work
    (void)sink;
}


// Parses `bytes` with the exception-free parser; a file that loads is sampled. A rejection
// must carry a message naming the file; with exceptions, the throwing parser must throw a
// nimbus::Error with the same text (one parser, two ways out).
void parseAndSample(const std::vector<std::uint8_t>& bytes) {
    nimbus::lattice::ParseResult parsed = nimbus::lattice::tryParseProbeFile(bytes, "fuzz.nprobe");
    if (!parsed && parsed.error.rfind("fuzz.nprobe: ", 0) != 0) {
        std::fprintf(stderr, "fuzz_probe_file: a rejection without the file's name: %s\n", parsed.error.c_str());
        std::abort();
    }
#if NIMBUS_EXCEPTIONS
    std::string thrown;
    try {
        (void)nimbus::lattice::parseProbeFile(bytes, "fuzz.nprobe");
    } catch (const nimbus::Error& e) {
        thrown = e.what();
    }
    if (thrown != parsed.error) {
        std::fprintf(stderr, "fuzz_probe_file: the parsers disagree:\n  tried:  %s\n  thrown: %s\n", parsed.error.c_str(), thrown.c_str());
        std::abort();
    }
#endif
    if (parsed) sampleEverywhere(std::move(*parsed.field));
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    parseAndSample(bytes);
    // The checksum (the last 8 bytes, FNV-1a of the rest) rejects almost every mutation at
    // once; repaired, the mutations reach the structural checks behind it.
    if (bytes.size() > 8) {
        const std::uint64_t sum = nimbus::lattice::fnv1a64(bytes.data(), bytes.size() - 8);
        for (int i = 0; i < 8; ++i) bytes[bytes.size() - 8 + std::size_t(i)] = std::uint8_t(sum >> (8 * i));
        parseAndSample(bytes);
    }
    return 0;
}
