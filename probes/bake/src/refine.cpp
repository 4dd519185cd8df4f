// Stage: finer levels decided by measured error (nimbus/bake/refine.h).
#include <nimbus/bake/refine.h>

#include <nimbus/bake/dilate.h>
#include <nimbus/bake/error_estimate.h>
#include <nimbus/bake/gradients.h>
#include <nimbus/bake/sample.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace nimbus::bake {

namespace {

// Largest brick table of a finer level (entries): refinement stops at a level above it.
constexpr std::uint64_t kMaxLevelBrickTable = 1ull << 24;

std::uint64_t linear(const glm::ivec3& q, const glm::ivec3& dims) {
    return std::uint64_t(q.x) + std::uint64_t(dims.x) * (std::uint64_t(q.y) + std::uint64_t(dims.y) * std::uint64_t(q.z));
}

// A candidate of level k: a cell of level k − 1 (its lowest corner `b`, level k − 1
// coordinates), or, for level 1 of a field whose levels span level 0's cells, one of the half
// cells beyond level 0's outer probes (a component of b of −1 or dims − 1: Note [Levels to the
// domain's faces] in nimbus/lattice/probe_field.h). Level k − 1's probe q is level k's 2q +
// shift; the candidate's cells of level k have their lowest corners in [lo, hi] (2 per axis
// inside, 1 across a half cell), its probes in [lo, hi + 1].
struct Unit {
    glm::ivec3 lo, hi;
    glm::ivec3 twiceCentre() const { return lo + hi + 1; }
    bool centreIsProbe() const { glm::ivec3 c = twiceCentre(); return c.x % 2 == 0 && c.y % 2 == 0 && c.z % 2 == 0; }
};
Unit unitOf(const glm::ivec3& b, int shift, const glm::ivec3& levelDims) {
    Unit u;
    u.lo = glm::max(2 * b + shift, glm::ivec3(0));
    u.hi = glm::min(2 * b + shift + 1, levelDims - 2);
    return u;
}

// Note [Refinement indicator]
// What ranks a candidate cell is the larger of two errors at its centre capture: the field as
// the runtime samples it, and the first-order prediction of its corners — each corner
// extrapolated along its central-difference gradient in its level, L_c + ∇L_c · (x − P_c),
// unbounded, with the same leak-aware weights. One point can flatter the trilinear blend:
// where a cell straddles a wall, a doorway's jamb, a shadow's edge or a lamp's falloff, the
// corners' errors cancel at the centre by chance as often as not. Their first-order
// predictions do not cancel there — they disagree with the capture wherever the field bends
// or breaks across the cell, and agree where it is linear, where trilinear is good too (an
// a-posteriori indicator in the spirit of gradient-recovery error estimators).
// The candidates' centres all lie in cells of the finest level so far, `parent`, so sampling a
// copy of it alone (no levels; its own spacing is the finest) gives what the whole field would.
lattice::ProbeField indicatorField(const lattice::ProbeField& parent) {
    lattice::ProbeField p = parent; // level 0 before its first finer level, or a finer level: no levels
    std::vector<std::size_t> slots;
    for (std::size_t i = 0; i < p.probeCapacity(); ++i)
        if (p.inLattice(i)) slots.push_back(i);
    p.hasGradients = true;
    p.gradients.assign(p.probeCapacity() * std::size_t(p.coefficientCount()) * 9, 0.0f);
    latticeGradients(p, slots);
    return p;
}

// What refineLevels keeps for one finer level besides the level itself.
struct LevelState {
    std::vector<glm::ivec3> nodes;      ///< the probes its refined cells use, in lattice order
    std::vector<std::size_t> slots;     ///< ... their slots
};

void store(lattice::ProbeField& level, std::size_t slot, const glm::dvec3& latticePos, const ProbeCapture& c) {
    level.flags[slot] = std::uint8_t(c.flags | (level.flags[slot] & lattice::kProbeRefined));
    for (int a = 0; a < 3; ++a) level.offsets[3 * slot + std::size_t(a)] = float(c.position[a] - latticePos[a]);
    std::copy(c.distances.begin(), c.distances.end(), level.distances.begin() + std::ptrdiff_t(slot * lattice::kDistanceBins * 2));
    for (std::size_t k = 0; k < c.sh.size(); ++k)
        for (int ch = 0; ch < 3; ++ch) level.shOf(slot)[3 * k + std::size_t(ch)] = float(c.sh[k][ch]);
    std::copy(c.visibility.begin(), c.visibility.end(), level.visibilityOf(slot));
    std::copy(c.edgeDistance.begin(), c.edgeDistance.end(), level.edgeDistanceOf(slot));
    for (std::size_t k = 0; k < c.sky.size(); ++k)
        for (int ch = 0; ch < 3; ++ch) level.skyOf(slot)[3 * k + std::size_t(ch)] = float(c.sky[k][ch]);
}

void copyProbe(const lattice::ProbeField& from, std::size_t i, lattice::ProbeField& to, std::size_t j) {
    to.flags[j] = std::uint8_t((from.flags[i] & ~lattice::kProbeRefined) | (to.flags[j] & lattice::kProbeRefined));
    std::copy_n(&from.offsets[3 * i], 3, &to.offsets[3 * j]);
    if (from.hasDistances)
        std::copy_n(&from.distances[i * lattice::kDistanceBins * 2], lattice::kDistanceBins * 2, &to.distances[j * lattice::kDistanceBins * 2]);
    std::copy_n(from.shOf(i), from.coefficientCount() * 3, to.shOf(j));
    std::copy_n(from.visibilityOf(i), from.runtimeLights.size(), to.visibilityOf(j));
    if (to.hasEdgeDistances) // clamped to the finer level's spacing, as its own captures are
        for (std::size_t l = 0; l < from.runtimeLights.size(); ++l)
            to.edgeDistanceOf(j)[l] = std::clamp(from.edgeDistanceOf(i)[l], -float(to.layout.spacing), float(to.layout.spacing));
    if (from.hasSky) std::copy_n(from.skyOf(i), from.coefficientCount() * 3, to.skyOf(j));
}

// What a probe on a level boundary holds (Note [Boundary probes]): the coarser field's trilinear
// SH, visibility, shadow-edge distances and sky layer at its lattice point, from the coarser
// probes that point sees.
void setToCoarser(const scene::RayTracer& tracer, const lattice::ProbeField& coarser, lattice::ProbeField& level, std::size_t slot,
                  const glm::dvec3& pos) {
    const CornerValues v = cornerValues(coarser, seenCorners(tracer, coarser, pos));
    for (std::size_t k = 0; k < v.sh.size(); ++k)
        for (int ch = 0; ch < 3; ++ch) level.shOf(slot)[3 * k + std::size_t(ch)] = float(v.sh[k][ch]);
    for (std::size_t l = 0; l < v.visibility.size(); ++l) level.visibilityOf(slot)[l] = float(std::clamp(v.visibility[l], 0.0, 1.0));
    if (level.hasEdgeDistances)
        for (std::size_t l = 0; l < v.edgeDistance.size(); ++l)
            level.edgeDistanceOf(slot)[l] = float(std::clamp(v.edgeDistance[l], -level.layout.spacing, level.layout.spacing));
    if (!level.hasSky) return;
    for (std::size_t k = 0; k < v.sky.size(); ++k)
        for (int ch = 0; ch < 3; ++ch) level.skyOf(slot)[3 * k + std::size_t(ch)] = float(v.sky[k][ch]);
}

// Step 4 of the file comment: invalid probes dilated within the level, then those still
// unusable and those on the level's boundary set to `coarser` (the levels above it).
void finishLevel(const scene::RayTracer& tracer, const lattice::ProbeField& coarser, lattice::ProbeField& level, LevelState& ls) {
    dilate(level, ls.slots);
    const lattice::LatticeLayout& L = level.layout;
    for (std::size_t j = 0; j < ls.nodes.size(); ++j) {
        const std::size_t s = ls.slots[j];
        bool boundary = false;
        for (int d = 0; d < 8 && !boundary; ++d) {
            const glm::ivec3 cell = ls.nodes[j] - glm::ivec3(d & 1, (d >> 1) & 1, (d >> 2) & 1);
            if (glm::any(glm::lessThan(cell, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(cell, L.dims - 1))) continue;
            const std::int64_t c = level.probeIndex(cell);
            boundary = c < 0 || !(level.flags[std::size_t(c)] & lattice::kProbeRefined);
        }
        const bool unusable = !(level.flags[s] & (lattice::kProbeValid | lattice::kProbeFilled));
        if (boundary || unusable) {
            setToCoarser(tracer, coarser, level, s, L.position(ls.nodes[j]));
            if (!(level.flags[s] & lattice::kProbeValid)) level.flags[s] |= lattice::kProbeFilled;
        }
    }
}

} // namespace

void refineLevels(const CaptureContext& ctx, const RadiosityState& state, lattice::ProbeField& field, BakeReport& report,
                  double elapsedSeconds) {
    const BakeOptions& o = ctx.options;
    const auto refineStart = std::chrono::steady_clock::now();
    auto elapsed = [&] { return elapsedSeconds + std::chrono::duration<double>(std::chrono::steady_clock::now() - refineStart).count(); };
    std::uint64_t probes = report.probes;
    // Memory: what the bake estimated for itself (the bounce passes' hit replay or light cache
    // is freed by now), then every level's arrays (a brick's 64 slots as allocated, whatever
    // of them the level uses).
    std::uint64_t memory = report.memoryEstimate;
    const std::uint64_t slotBytes = std::uint64_t(lattice::kProbesPerBrick) *
                                    (4ull * (std::uint64_t(field.coefficientCount()) * 3 * (field.hasSky ? 2 : 1) + 3 +
                                             (field.hasDistances ? lattice::kDistanceBins * 2 : 0) + field.runtimeLights.size()) + 1);
    if (field.levels.empty()) field.levelsSpanCells = true; // Note [Levels to the domain's faces]
    double floor = -1.0; // 10% of the first level's candidates' mean irradiance
    for (int k = 1; k <= o.levels; ++k) {
        const auto start = std::chrono::steady_clock::now();
        const lattice::ProbeField& parent = field.level(std::size_t(k - 1));
        const lattice::LatticeLayout L = field.levelLayout(k);
        const int shift = field.levelShift(k) - 2 * field.levelShift(k - 1); // parent probe q is this level's 2q + shift
        const bool halfCells = k == 1 && field.levelsSpanCells;
        const glm::ivec3 bd = L.brickDims();
        if (L.dims.x > kMaxLatticeDim || L.dims.y > kMaxLatticeDim || L.dims.z > kMaxLatticeDim ||
            std::uint64_t(bd.x) * std::uint64_t(bd.y) * std::uint64_t(bd.z) > kMaxLevelBrickTable)
            break;
        LevelReport lr;
        lr.level = k;
        lr.spacing = L.spacing;

        // 1. Candidate cells of the level above (their lowest corners, level k − 1 coordinates).
        std::vector<glm::ivec3> cells;
        const glm::ivec3 pd = parent.layout.dims;
        if (k > 1) {
            for (std::size_t i = 0; i < parent.probeCapacity(); ++i) {
                const glm::ivec3 b = parent.probeCoord(i);
                if (parent.inLattice(i) && b.x + 1 < pd.x && b.y + 1 < pd.y && b.z + 1 < pd.z && (parent.flags[i] & lattice::kProbeRefined)) cells.push_back(b);
            }
        } else {
            // Level 0's cells whose corners are allocated and one valid, in lattice order; with
            // half cells, also those beyond its outer probes (their corners clamped into it).
            const glm::ivec3 first(halfCells ? -1 : 0), last = halfCells ? pd - 1 : pd - 2;
            for (int z = first.z; z <= last.z; ++z)
                for (int y = first.y; y <= last.y; ++y)
                    for (int x = first.x; x <= last.x; ++x) {
                        const glm::ivec3 b(x, y, z);
                        bool allocated = true, valid = false;
                        for (int c = 0; c < 8; ++c) {
                            const glm::ivec3 q = glm::clamp(b + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1), glm::ivec3(0), pd - 1);
                            const std::int64_t j = parent.probeIndex(q);
                            allocated = allocated && j >= 0;
                            valid = valid || (j >= 0 && (parent.flags[std::size_t(j)] & lattice::kProbeValid));
                        }
                        if (allocated && valid) cells.push_back(b);
                    }
        }
        lr.candidates = cells.size();
        if (cells.empty()) break;
        if (o.timeBudget > 0.0 && elapsed() >= o.timeBudget) { // no time left to measure this level
            lr.budgetReached = true;
            lr.budget = "time";
            lr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            report.levels.push_back(lr);
            break;
        }

        // 2. Their centres captured, and the error of what the field interpolates there.
        auto key = [&](const glm::ivec3& q) { return (std::uint64_t(k) << 56) ^ linear(q, L.dims); };
        // A half cell's centre lies between this level's probes: measured, never stored.
        auto centreKey = [&](const Unit& u) {
            return u.centreIsProbe() ? key(u.twiceCentre() / 2) : (std::uint64_t(k) << 56) ^ (1ull << 55) ^ linear(u.twiceCentre(), 2 * L.dims);
        };
        std::vector<ProbeCapture> centres(cells.size());
        std::vector<double> error(cells.size(), 0.0);
        std::vector<AxisIrradiance> irradiance(cells.size()), firstOrder(cells.size());
        const lattice::ProbeField indicator = indicatorField(parent);
        SampleOptions unbounded{true, true, Layer::Total};
        unbounded.boundedGradients = false;
        report.shares.push_back(shareCaptures(ctx, "level " + std::to_string(k) + " centres", cells.size(), [&](std::size_t c) {
            const Unit u = unitOf(cells[c], shift, L.dims);
            const glm::dvec3 centre = L.origin + 0.5 * L.spacing * glm::dvec3(u.twiceCentre());
            return captureProbe(ctx, state.gather, centre, L.spacing, centreKey(u));
        }, centres));
        tbb::parallel_for(std::size_t(0), cells.size(), [&](std::size_t c) {
            if (!(centres[c].flags & lattice::kProbeValid)) return;
            irradiance[c] = axisIrradiance(field, centres[c], {field.hasGradients, true, Layer::Total});
            firstOrder[c] = axisIrradiance(indicator, centres[c], unbounded);
        });
        if (floor < 0.0) floor = axisErrorFloor(centres, irradiance);
        std::size_t measured = 0;
        for (std::size_t c = 0; c < cells.size(); ++c) {
            lr.rays += centres[c].rays;
            if (!(centres[c].flags & lattice::kProbeValid)) continue; // inside geometry: nothing to receive light there
            error[c] = std::max(axisError(irradiance[c], floor), axisError(firstOrder[c], floor)); // Note [Refinement indicator]
            lr.meanCellError += error[c];
            lr.worstCellError = std::max(lr.worstCellError, error[c]);
            ++measured;
        }
        if (measured > 0) lr.meanCellError /= double(measured);
        // The time budget in captures: this level's measured cost of one (threads included).
        const double perCapture = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / double(cells.size());
        const double captureBudget = o.timeBudget > 0.0 ? std::max(0.0, o.timeBudget - elapsed()) / perCapture : 0.0;
        std::uint64_t newCaptures = 0;
        std::unordered_set<std::uint64_t> levelBricks;

        // 3. The worst cells refined while the budget allows.
        // Level k's probe q coincides with the parent's (q − shift) / 2 when that is a whole point.
        auto parentProbe = [&](const glm::ivec3& q) {
            const glm::ivec3 p = q - shift;
            return p.x % 2 == 0 && p.y % 2 == 0 && p.z % 2 == 0 && glm::all(glm::greaterThanEqual(p, glm::ivec3(0))) &&
                   glm::all(glm::lessThan(p / 2, pd));
        };
        std::vector<std::size_t> rank(cells.size());
        std::iota(rank.begin(), rank.end(), std::size_t(0));
        std::stable_sort(rank.begin(), rank.end(), [&](std::size_t a, std::size_t b) { return error[a] > error[b]; });
        // A cell is refined with its neighbours (a margin of one cell), so that its own probes
        // are all captured and only the margin's outer faces carry the coarser field (step 4).
        std::unordered_map<std::uint64_t, std::size_t> cellIndex; // by b + 1: half cells have components of −1
        const glm::ivec3 parentDims = parent.layout.dims;
        for (std::size_t c = 0; c < cells.size(); ++c) cellIndex[linear(cells[c] + 1, parentDims + 1)] = c;
        std::vector<std::uint8_t> chosen(cells.size(), 0);
        std::unordered_set<std::uint64_t> needed;
        std::vector<glm::ivec3> nodes;
        std::vector<std::size_t> refined;
        for (std::size_t c : rank) {
            if (!(error[c] > o.targetError)) break;
            std::vector<std::size_t> add;
            for (int z = -1; z <= 1; ++z)
                for (int y = -1; y <= 1; ++y)
                    for (int x = -1; x <= 1; ++x) {
                        const glm::ivec3 b = cells[c] + glm::ivec3(x, y, z);
                        if (glm::any(glm::lessThan(b, glm::ivec3(-1))) || glm::any(glm::greaterThanEqual(b, parentDims))) continue;
                        const auto it = cellIndex.find(linear(b + 1, parentDims + 1));
                        if (it != cellIndex.end() && !chosen[it->second]) add.push_back(it->second);
                    }
            std::vector<glm::ivec3> fresh;
            std::unordered_set<std::uint64_t> freshSet;
            for (std::size_t a : add) {
                const Unit u = unitOf(cells[a], shift, L.dims);
                for (int z = u.lo.z; z <= u.hi.z + 1; ++z)
                    for (int y = u.lo.y; y <= u.hi.y + 1; ++y)
                        for (int x = u.lo.x; x <= u.hi.x + 1; ++x) {
                            const glm::ivec3 q(x, y, z);
                            const std::uint64_t id = linear(q, L.dims);
                            if (!needed.count(id) && freshSet.insert(id).second) fresh.push_back(q);
                        }
            }
            std::unordered_set<std::uint64_t> freshBricks;
            std::uint64_t captures = 0; // the parent's probes are copied (and a centre is captured already)
            for (const glm::ivec3& q : fresh) {
                const std::uint64_t b = lattice::LatticeLayout::brickIndex(q / lattice::kBrickSize, bd);
                if (!levelBricks.count(b)) freshBricks.insert(b);
                if (!parentProbe(q)) ++captures;
            }
            const char* over = nullptr;
            if (o.maxProbes > 0 && probes + fresh.size() > o.maxProbes) over = "probes";
            else if (o.maxMemory > 0 && memory + freshBricks.size() * slotBytes > o.maxMemory) over = "memory";
            else if (o.timeBudget > 0.0 && double(newCaptures + captures) > captureBudget) over = "time";
            if (over) {
                lr.budgetReached = true;
                lr.budget = over;
                lr.worstUnrefinedError = error[c];
                break;
            }
            for (const glm::ivec3& q : fresh) needed.insert(linear(q, L.dims)), nodes.push_back(q);
            levelBricks.insert(freshBricks.begin(), freshBricks.end());
            memory += freshBricks.size() * slotBytes;
            newCaptures += captures;
            probes += fresh.size();
            for (std::size_t a : add) chosen[a] = 1, refined.push_back(a);
        }
        std::sort(refined.begin(), refined.end());
        lr.refined = refined.size();
        if (refined.empty()) {
            lr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            report.levels.push_back(lr);
            report.rays += lr.rays;
            break;
        }
        std::sort(nodes.begin(), nodes.end(), [&](const glm::ivec3& a, const glm::ivec3& b) { return linear(a, L.dims) < linear(b, L.dims); });
        lr.probes = nodes.size();

        // The level's bricks, in brick-table order.
        std::vector<glm::ivec3> bricks;
        {
            std::unordered_set<std::uint64_t> seen;
            for (const glm::ivec3& q : nodes)
                if (seen.insert(lattice::LatticeLayout::brickIndex(q / lattice::kBrickSize, bd)).second) bricks.push_back(q / lattice::kBrickSize);
            std::sort(bricks.begin(), bricks.end(), [&](const glm::ivec3& a, const glm::ivec3& b) {
                return lattice::LatticeLayout::brickIndex(a, bd) < lattice::LatticeLayout::brickIndex(b, bd);
            });
        }
        lattice::ProbeField level;
        level.order = field.order;
        level.hasDistances = field.hasDistances;
        level.runtimeLights = field.runtimeLights;
        level.hasSky = field.hasSky;
        level.hasEdgeDistances = field.hasEdgeDistances;
        level.layout = L;
        level.allocate(bricks);
        LevelState ls;
        ls.nodes = nodes;
        for (const glm::ivec3& q : nodes) ls.slots.push_back(std::size_t(level.probeIndex(q)));
        for (std::size_t c : refined) {
            const Unit u = unitOf(cells[c], shift, L.dims);
            for (int z = u.lo.z; z <= u.hi.z; ++z)
                for (int y = u.lo.y; y <= u.hi.y; ++y)
                    for (int x = u.lo.x; x <= u.hi.x; ++x) level.flags[std::size_t(level.probeIndex(glm::ivec3(x, y, z)))] |= lattice::kProbeRefined;
        }

        // Probes: level k − 1's where they coincide, the centres measured above, new captures.
        std::unordered_map<std::uint64_t, std::size_t> centreOf;
        for (std::size_t c : refined)
            if (const Unit u = unitOf(cells[c], shift, L.dims); u.centreIsProbe()) centreOf[linear(u.twiceCentre() / 2, L.dims)] = c;
        std::vector<glm::ivec3> toCapture;
        for (std::size_t j = 0; j < nodes.size(); ++j) {
            const glm::ivec3& q = nodes[j];
            if (parentProbe(q)) {
                copyProbe(parent, std::size_t(parent.probeIndex((q - shift) / 2)), level, ls.slots[j]);
            } else if (auto it = centreOf.find(linear(q, L.dims)); it != centreOf.end()) {
                store(level, ls.slots[j], L.position(q), centres[it->second]);
            } else {
                toCapture.push_back(q);
            }
        }
        std::vector<ProbeCapture> captured(toCapture.size());
        report.shares.push_back(shareCaptures(ctx, "level " + std::to_string(k) + " probes", toCapture.size(), [&](std::size_t j) {
            return captureProbe(ctx, state.gather, L.position(toCapture[j]), L.spacing, key(toCapture[j]));
        }, captured));
        for (std::size_t j = 0; j < toCapture.size(); ++j) {
            store(level, std::size_t(level.probeIndex(toCapture[j])), L.position(toCapture[j]), captured[j]);
            lr.rays += captured[j].rays;
        }
        lr.captures = refined.size() + toCapture.size();

        // 4. Invalid probes filled, the boundary set to the coarser field.
        finishLevel(ctx.tracer, field, level, ls);
        field.levels.push_back(std::move(level));
        lr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        report.levels.push_back(lr);
        report.rays += lr.rays;
        if (lr.budgetReached) break; // a finer level could add nothing: do not measure it
    }
}

} // namespace nimbus::bake
