// Sharing a bake's work among processes (nimbus/bake/distribution.h).
#include <nimbus/bake/distribution.h>

#include <nimbus/core/error.h>

#include <tbb/parallel_for.h>

#include <algorithm>

namespace nimbus::bake {

std::vector<int> shareByCost(std::span<const double> cost, int ranks) {
    if (ranks < 1) throw InvalidArgument("shareByCost: expected at least 1 rank, got " + std::to_string(ranks));
    double total = 0.0;
    for (double c : cost) total += std::max(c, 0.0);
    std::vector<int> owner(cost.size(), 0);
    if (ranks == 1) return owner;
    // Item i goes to the rank whose equal share of the total its cost's midpoint falls in;
    // with no cost at all, by count.
    double before = 0.0;
    for (std::size_t i = 0; i < cost.size(); ++i) {
        const double c = total > 0.0 ? std::max(cost[i], 0.0) : 1.0;
        const double mid = before + 0.5 * c, whole = total > 0.0 ? total : double(cost.size());
        owner[i] = std::min(ranks - 1, int(mid / whole * ranks));
        before += c;
    }
    return owner;
}

void ByteReader::getBytes(void* p, std::size_t n) {
    if (n > mBytes.size() - mAt) throw InternalError("bake: a rank's exchange ended early (" + std::to_string(mBytes.size()) + " bytes)");
    if (n > 0) std::memcpy(p, mBytes.data() + mAt, n);
    mAt += n;
}

StageShare distribute(Distribution* d, const std::string& stage, std::span<const int> owner, const std::function<void(std::size_t)>& work,
                      const std::function<void(std::size_t, ByteWriter&)>& pack, const std::function<void(std::size_t, ByteReader&)>& unpack,
                      StageStore* store) {
    const int ranks = d ? d->size() : 1, me = d ? d->rank() : 0;
    StageShare share;
    share.stage = stage;
    share.items.assign(std::size_t(ranks), 0);
    share.seconds.assign(std::size_t(ranks), 0.0);
    if (store && !owner.empty()) {
        const std::vector<std::uint8_t> saved = store->load(stage);
        if (!saved.empty()) {
            ByteReader in(saved);
            for (std::size_t i = 0; i < owner.size(); ++i) unpack(i, in);
            if (!in.done()) throw InternalError("bake: the checkpoint of stage " + stage + " holds more than its items");
            share.stage = stage + " (from the checkpoint)";
            return share;
        }
    }
    // Every item's results into the store, once every rank holds them.
    const auto keep = [&] {
        if (!store || owner.empty()) return;
        ByteWriter all;
        for (std::size_t i = 0; i < owner.size(); ++i) pack(i, all);
        store->save(stage, all.bytes);
    };
    std::vector<std::vector<std::size_t>> items(static_cast<std::size_t>(ranks)); // each rank's, in order
    for (std::size_t i = 0; i < owner.size(); ++i) items[ranks == 1 ? 0 : std::size_t(owner[i])].push_back(i);
    for (int r = 0; r < ranks; ++r) share.items[std::size_t(r)] = items[std::size_t(r)].size();
    const std::vector<std::size_t>& mine = items[std::size_t(me)];
    const auto start = std::chrono::steady_clock::now();
    tbb::parallel_for(std::size_t(0), mine.size(), [&](std::size_t k) { work(mine[k]); });
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (ranks == 1) {
        share.seconds[0] = seconds;
        keep();
        return share;
    }
    ByteWriter out;
    out.put(seconds);
    for (std::size_t i : mine) pack(i, out);
    const std::vector<std::vector<std::uint8_t>> all = d->allGather(out.bytes);
    if (all.size() != std::size_t(ranks)) throw InternalError("bake: the exchange returned " + std::to_string(all.size()) + " ranks' results");
    for (int r = 0; r < ranks; ++r) {
        ByteReader in(all[std::size_t(r)]);
        share.seconds[std::size_t(r)] = in.get<double>();
        share.bytes += all[std::size_t(r)].size();
        if (r == me) continue;
        for (std::size_t i : items[std::size_t(r)]) unpack(i, in);
        if (!in.done()) throw InternalError("bake: rank " + std::to_string(r) + " sent more than its items in stage " + stage);
    }
    keep();
    return share;
}

} // namespace nimbus::bake
