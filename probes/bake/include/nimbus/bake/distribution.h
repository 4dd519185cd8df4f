// nimbus/bake/distribution.h — one bake's work shared among processes (docs/distributed.md).
//
// Every item a bake computes in parallel — a probe's capture in a pass, a finer level's
// capture, an error point's reference — is seeded by the item, never by the thread that
// computes it, so it has the same bits on any process. A distributed bake therefore gives
// each stage's items to the ranks by cost, and after the stage every rank holds every item's
// result; all ranks then run the same serial steps on the same data, and rank 0 writes what
// the single process writes, byte for byte. The bake library knows nothing of MPI: it calls a
// Distribution, which the command line implements over MPI (tools/nimbus/mpi_distribution.h).
//
// Thread-safety: a Distribution is called from the bake's own thread only (its exchanges are
// collective: every rank calls them in the same order).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

namespace nimbus::bake {

class Distribution {
public:
    virtual ~Distribution() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    /// Collective: every rank's `mine`, in rank order, on every rank.
    virtual std::vector<std::vector<std::uint8_t>> allGather(const std::vector<std::uint8_t>& mine) = 0;
};

/// Item i's rank for items of cost `cost[i]` (≥ 0) over `ranks`: runs of consecutive items
/// (neighbouring probes trace neighbouring geometry) of about equal total cost, the first
/// rank's first. Deterministic: a function of the costs alone.
std::vector<int> shareByCost(std::span<const double> cost, int ranks);

/// Appends and reads back trivially copyable values: what the ranks exchange.
class ByteWriter {
public:
    template <class T> void put(const T& v) { putBytes(&v, sizeof(T)); }
    template <class T> void putSpan(std::span<const T> v) {
        static_assert(std::is_trivially_copyable_v<T>);
        putBytes(v.data(), v.size_bytes());
    }
    void putBytes(const void* p, std::size_t n) {
        const std::size_t at = bytes.size();
        bytes.resize(at + n);
        if (n > 0) std::memcpy(bytes.data() + at, p, n);
    }
    std::vector<std::uint8_t> bytes;
};
class ByteReader {
public:
    explicit ByteReader(std::span<const std::uint8_t> bytes) : mBytes(bytes) {}
    template <class T> T get() {
        T v;
        getBytes(&v, sizeof(T));
        return v;
    }
    template <class T> void getSpan(std::span<T> v) { getBytes(v.data(), v.size_bytes()); }
    void getBytes(void* p, std::size_t n);
    bool done() const { return mAt == mBytes.size(); }

private:
    std::span<const std::uint8_t> mBytes;
    std::size_t mAt = 0;
};

/// Finished stages' results kept between runs of one bake (BakeOptions::checkpoint,
/// nimbus/bake/checkpoint.h): distribute() reads a stage back instead of computing it, and
/// stores it once computed. A stage is named uniquely within its bake.
class StageStore {
public:
    virtual ~StageStore() = default;
    /// Collective: every item's results of `stage`, packed in item order, on every rank; empty
    /// when the store has none (a stage of no items stores none either).
    virtual std::vector<std::uint8_t> load(const std::string& stage) = 0;
    /// Called on every rank after the stage with every item's results (rank 0 writes them).
    virtual void save(const std::string& stage, const std::vector<std::uint8_t>& results) = 0;
};

/// What one distributed stage did: its items and seconds per rank, the bytes exchanged.
struct StageShare {
    std::string stage;
    std::vector<std::size_t> items;  ///< per rank
    std::vector<double> seconds;     ///< per rank: its own work, before the exchange
    std::uint64_t bytes = 0;         ///< every rank's results, summed (what each rank receives, plus its own)
};

/// Runs `work(i)` for every item i in [0, owner.size()) of this rank (all of them when `d` is
/// null or has one rank), in parallel; then every rank's `pack(i, out)` results are exchanged
/// and `unpack(i, in)` reads, on every rank, each item another rank computed. Returns the
/// stage's share (for the bake report). With a `store`, a stage it holds is unpacked from it
/// for every item instead (no work, no exchange; the share's stage name says so), and a stage
/// computed is packed for every item into it; `unpack` must then restore all that `work`
/// produces.
StageShare distribute(Distribution* d, const std::string& stage, std::span<const int> owner, const std::function<void(std::size_t)>& work,
                      const std::function<void(std::size_t, ByteWriter&)>& pack, const std::function<void(std::size_t, ByteReader&)>& unpack,
                      StageStore* store = nullptr);

} // namespace nimbus::bake
