// Writes the fuzzer's seed corpus: small valid .nprobe files covering the format's options
// (orders 1–4, with and without gradients and distance statistics, sparse bricks, relocated
// and filled probes, a one-probe-thick lattice, light layers (sphere and rect ones too), a finer
// level, a sky layer, shadow-edge distances, version 1 files with the old 2×2 distance bins,
// version 9 files in half floats, some with 8-bit distances),
// plus truncations of one of them.
// Usage: make_seeds DIR
#include "probe_builders.h"

#include <nimbus/lattice/probe_field.h>

#include <cstdio>
#include <fstream>
#include <string>

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_seeds DIR\n");
        return 2;
    }
    const std::filesystem::path dir = argv[1];
    std::filesystem::create_directories(dir);
    int count = 0;
    auto write = [&](const std::vector<std::uint8_t>& bytes) {
        std::ofstream(dir / ("seed" + std::to_string(count++) + ".nprobe"), std::ios::binary)
            .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    };
    std::vector<std::uint8_t> last;
    for (int order = 1; order <= 4; ++order)
        for (const glm::ivec3 dims : {glm::ivec3(2, 2, 2), glm::ivec3(5, 1, 3)})
            for (int variant = 0; variant < 3; ++variant) {
                nimbus::lattice::ProbeField f = nimbus::test::syntheticField(order, dims, std::uint64_t(order * 10 + variant));
                f.hasGradients = variant != 1;
                f.hasDistances = variant != 2;
                if (!f.hasGradients) f.gradients.clear();
                if (!f.hasDistances) f.distances.clear();
                f.bakeParameters = "{\"seed\": " + std::to_string(variant) + "}";
                last = nimbus::lattice::serializeProbeFile(f);
                write(last);
                { // version 9: the same in half floats (with 8-bit distances for odd orders)
                    nimbus::lattice::ProbeField half = f;
                    half.encoding = order % 2 ? nimbus::lattice::Encoding::HalfD8 : nimbus::lattice::Encoding::Half;
                    nimbus::lattice::applyEncoding(half);
                    write(nimbus::lattice::serializeProbeFile(half));
                    nimbus::lattice::ProbeField ratios = f; // the SH as 8-bit ratios
                    ratios.encoding = nimbus::lattice::Encoding::Q8D8;
                    nimbus::lattice::applyEncoding(ratios);
                    write(nimbus::lattice::serializeProbeFile(ratios));
                    if (order == 3) { // and in the ZH3 layout (gradients too), in both
                        for (nimbus::lattice::ProbeField* z : {&half, &ratios}) {
                            z->shLayout = nimbus::lattice::ShLayout::Zh3;
                            nimbus::lattice::applyEncoding(*z);
                            write(nimbus::lattice::serializeProbeFile(*z));
                        }
                    }
                }
                if (f.hasDistances) { // the same as version 1 wrote it, with 2×2 bins a face
                    std::vector<float> legacy(f.probeCapacity() * nimbus::lattice::kLegacyDistanceBins * 2);
                    for (std::size_t k = 0; k < legacy.size(); ++k) legacy[k] = f.distances[k % f.distances.size()];
                    write(nimbus::test::versionOneBytes(f, legacy));
                }
                if (variant == 0) { // version 2: the same field with light layers
                    nimbus::test::addRuntimeLights(f, std::uint64_t(order));
                    write(nimbus::lattice::serializeProbeFile(f));
                    nimbus::test::addAreaRuntimeLights(f); // version 6: sphere and rect lights beside them
                    write(nimbus::lattice::serializeProbeFile(f));
                }
                if (variant == 1) { // version 3: a finer level over the whole lattice
                    nimbus::lattice::ProbeField fine = nimbus::test::syntheticField(order, f.levelLayout(1).dims, std::uint64_t(order * 10 + 7));
                    fine.layout = f.levelLayout(1);
                    fine.hasGradients = false;
                    fine.gradients.clear();
                    fine.hasDistances = f.hasDistances;
                    if (!fine.hasDistances) fine.distances.clear();
                    for (std::size_t i = 0; i < fine.flags.size(); i += 3) fine.flags[i] |= nimbus::lattice::kProbeRefined;
                    f.levels.push_back(std::move(fine));
                    write(nimbus::lattice::serializeProbeFile(f));
                    // version 5: the same with a sky layer on every level
                    for (std::size_t k = 0; k <= f.levels.size(); ++k) {
                        nimbus::lattice::ProbeField& l = f.level(k);
                        l.hasSky = true;
                        l.sky.resize(l.sh.size());
                        for (std::size_t i = 0; i < l.sky.size(); ++i) l.sky[i] = 0.5f * l.sh[i];
                    }
                    write(nimbus::lattice::serializeProbeFile(f));
                    // version 7: runtime lights with their shadow-edge distances on every level
                    nimbus::test::addRuntimeLights(f, std::uint64_t(order + 1));
                    for (nimbus::lattice::ProbeField& l : f.levels) {
                        l.runtimeLights = f.runtimeLights;
                        l.visibility.assign(l.probeCapacity() * f.runtimeLights.size(), 0.5f);
                    }
                    nimbus::test::addEdgeDistances(f, std::uint64_t(order + 2));
                    write(nimbus::lattice::serializeProbeFile(f));
                    // version 8: the finer level spanning level 0's cells, to the domain's faces
                    nimbus::lattice::ProbeField spanning = f;
                    spanning.levelsSpanCells = true;
                    nimbus::lattice::ProbeField& l1 = spanning.levels[0];
                    nimbus::lattice::ProbeField grown = nimbus::test::syntheticField(order, spanning.levelLayout(1).dims, std::uint64_t(order * 10 + 8));
                    l1.layout = spanning.levelLayout(1);
                    l1.allocate(grown.bricks);
                    l1.sh = grown.sh;
                    l1.offsets = grown.offsets;
                    if (l1.hasDistances) l1.distances = grown.distances;
                    l1.flags = grown.flags;
                    for (std::size_t i = 0; i < l1.flags.size(); i += 3) l1.flags[i] |= nimbus::lattice::kProbeRefined;
                    l1.visibility.assign(l1.probeCapacity() * f.runtimeLights.size(), 0.5f);
                    l1.edgeDistance.assign(l1.probeCapacity() * f.runtimeLights.size(), 0.0f);
                    if (l1.hasSky)
                        for (std::size_t i = 0; i < l1.sky.size(); ++i) l1.sky[i] = 0.5f * l1.sh[i];
                    write(nimbus::lattice::serializeProbeFile(spanning));
                    (void)nimbus::lattice::parseProbeFile(nimbus::lattice::serializeProbeFile(spanning), "version 8 seed"); // it is valid
                    // version 9: every section of it in half floats, then its distances in 8 bits, then its SH as ratios
                    for (const auto e : {nimbus::lattice::Encoding::Half, nimbus::lattice::Encoding::HalfD8, nimbus::lattice::Encoding::Q8D8}) {
                        nimbus::lattice::ProbeField encoded = spanning;
                        encoded.encoding = e;
                        nimbus::lattice::applyEncoding(encoded);
                        write(nimbus::lattice::serializeProbeFile(encoded));
                        (void)nimbus::lattice::parseProbeFile(nimbus::lattice::serializeProbeFile(encoded), "version 9 seed");
                        if (order == 3) { // the ZH3 layout: levels, sky layer and all
                            encoded.shLayout = nimbus::lattice::ShLayout::Zh3;
                            nimbus::lattice::applyEncoding(encoded);
                            write(nimbus::lattice::serializeProbeFile(encoded));
                            (void)nimbus::lattice::parseProbeFile(nimbus::lattice::serializeProbeFile(encoded), "version 9 ZH3 seed");
                        }
                    }
                }
            }
    for (std::size_t cut : {std::size_t(0), std::size_t(7), std::size_t(64), last.size() / 2, last.size() - 1})
        write(std::vector<std::uint8_t>(last.begin(), last.begin() + std::ptrdiff_t(cut)));
    std::printf("make_seeds: wrote %d files to %s\n", count, dir.string().c_str());
    return 0;
}
