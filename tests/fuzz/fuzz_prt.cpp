// libFuzzer target for the .nprt loader (nimbus/prt/transfer_field.h). A field that parses
// is packed and shaded under a lighting turned into its frame (and its LDPRT lobes, if any, at
// rest, its neighbourhood transfer on its plane, its ground coupling), and must give finite
// values; rejection must be a nimbus::Error. As for the other checksummed formats, each input is also
// tried with its checksum repaired, which lets mutations reach the structural checks behind it.
#include <nimbus/core/checksum.h>
#include <nimbus/core/error.h>
#include <nimbus/prt/lobes.h>
#include <nimbus/prt/neighbourhood.h>
#include <nimbus/prt/transfer_field.h>
#include <nimbus/sh/rotation.h>

#include <cmath>
#include <cstdlib>
#include <vector>

namespace {
void tryParse(const std::vector<std::uint8_t>& bytes) {
    try {
        const nimbus::prt::TransferField f = nimbus::prt::parseTransferFile(bytes, "fuzz.nprt");
        const nimbus::prt::PackedTransfer p = nimbus::prt::packTransfer(f);
        std::vector<glm::vec3> world(std::size_t(f.coefficientCount()), glm::vec3(0.25f));
        world[0] = glm::vec3(3.5f);
        const std::vector<glm::vec3> lighting =
            nimbus::prt::lightingInObjectFrame(world, nimbus::sh::rotationAboutAxis(glm::dvec3(0.3, 0.9, 0.1) / std::sqrt(0.91), 0.7));
        std::vector<glm::vec3> a(f.vertexCount()), b(f.vertexCount());
        nimbus::prt::shade(f, lighting, a);
        nimbus::prt::shade(p, lighting, b);
        for (std::size_t v = 0; v < a.size(); ++v)
            for (int c = 0; c < 3; ++c)
                if (!std::isfinite(a[v][c]) || !std::isfinite(b[v][c])) std::abort(); // finite transfer, finite radiance
        if (f.lobes.lobes > 0) { // a lobe section: shade it at rest
            nimbus::prt::shadeLobes(f.lobes, {}, lighting, a);
            for (const glm::vec3& e : a)
                if (!std::isfinite(e.x) || !std::isfinite(e.y) || !std::isfinite(e.z)) std::abort();
        }
        if (f.neighbourhood.resolution > 0) // its plane, inside and outside the square
            for (const float x : {0.0f, 0.3f, -2.0f, 1e30f}) {
                const glm::vec3 e = nimbus::prt::neighbourhoodRadiance(f.neighbourhood, glm::vec3(f.neighbourhood.centreX + x * f.neighbourhood.size, 0.0f, f.neighbourhood.centreZ), lighting);
                if (!std::isfinite(e.x) || !std::isfinite(e.y) || !std::isfinite(e.z)) std::abort();
            }
        if (!f.neighbourhood.ground.empty()) { // its ground coupling, on a light floor
            nimbus::prt::shadeGround(f.neighbourhood, lighting, glm::vec3(0.9f, 0.5f, 0.1f), a);
            for (const glm::vec3& e : a)
                if (!std::isfinite(e.x) || !std::isfinite(e.y) || !std::isfinite(e.z)) std::abort();
        }
        for (const glm::uvec3& t : f.triangles)
            if (t.x >= f.vertexCount() || t.y >= f.vertexCount() || t.z >= f.vertexCount()) std::abort();
    } catch (const nimbus::Error&) {
    }
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    std::vector<std::uint8_t> bytes(data, data + size);
    tryParse(bytes);
    if (bytes.size() > 8) {
        const std::uint64_t sum = nimbus::fnv1a64(bytes.data(), bytes.size() - 8);
        for (int i = 0; i < 8; ++i) bytes[bytes.size() - 8 + std::size_t(i)] = std::uint8_t(sum >> (8 * i));
        tryParse(bytes);
    }
    return 0;
}
