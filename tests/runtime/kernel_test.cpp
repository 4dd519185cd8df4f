// The runtime's batch kernel against its scalar path on synthetic fields: GLM, the runtime and
// GoogleTest alone, so that it builds and runs wherever the runtime does (docs/build.md: the
// aarch64 cross build runs it under qemu, the clang build natively).
#include "probe_builders.h"

#include <nimbus/core/allocator.h>
#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/random.h>
#include <nimbus/runtime/probe_volume.h>
#include <nimbus/runtime/volume_slot.h>

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <iterator>
#include <new>
#include <string>
#include <thread>
#include <vector>

using namespace nimbus;

namespace {
using test::randomDirection;
using test::syntheticField;
} // namespace

// The SIMD batch kernel, and its general path alone (irradianceBatchGeneral, without the
// specialisations of Note [Plain cells]), against the straightforward scalar path (radianceSH,
// then the clamped-cosine convolution and the basis) at every order the file allows, with every option,
// at points inside, on the faces of and outside the lattice, with polar, grazing and zero
// normals. kRounding: both are float with a different summation order; the terms are O(1)
// (random SH in [−1, 1], |Y| ≤ 1.3 at order 8, gradients × 0.4 m), so a sum of ≤ 64 × 8 of
// them agrees to ~1e-5; 1e-4 × max(1, |E|) leaves margin and still catches any wrong weight,
// corner or coefficient (those change E by O(0.1)).
TEST(Runtime, BatchKernelMatchesTheScalarPathOnSyntheticFields) {
    // Every block width the machine runs (Note [Wide blocks]: 16 lanes with AVX-512, and 8).
    for (const int lanes : {0, 8}) {
        runtime::setBatchLanes(lanes);
        SCOPED_TRACE("lanes " + std::to_string(runtime::batchLanes()));
        constexpr double kRounding = 1e-4;
        for (int order = 1; order <= 8; ++order)
            for (const glm::ivec3 dims : {glm::ivec3(9, 6, 7), glm::ivec3(1, 5, 3)}) {
                runtime::ProbeVolume v(syntheticField(order, dims, std::uint64_t(order)));
                std::vector<glm::vec3> ambient(std::size_t(order * order), glm::vec3(0.3f, 0.2f, 0.1f));
                v.setFallback(ambient);
                SplitMix64 rng(std::uint64_t(100 + order));
                const glm::vec3 lo = glm::vec3(v.field().layout.origin) - 0.5f;
                const glm::vec3 ext = 0.4f * glm::vec3(dims - 1) + 1.0f;
                const std::size_t n = 203; // not a multiple of 4, 8 or 16 lanes
                std::vector<float> in[6], out[3];
                std::vector<bool> onProbe(n);
                for (auto& a : in) a.resize(n);
                for (auto& a : out) a.resize(n);
                for (std::size_t i = 0; i < n; ++i) {
                    // Inside, or outside across one face: clamping two axes puts points on lattice
                    // edges, where the direction to an unrelocated probe can tie two distance bins
                    // exactly and float rounding may break the tie either way (both are right).
                    const glm::vec3 inner = glm::vec3(v.field().layout.origin) + 0.4f * glm::vec3(dims - 1) *
                                            glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
                    glm::vec3 p = inner;
                    if (i % 3 == 0) p[int(i / 3) % 3] = lo[int(i / 3) % 3] + ext[int(i / 3) % 3] * float(rng.uniform());
                    onProbe[i] = i % 7 == 0;
                    if (onProbe[i]) p = glm::vec3(v.field().layout.position(glm::ivec3(int(i) % dims.x, 0, dims.z - 1)));
                    glm::vec3 nrm = randomDirection(rng) * float(0.5 + rng.uniform());
                    if (i % 11 == 0) nrm = glm::vec3(0.0f);                            // zero: +Y
                    if (i % 13 == 0) nrm = glm::vec3(0.0f, 0.0f, i % 2 ? 1.0f : -1.0f); // polar
                    if (i % 17 == 0) nrm = glm::vec3(1.0f, 1e-7f, 0.0f);               // grazing
                    for (int a = 0; a < 3; ++a) {
                        in[a][i] = p[a];
                        in[3 + a][i] = nrm[a];
                    }
                }
                for (bool gradients : {false, true})
                    for (bool leak : {false, true})
                        for (runtime::Outside outside : {runtime::Outside::Clamp, runtime::Outside::Fade})
                            for (bool general : {false, true}) {
                            const runtime::SampleOptions o{gradients, leak, outside, 0.3f};
                            if (general)
                                v.irradianceBatchGeneral(in[0], in[1], in[2], in[3], in[4], in[5], out[0], out[1], out[2], o);
                            else
                                v.irradianceBatch(in[0], in[1], in[2], in[3], in[4], in[5], out[0], out[1], out[2], o);
                            for (std::size_t i = 0; i < n; ++i) {
                                // At a probe, the directions to its unrelocated neighbours lie exactly on
                                // distance-bin edges, and a 1-ulp difference picks either bin.
                                if (leak && onProbe[i]) continue;
                                const glm::vec3 ref = v.irradianceScalar({in[0][i], in[1][i], in[2][i]}, {in[3][i], in[4][i], in[5][i]}, o);
                                for (int c = 0; c < 3; ++c) {
                                    ASSERT_TRUE(std::isfinite(out[c][i]));
                                    ASSERT_NEAR(double(out[c][i]), double(ref[c]), kRounding * std::max(1.0, double(glm::length(ref))))
                                        << "order " << order << " dims " << dims.x << " gradients " << gradients << " leak " << leak
                                        << " fade " << (outside == runtime::Outside::Fade) << " general " << general << " point " << i;
                                }
                            }
                        }
            }
    }
    runtime::setBatchLanes(0);
}

// Which copy of the kernel runs and at what width (Note [Kernel copies]): consistent with each
// other and with setBatchLanes(), and, where NIMBUS_EXPECT_KERNEL_ISA names the copy (CI runs
// this test under qemu-x86_64 with a Haswell and a Nehalem CPU, docs/build.md), that copy.
TEST(Runtime, BatchKernelRunsTheCopyTheCpuHas) {
    const std::string isa = runtime::batchKernelIsa();
    RecordProperty("isa", isa);
    std::printf("batch kernel: %s, %d lanes\n", isa.c_str(), runtime::batchLanes());
    if (const char* want = std::getenv("NIMBUS_EXPECT_KERNEL_ISA")) {
        EXPECT_EQ(isa, want);
    }
    const int wide = isa == "x86-64-v4" ? 16 : isa == "aarch64" ? 4 : isa == "scalar" ? 1 : 8;
    EXPECT_EQ(runtime::batchLanes(), wide);
    runtime::setBatchLanes(8);
    EXPECT_EQ(runtime::batchLanes(), wide == 16 ? 8 : wide);
    runtime::setBatchLanes(0);
    EXPECT_EQ(runtime::batchLanes(), wide);
}

// Fog on the batch kernel (inScatteringBatch: the phase's zonal harmonics in place of the
// cosine's, no normal term, the runtime lights weighted by the phase and, in half the runs,
// each dimmed by a transmittance per point) against the scalar inScattering, at every order, with every option, delta and area runtime lights, points inside
// and outside the lattice, and g from −0.5 to 0.85; to kRounding as above (the lights' terms are
// O(1e3) there, so the bound is relative to |S|).
TEST(Runtime, FogBatchMatchesTheScalarPath) {
    // Every block width the machine runs (Note [Wide blocks]: 16 lanes with AVX-512, and 8).
    for (const int lanes : {0, 8}) {
        runtime::setBatchLanes(lanes);
        SCOPED_TRACE("lanes " + std::to_string(runtime::batchLanes()));
        constexpr double kRounding = 1e-4;
        for (int order = 1; order <= 8; ++order)
            for (int lights = 0; lights < 3; ++lights) {
                lattice::ProbeField f = syntheticField(order, {7, 5, 6}, std::uint64_t(order) + 50);
                if (lights == 1) test::addRuntimeLights(f, 5);
                if (lights == 2) test::addAreaRuntimeLights(f);
                runtime::ProbeVolume v(std::move(f));
                v.setFallback(std::vector<glm::vec3>(std::size_t(order * order), glm::vec3(0.3f, 0.2f, 0.1f)));
                SplitMix64 rng(std::uint64_t(300 + order * 3 + lights));
                const glm::vec3 lo = glm::vec3(v.field().layout.origin) - 0.5f;
                const glm::vec3 ext = 0.4f * glm::vec3(6, 4, 5) + 1.0f;
                const std::size_t n = 101;
                std::vector<float> in[6], out[3];
                for (auto& a : in) a.resize(n);
                for (auto& a : out) a.resize(n);
                std::vector<float> transmittance(v.runtimeLights().size() * n);
                for (float& t : transmittance) t = rng.uniform() < 0.2 ? 0.0f : float(rng.uniform());
                for (std::size_t i = 0; i < n; ++i) {
                    const glm::vec3 p = lo + ext * glm::vec3(float(rng.uniform()), float(rng.uniform()), float(rng.uniform()));
                    glm::vec3 d = randomDirection(rng) * float(0.5 + rng.uniform());
                    if (i % 13 == 0) d = glm::vec3(0.0f, 0.0f, i % 2 ? 1.0f : -1.0f); // polar
                    for (int a = 0; a < 3; ++a) {
                        in[a][i] = p[a];
                        in[3 + a][i] = d[a];
                    }
                }
                for (const float g : {-0.5f, 0.3f, 0.85f})
                    for (bool gradients : {false, true})
                        for (bool leak : {false, true})
                            for (runtime::Outside outside : {runtime::Outside::Clamp, runtime::Outside::Fade}) {
                                const runtime::SampleOptions o{gradients, leak, outside, 0.3f};
                                // With lights, half the runs dim each light by a transmittance per point
                                // (the fog's own shadow), against the scalar path's overload.
                                const bool shadowed = lights > 0 && gradients == leak;
                                if (shadowed) v.inScatteringBatch(in[0], in[1], in[2], in[3], in[4], in[5], g, out[0], out[1], out[2], transmittance, o);
                                else v.inScatteringBatch(in[0], in[1], in[2], in[3], in[4], in[5], g, out[0], out[1], out[2], o);
                                for (std::size_t i = 0; i < n; ++i) {
                                    std::vector<float> t(v.runtimeLights().size());
                                    for (std::size_t l = 0; l < t.size(); ++l) t[l] = transmittance[l * n + i];
                                    const glm::vec3 p(in[0][i], in[1][i], in[2][i]), d(in[3][i], in[4][i], in[5][i]);
                                    const glm::vec3 ref = shadowed ? v.inScattering(p, d, g, t, o) : v.inScattering(p, d, g, o);
                                    for (int c = 0; c < 3; ++c) {
                                        ASSERT_TRUE(std::isfinite(out[c][i]));
                                        ASSERT_NEAR(double(out[c][i]), double(ref[c]), kRounding * std::max(1.0, double(glm::length(ref))))
                                            << "order " << order << " lights " << lights << " g " << g << " gradients " << gradients << " leak "
                                            << leak << " fade " << (outside == runtime::Outside::Fade) << " point " << i;
                                    }
                                }
                            }
            }
    }
    runtime::setBatchLanes(0);
}

// A point's result must not depend on the other points of its SIMD block (which decide how
// many passes the block takes): the same point among coherent and among random neighbours.
TEST(Runtime, BatchResultDoesNotDependOnTheNeighbours) {
    // Every block width the machine runs (Note [Wide blocks]: 16 lanes with AVX-512, and 8).
    for (const int lanes : {0, 8}) {
        runtime::setBatchLanes(lanes);
        SCOPED_TRACE("lanes " + std::to_string(runtime::batchLanes()));
        const runtime::ProbeVolume v(syntheticField(3, {9, 6, 7}, 3));
        SplitMix64 rng(9);
        const glm::vec3 probe(0.1f, 1.3f, 3.1f), normal = glm::normalize(glm::vec3(0.3f, 0.8f, -0.5f));
        std::vector<float> px(8), py(8), pz(8), nx(8), ny(8), nz(8), r(8), g(8), b(8);
        std::vector<float> seen;
        for (int trial = 0; trial < 20; ++trial) {
            for (int l = 0; l < 8; ++l) {
                const float spread = trial % 2 ? 3.0f : 0.01f;
                px[std::size_t(l)] = probe.x + spread * float(rng.uniform());
                py[std::size_t(l)] = probe.y + spread * float(rng.uniform());
                pz[std::size_t(l)] = probe.z + spread * float(rng.uniform());
                const glm::vec3 d = randomDirection(rng);
                nx[std::size_t(l)] = d.x;
                ny[std::size_t(l)] = d.y;
                nz[std::size_t(l)] = d.z;
            }
            const std::size_t slot = std::size_t(trial % 8);
            px[slot] = probe.x, py[slot] = probe.y, pz[slot] = probe.z;
            nx[slot] = normal.x, ny[slot] = normal.y, nz[slot] = normal.z;
            for (bool gradients : {false, true}) {
                v.irradianceBatch(px, py, pz, nx, ny, nz, r, g, b, {gradients, true});
                seen.push_back(g[slot]);
            }
        }
        for (std::size_t i = 2; i < seen.size(); ++i) EXPECT_EQ(seen[i], seen[i % 2]) << i;
    }
    runtime::setBatchLanes(0);
}

// Extremes: far and huge coordinates (clamped, gradients included), a cell whose probes are
// all unusable.
TEST(Runtime, BatchKernelIsFiniteAtTheExtremes) {
    // Every block width the machine runs (Note [Wide blocks]: 16 lanes with AVX-512, and 8).
    for (const int lanes : {0, 8}) {
        runtime::setBatchLanes(lanes);
        SCOPED_TRACE("lanes " + std::to_string(runtime::batchLanes()));
        lattice::ProbeField f = syntheticField(3, {4, 4, 4}, 4);
        for (std::size_t i = 0; i < f.probeCapacity(); ++i)
            if (f.probeCoord(i).x < 2) f.flags[i] = 0; // the x < 2 half is unusable
        const runtime::ProbeVolume v(std::move(f));
        for (const glm::vec3 p : {glm::vec3(1e30f, -1e30f, 1e30f), glm::vec3(-1e6f), glm::vec3(-1.0f, 0.5f, 2.0f), glm::vec3(-0.9f, 0.6f, 2.1f)})
            for (bool leak : {false, true}) {
                const glm::vec3 e = v.irradiance(p, {0, 0, 1}, {true, leak});
                const glm::vec3 ref = v.irradianceScalar(p, {0, 0, 1}, {true, leak});
                for (int c = 0; c < 3; ++c) {
                    EXPECT_TRUE(std::isfinite(e[c])) << p.x;
                    EXPECT_NEAR(double(e[c]), double(ref[c]), 1e-4 * std::max(1.0, double(glm::length(ref)))) << p.x;
                }
            }
        // Cell (0,0,0) has no usable probe: zero light, not a division by zero.
        EXPECT_EQ(v.irradiance({-0.9f, 0.6f, 2.1f}, {0, 1, 0}), glm::vec3(0.0f));
    }
    runtime::setBatchLanes(0);
}

#if NIMBUS_EXCEPTIONS
// The message `load` throws as a nimbus::Error ("nothing thrown" if none).
template <class Load>
std::string thrownBy(Load&& load) {
    try {
        load();
    } catch (const Error& e) {
        return e.what();
    }
    return "nothing thrown";
}
#endif

// Loading from bytes in memory gives the volume loading the file gives, and the
// exception-free loaders return the very message the throwing ones throw.
TEST(Runtime, LoadsFromMemoryAndWithoutExceptions) {
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(syntheticField(3, {5, 4, 3}, 7));
    const runtime::ProbeVolume fromField(lattice::parseProbeFile(bytes, "field"));
    const runtime::ProbeVolume fromBytes = runtime::ProbeVolume::fromBytes(bytes, "pak:level");
    const runtime::LoadResult tried = runtime::ProbeVolume::tryFromBytes(bytes);
    ASSERT_TRUE(tried) << tried.error;
    EXPECT_TRUE(tried.error.empty());
    SplitMix64 rng(5);
    for (int i = 0; i < 50; ++i) {
        const glm::vec3 p(1.6f * float(rng.uniform()), 1.2f * float(rng.uniform()), 0.8f * float(rng.uniform())), n = randomDirection(rng);
        const glm::vec3 e = fromField.irradiance(p, n);
        EXPECT_EQ(fromBytes.irradiance(p, n), e);
        EXPECT_EQ(tried.volume->irradiance(p, n), e);
    }

    // What each corruption must say (the exception-free path is all there is without
    // exceptions; with them, the throwing loaders must throw the very same text).
    std::vector<std::uint8_t> badMagic = bytes, badSum = bytes;
    badMagic[0] = 'X';
    badSum[100] ^= 1;
    const std::vector<std::uint8_t> truncated(bytes.begin(), bytes.begin() + 40);
    const struct {
        const std::vector<std::uint8_t>* bytes;
        const char* says;
    } corrupt[] = {{&truncated, "pak:level: truncated"}, {&badMagic, "pak:level: header: not a nimbus probe file"}, {&badSum, "pak:level: checksum: mismatch"}};
    for (const auto& c : corrupt) {
        const runtime::LoadResult bad = runtime::ProbeVolume::tryFromBytes(*c.bytes, "pak:level");
        EXPECT_FALSE(bad);
        EXPECT_FALSE(bad.volume.has_value());
        EXPECT_EQ(bad.error.rfind(c.says, 0), 0u) << bad.error;
#if NIMBUS_EXCEPTIONS
        EXPECT_EQ(bad.error, thrownBy([&] { (void)runtime::ProbeVolume::fromBytes(*c.bytes, "pak:level"); }));
#endif
    }
    const runtime::LoadResult missing = runtime::ProbeVolume::tryLoad("/nonexistent/level.nprobe");
    EXPECT_FALSE(missing);
    EXPECT_EQ(missing.error, "/nonexistent/level.nprobe: no such file (cannot open the probe file)");
#if NIMBUS_EXCEPTIONS
    EXPECT_EQ(missing.error, thrownBy([] { (void)runtime::ProbeVolume::load("/nonexistent/level.nprobe"); }));
#endif
}

// A caller-supplied allocator (nimbus/core/allocator.h): a counting arena sees every array of
// a loaded volume — at least the bytes the volume reports holding, the light list (std::vector
// of names) aside, of which this field has none — gets every block back when the volume goes,
// and the volume samples bit for bit as one from the default heap. Changing the allocator is
// refused while its memory is held; an allocator that refuses a block fails the load with a
// message, not a crash.
namespace {
struct Arena {
    std::size_t held = 0, peak = 0, blocks = 0, limit = ~std::size_t(0);
};
void* arenaAllocate(std::size_t bytes, std::size_t alignment, void* user) {
    Arena& a = *static_cast<Arena*>(user);
    if (a.held + bytes > a.limit) return nullptr;
    a.held += bytes;
    a.peak = std::max(a.peak, a.held);
    ++a.blocks;
    return ::operator new(bytes, std::align_val_t(alignment));
}
void arenaDeallocate(void* memory, std::size_t bytes, std::size_t alignment, void* user) {
    static_cast<Arena*>(user)->held -= bytes;
    ::operator delete(memory, std::align_val_t(alignment));
}
} // namespace

TEST(Runtime, ProbeDataComesFromTheCallersAllocator) {
    const std::vector<std::uint8_t> bytes = lattice::serializeProbeFile(syntheticField(3, {9, 6, 5}, 11));
    const std::size_t before = heldBytes(); // what this process's other objects hold (none expected)
    ASSERT_EQ(before, 0u) << "a test left probe data alive";
    std::vector<glm::vec3> expected;
    const glm::vec3 points[] = {{0.3f, 0.2f, 0.1f}, {1.7f, 1.1f, 0.9f}, {3.9f, 2.4f, 1.9f}};
    {
        const runtime::ProbeVolume plain = runtime::ProbeVolume::fromBytes(bytes);
        for (const glm::vec3& p : points) expected.push_back(plain.irradiance(p, {0.0f, 0.6f, 0.8f}));
    }
    Arena arena;
    ASSERT_TRUE(setAllocator({arenaAllocate, arenaDeallocate, &arena}));
    {
        runtime::LoadResult loaded = runtime::ProbeVolume::tryFromBytes(bytes, "pak:level");
        ASSERT_TRUE(loaded) << loaded.error;
        EXPECT_GT(arena.blocks, 10u);
        EXPECT_EQ(arena.held, heldBytes());
        EXPECT_GE(arena.held, loaded.volume->bytes());
        for (std::size_t i = 0; i < std::size(points); ++i) EXPECT_EQ(loaded.volume->irradiance(points[i], {0.0f, 0.6f, 0.8f}), expected[i]) << i;
        EXPECT_FALSE(setAllocator({})) << "refused while the arena's blocks are held";
        EXPECT_FALSE(setAllocator({arenaAllocate, nullptr, &arena})) << "one function alone";
    }
    EXPECT_EQ(arena.held, 0u);
    EXPECT_EQ(heldBytes(), 0u);
#if NIMBUS_EXCEPTIONS
    arena.limit = arena.peak / 2; // an arena too small for the volume
    const runtime::LoadResult refused = runtime::ProbeVolume::tryFromBytes(bytes, "pak:level");
    EXPECT_FALSE(refused);
    EXPECT_EQ(refused.error.rfind("pak:level: out of memory", 0), 0u) << refused.error;
    EXPECT_EQ(arena.held, 0u) << "a failed load gives back what it took";
#endif
    EXPECT_TRUE(setAllocator({}));
}

// Hot reload (nimbus/runtime/volume_slot.h): four threads sample through the slot while the
// main thread replaces the volume 200 times, alternating two uniform fields (radiance 1 and 2,
// E = π and 2π). Every sample is one of the two exactly — never a mix, never freed memory —
// and every reader saw both. Run under ThreadSanitizer in CI (build-runtime-tsan).
TEST(Runtime, AVolumeSlotSwapsBakesWhileThreadsSample) {
    auto uniform = [](float radiance) {
        lattice::ProbeField f;
        f.order = 2;
        f.layout.dims = {2, 2, 2};
        f.allocate({{0, 0, 0}});
        for (std::size_t i = 0; i < f.probeCapacity(); ++i)
            if (f.inLattice(i)) {
                f.flags[i] = lattice::kProbeValid;
                for (int c = 0; c < 3; ++c) f.shOf(i)[c] = radiance * float(std::sqrt(4.0 * kPi));
            }
        return std::make_shared<const runtime::ProbeVolume>(std::move(f));
    };
    const std::shared_ptr<const runtime::ProbeVolume> one = uniform(1.0f), two = uniform(2.0f);
    const float e1 = one->irradiance({0.5f, 0.5f, 0.5f}, {0, 1, 0}).x, e2 = two->irradiance({0.5f, 0.5f, 0.5f}, {0, 1, 0}).x;
    ASSERT_NEAR(e1, kPi, 1e-5);
    ASSERT_NEAR(e2, 2 * kPi, 1e-5);
    runtime::VolumeSlot slot(one);
    std::atomic<bool> done{false};
    std::atomic<int> torn{0};
    std::vector<std::array<int, 2>> seen(4, {0, 0});
    std::vector<std::thread> readers;
    for (std::size_t t = 0; t < seen.size(); ++t)
        readers.emplace_back([&, t] {
            std::vector<float> p(64, 0.5f), n(64, 0.0f), ny(64, 1.0f), r(64), g(64), b(64);
            while (!done.load(std::memory_order_acquire) || seen[t][0] == 0 || seen[t][1] == 0) {
                const std::shared_ptr<const runtime::ProbeVolume> v = slot.get();
                v->irradianceBatch(p, p, p, n, ny, n, r, g, b);
                for (float e : r) {
                    if (e == e1) ++seen[t][0];
                    else if (e == e2) ++seen[t][1];
                    else ++torn;
                }
                if (done.load(std::memory_order_acquire) && (seen[t][0] == 0 || seen[t][1] == 0)) slot.replace(seen[t][0] ? two : one);
            }
        });
    for (int k = 0; k < 200; ++k) {
        slot.replace(k % 2 ? one : two);
        std::this_thread::yield();
    }
    done.store(true, std::memory_order_release);
    for (std::thread& t : readers) t.join();
    EXPECT_EQ(torn.load(), 0);
    for (const auto& s : seen) EXPECT_TRUE(s[0] > 0 && s[1] > 0);
}
