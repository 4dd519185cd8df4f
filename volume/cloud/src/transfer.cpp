#include <nimbus/cloud/transfer.h>

#include <nimbus/core/error.h>
#include <nimbus/core/fast_exp.h>
#include <nimbus/core/finite.h>
#include <nimbus/core/format.h>
#include <nimbus/core/library_error.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/windowing.h>
#include <nimbus/vdb/vdb_file.h>

#include <openvdb/openvdb.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <immintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace nimbus::cloud {

namespace {

// Note [Sweeps]
// Quantities along rays towards a direction ω (where the light comes from) obey one-step
// recurrences from x to the upstream point u = x + Δω:
//     Tr(x) = e^{−τ} Tr(u),          G(x) = w_x S(x) + w_u S(u) + e^{−τ} G(u),
// with τ = ½ (σ(x) + σ(u)) Δ the step's optical depth (trapezoid), so that G(x) =
// ∫₀^∞ Tr σ S ds. The weights are those of a source linear in optical depth along the step
// (short characteristics, Olson & Kunasz 1987):
//     w_u = (1 − e^{−τ})/τ − e^{−τ},   w_x = (1 − e^{−τ}) − w_u,
// which tend to the trapezoid's τ/2 each for τ ≪ 1 and weight the near end more as the step
// thickens (w_u ≈ 0.26, w_x ≈ 0.70 at τ = 3.3, where equal weights are 0.48; on a sphere at
// 1, 3 and 10 optical depths per voxel they took the rendered image from 8%, 40% and 78% too
// dark to 5%, 24% and 55%, docs/cloud.md "Thick voxels"). S(u) is the extinction-weighted
// source upstream; where one end has no extinction its source is undefined and the other
// end's is used. Choosing Δ = h / |ω_m|
// along the major axis m of ω puts u exactly on the next layer along m; its values come from
// bilinear interpolation in that layer, computed just before (the sweep runs against the
// light). Outside the box σ = 0, Tr = 1 and G = 0. Every step is a convex combination
// (w_x, w_u ≥ 0, w_x + w_u + e^{−τ} = 1), so 0 ≤ Tr ≤ 1 and G ≤ max S whatever the optical
// depth: no overflow at 1e4 per voxel, no energy created. Bilinear interpolation blurs sharp
// shadows over a few voxels (numerical diffusion), which the tests bound against closed forms.
// One value per voxel cannot hold the lit skin of a voxel several optical depths thick: see
// TransferOptions::refine.
struct Sweep {
    int major = 0, b = 1, c = 2; // axes: major, then the two others
    int sign = 1;                // of ω along the major axis
    int ob = 0, oc = 0;          // upstream lower neighbour offsets in the next layer
    float tb = 0.0f, tc = 0.0f;  // bilinear weights towards ob + 1, oc + 1
    float step = 0.0f;           // Δ [m]
};

Sweep makeSweep(const glm::dvec3& w, double h) {
    Sweep s;
    const glm::dvec3 a = glm::abs(w);
    s.major = a.x >= a.y && a.x >= a.z ? 0 : (a.y >= a.z ? 1 : 2);
    s.b = (s.major + 1) % 3;
    s.c = (s.major + 2) % 3;
    s.sign = w[s.major] > 0 ? 1 : -1;
    const double fb = w[s.b] / a[s.major], fc = w[s.c] / a[s.major];
    s.ob = int(std::floor(fb));
    s.oc = int(std::floor(fc));
    s.tb = float(fb - s.ob);
    s.tc = float(fc - s.oc);
    // A diagonal |ω_b| = |ω_m| gives floor = 1 with weight 0 on the next cell: use the cell
    // itself with weight 1, so that the neighbours stay within the one-cell border.
    if (s.ob == 1) s.ob = 0, s.tb = 1.0f;
    if (s.oc == 1) s.oc = 0, s.tc = 1.0f;
    s.step = float(h * std::sqrt(1.0 + fb * fb + fc * fc));
    return s;
}

// One row span of one sweep's gather over C channels (Note [Sweeps]), in two passes: the
// step's coefficients for every voxel of the span, then the C-channel gather. Each pass is a
// plain loop over the span, so the first vectorises over voxels (the four upstream
// extinctions of consecutive voxels are consecutive in the previous layer) and the second over
// channels, and each streams its few rows of the layer buffers in order. Pointers are at the
// span's first cell (source, values: C floats a cell); off4[q] is neighbour q's offset in
// cells. `scratch` holds 3 floats a voxel. The buffers read (prev) and written (cur) are
// distinct arrays, which __restrict tells the compiler.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void gatherRow(
    int C, int count, float step, const std::ptrdiff_t* off4, const float* w4, const float* __restrict sigmaPrev,
    const float* __restrict sigmaCur, const float* __restrict srcPrev, const float* __restrict srcCur, const float* __restrict gPrev,
    float* __restrict gCur, float* __restrict scratch) {
    const std::ptrdiff_t o0 = off4[0], o1 = off4[1], o2 = off4[2], o3 = off4[3];
    const float w0 = w4[0], w1 = w4[1], w2 = w4[2], w3 = w4[3];
    float* __restrict A = scratch;              // wx, the source's weight here
    float* __restrict U = scratch + count;      // wu, the upstream source's weight
    float* __restrict E = scratch + 2 * count;  // e^{−τ}
    for (int i = 0; i < count; ++i) {
        const float su = w0 * sigmaPrev[i + o0] + w1 * sigmaPrev[i + o1] + w2 * sigmaPrev[i + o2] + w3 * sigmaPrev[i + o3];
        const float sx = sigmaCur[i];
        const float tau = 0.5f * (sx + su) * step;
        const float e = expNegative(tau);
        // Short characteristics, source linear in optical depth: out = wx Sx + wu S(u) + e G(u),
        // S(u) = Σ w σ S / su. Both branches of wu are computed and one selected, so that the
        // loop has no branch (the division sees τ ≥ 0.05 either way).
        const float thin = tau * (0.5f - tau * (1.0f / 3.0f - tau * 0.125f)), thick = (1.0f - e) / std::max(tau, 0.05f) - e;
        float wu = tau < 0.05f ? thin : thick;
        float wx = (1.0f - e) - wu;
        wx = su <= 0.0f ? wx + wu : wx; // nothing upstream: the source is Sx's
        wu = su <= 0.0f ? 0.0f : wu;
        wu = sx <= 0.0f ? wu + wx : wu; // nothing here: S(u)'s
        wx = sx <= 0.0f ? 0.0f : wx;
        A[i] = wx;
        U[i] = wu;
        E[i] = e;
    }
    for (int i = 0; i < count; ++i) {
        // Each neighbour's share (wu / su) · w σ. With su normal, wu / su ≤ 1 / FLT_MIN is
        // finite; with su denormal it can overflow (and ∞ · 0 at an empty neighbour is NaN),
        // so each share is divided first, at most 1.
        const float su = w0 * sigmaPrev[i + o0] + w1 * sigmaPrev[i + o1] + w2 * sigmaPrev[i + o2] + w3 * sigmaPrev[i + o3];
        float b0, b1, b2, b3;
        if (su >= std::numeric_limits<float>::min()) {
            const float r = U[i] / su;
            b0 = r * (w0 * sigmaPrev[i + o0]), b1 = r * (w1 * sigmaPrev[i + o1]), b2 = r * (w2 * sigmaPrev[i + o2]), b3 = r * (w3 * sigmaPrev[i + o3]);
        } else if (su > 0.0f) {
            const float wu = U[i];
            b0 = wu * (w0 * sigmaPrev[i + o0] / su), b1 = wu * (w1 * sigmaPrev[i + o1] / su), b2 = wu * (w2 * sigmaPrev[i + o2] / su),
            b3 = wu * (w3 * sigmaPrev[i + o3] / su);
        } else {
            b0 = b1 = b2 = b3 = 0.0f;
        }
        const float a0 = A[i], e = E[i], c0 = e * w0, c1 = e * w1, c2 = e * w2, c3 = e * w3;
        const std::ptrdiff_t x = std::ptrdiff_t(i) * C;
        const float* __restrict sx = srcCur + x;
        const float *__restrict s0 = srcPrev + x + o0 * C, *__restrict s1 = srcPrev + x + o1 * C, *__restrict s2 = srcPrev + x + o2 * C,
                    *__restrict s3 = srcPrev + x + o3 * C;
        const float *__restrict g0 = gPrev + x + o0 * C, *__restrict g1 = gPrev + x + o1 * C, *__restrict g2 = gPrev + x + o2 * C,
                    *__restrict g3 = gPrev + x + o3 * C;
        float* __restrict out = gCur + x;
        for (int k = 0; k < C; ++k)
            out[k] = a0 * sx[k] + b0 * s0[k] + b1 * s1[k] + b2 * s2[k] + b3 * s3[k] + c0 * g0[k] + c1 * g1[k] + c2 * g2[k] + c3 * g3[k];
    }
}

// One row span of one sweep's transmittance (transmittance: Tr(x) = e^{−τ} Tr(u)) or optical
// depth (τ(x) = τ(u) + τ), τ the step's (Note [Sweeps]); pointers and offsets as gatherRow()'s,
// one value a cell. A plain loop over the span, so that it vectorises.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"))) void depthRow(
    bool transmittance, int count, float step, const std::ptrdiff_t* off4, const float* w4, const float* __restrict sigmaPrev,
    const float* __restrict sigmaCur, const float* __restrict prev, float* __restrict cur) {
    const std::ptrdiff_t o0 = off4[0], o1 = off4[1], o2 = off4[2], o3 = off4[3];
    const float w0 = w4[0], w1 = w4[1], w2 = w4[2], w3 = w4[3];
    for (int i = 0; i < count; ++i) {
        const float su = w0 * sigmaPrev[i + o0] + w1 * sigmaPrev[i + o1] + w2 * sigmaPrev[i + o2] + w3 * sigmaPrev[i + o3];
        const float tu = w0 * prev[i + o0] + w1 * prev[i + o1] + w2 * prev[i + o2] + w3 * prev[i + o3];
        const float tau = 0.5f * (sigmaCur[i] + su) * step;
        cur[i] = transmittance ? expNegative(tau) * tu : tu + tau;
    }
}

// t += c · g over n channels; the sweep's layer buffer g is not the accumulator t.
inline void addScaled(int n, float c, const float* __restrict g, float* __restrict t) {
    for (int k = 0; k < n; ++k) t[k] += c * g[k];
}

// A run of voxels along a row, [lo, hi]; empty when lo > hi.
struct Span {
    int lo = std::numeric_limits<int>::max(), hi = std::numeric_limits<int>::min();
    bool empty() const { return lo > hi; }
    void add(int l, int h) {
        lo = std::min(lo, l);
        hi = std::max(hi, h);
    }
};

// Per major axis a (rows along (a + 1) % 3, indexed by layer along a and row along
// (a + 2) % 3): the span of the row's voxels with extinction. Note [Rows downstream]. Only the
// axes in `axes` (bit a for axis a) are filled; a sweep reads its major axis's alone.
struct RowSpans {
    std::vector<Span> active[3];
};

RowSpans rowSpans(const Medium& m, const std::vector<float>& sigma, unsigned axes = 7u) {
    RowSpans r;
    const glm::ivec3 d = m.dims;
    for (int a = 0; a < 3; ++a)
        if (axes & (1u << a)) r.active[a].assign(std::size_t(d[a]) * std::size_t(d[(a + 2) % 3]), Span{});
    // In the dense order (x fastest), one pass for all the axes asked for.
    std::size_t i = 0;
    for (int z = 0; z < d.z; ++z)
        for (int y = 0; y < d.y; ++y)
            for (int x = 0; x < d.x; ++x, ++i) {
                if (!(sigma[i] > 0.0f)) continue;
                const int p[3] = {x, y, z};
                for (int a = 0; a < 3; ++a) {
                    if (!(axes & (1u << a))) continue;
                    const int b = (a + 1) % 3, c = (a + 2) % 3;
                    r.active[a][std::size_t(p[a]) * std::size_t(d[c]) + std::size_t(p[c])].add(p[b], p[b]);
                }
            }
    return r;
}

// Note [Rows downstream]
// Only the voxels that have extinction, or that a needed voxel of the next layer reads, are
// computed, as one span per row: voxel (c', b') of a layer reads rows c' + oc, c' + oc + 1 and
// columns b' + ob, b' + ob + 1 of the layer before, so a backward pass over the layers widens
// each row's span of voxels with extinction by the spans of the next layer's rows that read it,
// shifted by the offsets. Space beside or past the cloud that feeds no voxel of it is skipped;
// what the visits see is unchanged, since every value a needed voxel reads is computed as
// before. Voxels outside a row's span keep stale values, which no needed voxel reads (tested
// bit for bit against computing every voxel).

// Runs a group of sweeps that share their major axis and sign, so that they visit the layers in
// the same order and every cell of a layer is the same voxel for all of them (Note [Sweep
// groups]), with C channels (C = 0: transmittance, 1 value per voxel; C = kOpticalDepth: the
// optical depth, 1 value per voxel, τ(x) = τ(u) + the step's; C > 0: the gather of `source`, C
// values per voxel, voxel-major, dense). Calls visit(denseIndex, outs) once per voxel that one
// of them computes, from parallel rows of one layer at a time (distinct voxels); outs[j] is
// sweep j's values there, or null where sweep j does not need the voxel (Note [Rows
// downstream]; every voxel with extinction is needed by every sweep). The layer buffers carry
// a border of outside values (σ = 0, Tr = 1, G = 0), so the inner loops need no bounds tests
// and vectorise over the channels.
//
// Empty space upstream of the cloud costs one test per row: a row with no density whose
// upstream rows (in the previous layer) hold only outside values (Tr = 1, G = 0, σ = 0) holds
// only outside values too, and is not computed. atBoundary[] flags such rows (padded row
// index; the border rows are always flagged), per sweep and layer buffer.
constexpr int kOpticalDepth = -1;
constexpr std::size_t kMaxGroup = std::size_t(kMaxSweepGroup); // sweeps per group: the layer buffers grow with it

// Note [Sweep groups]
// A sweep reads per voxel its extinction and source (C floats, in the dense order: a cache
// line per voxel, the sweep walking the box along a row that is strided in memory) and the
// visit adds C floats into the voxel's transfer (another line). Sweeps along directions of
// the same major axis and sign walk the voxels in the same order, so a group of them reads
// each voxel's extinction and source once, keeps one copy of the layer's extinction and source
// for all, and hands all its directions' values to one visit, which adds them while the
// voxel's line is in cache. Each sweep keeps its own layer of values and its own spans.
template <class Visit>
void runSweeps(const Medium& m, const std::vector<float>& sigma, const RowSpans& spans, const std::vector<Sweep>& group, int C,
               const std::vector<float>* source, Visit&& visit) {
    const std::size_t G = group.size();
    if (G == 0 || G > kMaxGroup) throw InternalError("runSweeps: expected 1 to 8 sweeps in a group");
    const Sweep& s0 = group[0];
    const glm::ivec3 d = m.dims;
    const int nb = d[s0.b], nc = d[s0.c], layers = d[s0.major];
    const int width = C <= 0 ? 1 : C;
    const std::size_t pitch = std::size_t(nb) + 2, cells = pitch * (std::size_t(nc) + 2);
    const float boundary = C == 0 ? 1.0f : 0.0f;
    struct State {
        std::vector<Span> need; // [li · nc + ic], sweep order
        std::vector<float> prev, cur;
        std::vector<char> prevAtBoundary, curAtBoundary;
        std::ptrdiff_t off4[4];
        float w4[4];
    };
    std::vector<State> st(G);
    for (std::size_t j = 0; j < G; ++j) {
        const Sweep& s = group[j];
        if (s.major != s0.major || s.sign != s0.sign) throw InternalError("runSweeps: sweeps of a group must share their major axis and sign");
        State& t = st[j];
        t.need.assign(std::size_t(layers) * std::size_t(nc), Span{});
        for (int li = layers - 1; li >= 0; --li) {
            const int layer = s.sign > 0 ? layers - 1 - li : li;
            const Span* active = spans.active[s.major].data() + std::size_t(layer) * std::size_t(nc);
            Span* here = t.need.data() + std::size_t(li) * std::size_t(nc);
            const Span* next = li + 1 < layers ? t.need.data() + std::size_t(li + 1) * std::size_t(nc) : nullptr;
            for (int ic = 0; ic < nc; ++ic) {
                Span n = active[ic];
                if (next)
                    for (int r = ic - s.oc - 1; r <= ic - s.oc; ++r)
                        if (r >= 0 && r < nc && !next[r].empty()) n.add(next[r].lo + s.ob, next[r].hi + s.ob + 1);
                if (!n.empty()) n = {std::max(n.lo, 0), std::min(n.hi, nb - 1)};
                here[ic] = n;
            }
        }
        t.prev.assign(cells * std::size_t(width), boundary);
        t.cur = t.prev;
        t.prevAtBoundary.assign(std::size_t(nc) + 2, 1);
        t.curAtBoundary = t.prevAtBoundary;
        // Neighbour offsets (in padded cells) and bilinear weights, the same for every voxel.
        for (int q = 0; q < 4; ++q) {
            t.off4[q] = std::ptrdiff_t(s.oc + (q >> 1)) * std::ptrdiff_t(pitch) + (s.ob + (q & 1));
            t.w4[q] = ((q & 1) ? s.tb : 1.0f - s.tb) * ((q >> 1) ? s.tc : 1.0f - s.tc);
        }
    }
    // The layer's extinction and source, shared (zero outside the box); zero[] flags rows
    // known to hold zeros.
    std::vector<float> prevSigma(cells, 0.0f), curSigma(cells, 0.0f);
    std::vector<float> prevSrc(C > 0 ? cells * std::size_t(C) : 0, 0.0f), curSrc(prevSrc.size(), 0.0f);
    std::vector<char> prevZero(std::size_t(nc) + 2, 1), curZero(prevZero);
    for (int li = 0; li < layers; ++li) {
        const int layer = s0.sign > 0 ? layers - 1 - li : li; // against the light
        tbb::parallel_for(tbb::blocked_range<int>(0, nc), [&](const tbb::blocked_range<int>& rows) {
            std::vector<std::size_t> rowIndex; // the dense index of each voxel of the hull
            std::vector<float> scratch;        // gatherRow()'s coefficients
            for (int ic = rows.begin(); ic < rows.end(); ++ic) {
                const std::size_t row = std::size_t(ic) + 1;
                const bool hasDensity = !spans.active[s0.major][std::size_t(layer) * std::size_t(nc) + std::size_t(ic)].empty();
                Span computed[kMaxGroup], hull;
                bool needed = false;
                for (std::size_t j = 0; j < G; ++j) {
                    State& t = st[j];
                    const Sweep& s = group[j];
                    computed[j] = {};
                    const Span span = t.need[std::size_t(li) * std::size_t(nc) + std::size_t(ic)];
                    if (span.empty()) continue;
                    needed = true;
                    if (!hasDensity && t.prevAtBoundary[std::size_t(std::ptrdiff_t(row) + s.oc)] &&
                        t.prevAtBoundary[std::size_t(std::ptrdiff_t(row) + s.oc + 1)]) {
                        if (!t.curAtBoundary[row]) {
                            std::fill_n(t.cur.begin() + std::ptrdiff_t((row * pitch + 1) * std::size_t(width)), std::size_t(nb) * std::size_t(width), boundary);
                            t.curAtBoundary[row] = 1;
                        }
                        continue;
                    }
                    t.curAtBoundary[row] = 0;
                    computed[j] = span;
                    hull.add(span.lo, span.hi);
                }
                if (!needed) continue;
                if (!hasDensity && !curZero[row]) {
                    const std::size_t c0 = row * pitch + 1;
                    std::fill_n(curSigma.begin() + std::ptrdiff_t(c0), nb, 0.0f);
                    if (C > 0) std::fill_n(curSrc.begin() + std::ptrdiff_t(c0 * std::size_t(C)), std::size_t(nb) * std::size_t(C), 0.0f);
                }
                curZero[row] = !hasDensity;
                if (hull.empty()) continue; // every sweep that needs the row has only outside values there
                // The layer's extinction (and source) for the hull, then each sweep's span as a
                // row (gatherRow(), depthRow()), then the visits, voxel by voxel.
                const std::size_t len = std::size_t(hull.hi - hull.lo + 1), w = std::size_t(width);
                rowIndex.resize(len);
                for (int ib = hull.lo; ib <= hull.hi; ++ib) {
                    glm::ivec3 p;
                    p[s0.major] = layer;
                    p[s0.b] = ib;
                    p[s0.c] = ic;
                    const std::size_t vi = m.index(p), cell = row * pitch + std::size_t(ib) + 1;
                    rowIndex[std::size_t(ib - hull.lo)] = vi;
                    curSigma[cell] = sigma[vi];
                    if (C > 0) std::copy_n(source->data() + vi * w, C, curSrc.begin() + std::ptrdiff_t(cell * w));
                }
                if (C > 0) scratch.resize(3 * len);
                for (std::size_t j = 0; j < G; ++j) {
                    if (computed[j].empty()) continue;
                    const std::size_t c0 = row * pitch + std::size_t(computed[j].lo) + 1;
                    const int count = computed[j].hi - computed[j].lo + 1;
                    if (C > 0)
                        gatherRow(C, count, group[j].step, st[j].off4, st[j].w4, prevSigma.data() + c0, curSigma.data() + c0, prevSrc.data() + c0 * w,
                                  curSrc.data() + c0 * w, st[j].prev.data() + c0 * w, st[j].cur.data() + c0 * w, scratch.data());
                    else
                        depthRow(C == 0, count, group[j].step, st[j].off4, st[j].w4, prevSigma.data() + c0, curSigma.data() + c0,
                                 st[j].prev.data() + c0, st[j].cur.data() + c0);
                }
                for (int ib = hull.lo; ib <= hull.hi; ++ib) {
                    const std::size_t cell = row * pitch + std::size_t(ib) + 1;
                    const float* outs[kMaxGroup];
                    for (std::size_t j = 0; j < G; ++j) outs[j] = ib < computed[j].lo || ib > computed[j].hi ? nullptr : st[j].cur.data() + cell * w;
                    visit(rowIndex[std::size_t(ib - hull.lo)], outs);
                }
            }
        });
        for (State& t : st) {
            std::swap(t.prev, t.cur);
            std::swap(t.prevAtBoundary, t.curAtBoundary);
        }
        std::swap(prevSigma, curSigma);
        std::swap(prevSrc, curSrc);
        std::swap(prevZero, curZero);
    }
}

// One sweep: visit(denseIndex, values).
template <class Visit>
void runSweep(const Medium& m, const std::vector<float>& sigma, const RowSpans& spans, const Sweep& s, int C, const std::vector<float>* source,
              Visit&& visit) {
    runSweeps(m, sigma, spans, std::vector<Sweep>{s}, C, source, [&](std::size_t vi, const float* const* outs) { visit(vi, outs[0]); });
}

// The directions grouped for runSweeps(): by major axis and sign, in their order, at most
// `most` a group; each entry the directions' indices.
std::vector<std::vector<int>> sweepGroups(const std::vector<glm::dvec3>& dirs, double h, std::size_t most) {
    std::vector<std::vector<int>> bins(6), groups;
    for (std::size_t i = 0; i < dirs.size(); ++i) {
        const Sweep s = makeSweep(dirs[i], h);
        bins[std::size_t(2 * s.major + (s.sign > 0 ? 1 : 0))].push_back(int(i));
    }
    for (const std::vector<int>& bin : bins)
        for (std::size_t at = 0; at < bin.size(); at += most)
            groups.emplace_back(bin.begin() + std::ptrdiff_t(at), bin.begin() + std::ptrdiff_t(std::min(bin.size(), at + most)));
    return groups;
}

double bandZeroSum(const std::vector<float>& t, int n) {
    double s = 0.0;
    for (std::size_t i = 0; i < t.size(); i += std::size_t(n)) s += double(t[i]);
    return s;
}

} // namespace

int automaticRefinement(const Medium& m) {
    const double tau = maxVoxelOpticalDepth(m);
    int s = std::clamp(int(std::ceil(tau / kThickVoxel)), 1, kMaxAutomaticRefinement);
    s |= 1; // odd: refineMedium()
    while (s > 1 && double(m.voxelCount()) * s * s * s > double(kMaxMediumVoxels)) s -= 2;
    return s;
}

std::uint64_t transferMemory(const Medium& input, const TransferOptions& o) {
    const Medium m = effectiveMedium(input);
    const int refine = o.refine == 0 ? automaticRefinement(m) : std::max(1, o.refine);
    const double s3 = double(refine) * refine * refine;
    const double box = double(m.voxelCount()) * s3;
    // Active voxels after refining: the coarse ones times s³, plus the fine voxels of the ramp
    // around them (bounded by the box).
    const double active = std::min(box, double(m.activeCount()) * s3 * 1.3);
    const double n = double(o.order) * o.order;
    // The sweeps' layers: per cell of the largest face, two of n² floats per direction of a
    // group and two shared (the source), and the shared extinction.
    const glm::dvec3 d = glm::dvec3(m.dims) * double(refine) + 2.0;
    const double face = std::max({d.x * d.y, d.y * d.z, d.z * d.x});
    const double layers = face * (2.0 * n * (std::clamp(o.sweepGroup, 1, kMaxSweepGroup) + 1) + 2.0) * 4.0;
    const double bytes = box * (4.0 * 4.0 + 4.0 * n) + active * (4.0 * 4.0 * n + 8.0) + layers;
    return bytes >= 1.8e19 ? std::numeric_limits<std::uint64_t>::max() : std::uint64_t(bytes);
}

TransferField precomputeTransfer(const Medium& input, const TransferOptions& o, TransferReport& report, const BounceCallback& onBounce) {
    validate(input, "cloud medium");
    if (o.order < 1 || o.order > kMaxFileOrder)
        throw InvalidArgument("cloud transfer: order: expected 1 to " + std::to_string(kMaxFileOrder) + ", got " + std::to_string(o.order));
    if (o.maxBounces < 0) throw InvalidArgument("cloud transfer: bounces: expected >= 0");
    if (!(o.tolerance >= 0.0)) throw InvalidArgument("cloud transfer: tolerance: expected >= 0");
    if (o.directions < 0) throw InvalidArgument("cloud transfer: directions: expected >= 0");
    if (o.sweepGroup < 1 || o.sweepGroup > kMaxSweepGroup)
        throw InvalidArgument("cloud transfer: sweepGroup: expected 1 to " + std::to_string(kMaxSweepGroup) + ", got " + std::to_string(o.sweepGroup));
    if (o.refine < 0 || o.refine > 15 || (o.refine > 0 && o.refine % 2 == 0))
        throw InvalidArgument("cloud transfer: refine: expected 0 (automatic) or an odd factor 1 to 15, got " + std::to_string(o.refine));
    if (o.maxMemory > 0) {
        const std::uint64_t need = transferMemory(input, o);
        if (need > o.maxMemory) {
            char buf[160];
            std::snprintf(buf, sizeof buf, "cloud transfer: maxMemory: the precompute needs about %.0f MiB, more than the limit of %.0f MiB",
                          double(need) / 1048576.0, double(o.maxMemory) / 1048576.0);
            throw InvalidArgument(std::string(buf) + " (order " + std::to_string(o.order) + ", refine " +
                                  std::to_string(o.refine == 0 ? automaticRefinement(effectiveMedium(input)) : o.refine) + ")");
        }
    }
    const auto start = std::chrono::steady_clock::now();
    const Medium coarse = effectiveMedium(input);
    const int refine = o.refine == 0 ? automaticRefinement(coarse) : o.refine;
    const Medium m = refineMedium(coarse, refine);
    const int n = o.order * o.order;
    const int D = o.directions > 0 ? o.directions : std::max(64, 4 * n);

    TransferField field;
    field.medium = m;
    field.g = input.g;
    field.order = o.order;
    std::vector<std::int32_t> slot(m.voxelCount(), -1);
    for (std::size_t i = 0; i < m.voxelCount(); ++i)
        if (m.density[i] > 0.0f) {
            slot[i] = std::int32_t(field.active.size());
            field.active.push_back(std::uint32_t(i));
        }
    std::vector<float> sigma(m.voxelCount());
    for (std::size_t i = 0; i < sigma.size(); ++i) sigma[i] = float(m.extinction(i));
    const RowSpans spans = rowSpans(m, sigma);
    report = {};
    report.refine = refine;
    report.maxVoxelOpticalDepth = maxVoxelOpticalDepth(m);
    report.activeVoxels = field.active.size();
    report.boxVoxels = m.voxelCount();
    report.directions = D;
    field.allocate();
    // Voxel-major while sweeping (each voxel's n² values together), packed at the end.
    std::vector<float> work(field.active.size() * std::size_t(n), 0.0f);
    if (field.active.empty() || m.albedo == 0.0) { // nothing scatters
        report.converged = field.converged = true;
        report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return field;
    }

    auto now = [] { return std::chrono::steady_clock::now(); };
    // Direct transfer: t⁰_k += (a/D) Y_k(ω) Tr(x, ω) per direction (equal-weight Fibonacci
    // quadrature, 4π/D each, times the phase 1/4π).
    // Each sweep writes its transmittance to a slice of its own (direction-major, one float per
    // active voxel: a slice stays in cache, where the voxel's n² coefficients, in the sweep's
    // order, would not), and after each group of sweeps (Note [Sweep groups]) one pass in voxel
    // order adds them up.
    const std::vector<glm::dvec3> dirs = sh::fibonacciSphere(D);
    const std::vector<std::vector<int>> groups = sweepGroups(dirs, m.voxelSize, std::size_t(o.sweepGroup));
    {
        const auto t0 = now();
        const float c = float(m.albedo / D);
        const std::size_t N = field.active.size();
        std::vector<double> yd(static_cast<std::size_t>(n));
        std::vector<float> y(kMaxGroup * std::size_t(n));
        std::vector<float> trGroup(kMaxGroup * N);
        for (const std::vector<int>& group : groups) {
            std::vector<Sweep> sweeps;
            for (std::size_t j = 0; j < group.size(); ++j) {
                const glm::dvec3& w = dirs[std::size_t(group[j])];
                sh::evalBasis(o.order, w, yd);
                for (int k = 0; k < n; ++k) y[j * std::size_t(n) + std::size_t(k)] = c * float(yd[std::size_t(k)]);
                sweeps.push_back(makeSweep(w, m.voxelSize));
            }
            const std::size_t count = group.size();
            runSweeps(m, sigma, spans, sweeps, 0, nullptr, [&](std::size_t vi, const float* const* tr) {
                if (slot[vi] < 0) return;
                for (std::size_t j = 0; j < count; ++j) trGroup[j * N + std::size_t(slot[vi])] = tr[j] ? tr[j][0] : 0.0f; // never null
            });
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, N, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
                for (std::size_t a = r.begin(); a < r.end(); ++a)
                    for (std::size_t j = 0; j < count; ++j) addScaled(n, trGroup[j * N + a], y.data() + j * std::size_t(n), work.data() + a * std::size_t(n));
            });
        }
        BounceReport b{0, 1.0, std::numeric_limits<double>::infinity(), std::chrono::duration<double>(now() - t0).count()};
        report.bounces.push_back(b);
        if (onBounce) onBounce(b);
    }

    // Bounces: the source is the last bounce's transfer, dense.
    std::vector<float> last = work;
    double total = bandZeroSum(work, n), previous = total;
    const float cb = float(m.albedo / D);
    std::vector<std::vector<Sweep>> groupSweeps;
    for (const std::vector<int>& group : groups) {
        groupSweeps.emplace_back();
        for (const int i : group) groupSweeps.back().push_back(makeSweep(dirs[std::size_t(i)], m.voxelSize));
    }
    // The dense source is zero but at the voxels with density, which each bounce overwrites:
    // allocated and zeroed once (n² floats per box voxel, 100 MB for the Disney cloud at order 4).
    std::vector<float> dense(m.voxelCount() * std::size_t(n), 0.0f), next(work.size());
    for (int bounce = 1; bounce <= o.maxBounces; ++bounce) {
        const auto t0 = now();
        for (std::size_t a = 0; a < field.active.size(); ++a)
            std::copy_n(last.data() + a * std::size_t(n), n, dense.data() + std::size_t(field.active[a]) * std::size_t(n));
        std::fill(next.begin(), next.end(), 0.0f);
        for (const std::vector<Sweep>& sweeps : groupSweeps)
            runSweeps(m, sigma, spans, sweeps, n, &dense, [&](std::size_t vi, const float* const* g) {
                if (slot[vi] < 0) return;
                float* t = next.data() + std::size_t(slot[vi]) * std::size_t(n);
                for (std::size_t j = 0; j < sweeps.size(); ++j)
                    if (g[j]) addScaled(n, cb, g[j], t); // every sweep needs a voxel with density: never null
            });
        const double added = bandZeroSum(next, n);
        for (std::size_t i = 0; i < next.size(); ++i) work[i] += next[i];
        total += added;
        // The rest of the series, if it shrinks geometrically as the last two bounces did.
        const double r = previous > 0.0 ? added / previous : 1.0;
        const double remaining = added <= 0.0 ? 0.0 : (r < 1.0 ? added * r / (1.0 - r) : std::numeric_limits<double>::infinity());
        previous = added;
        BounceReport b{bounce, total > 0.0 ? added / total : 0.0, total > 0.0 ? remaining / total : 0.0,
                       std::chrono::duration<double>(now() - t0).count()};
        report.bounces.push_back(b);
        if (onBounce) onBounce(b);
        field.bounces = bounce;
        std::swap(last, next);
        if (b.remaining < o.tolerance) {
            field.converged = true;
            break;
        }
    }
    for (std::size_t a = 0; a < field.active.size(); ++a)
        for (int k = 0; k < n; ++k) field.transfer[field.at(a, k)] = work[a * std::size_t(n) + std::size_t(k)];
    report.converged = field.converged;
    report.seconds = std::chrono::duration<double>(now() - start).count();
    return field;
}

namespace {

using V8 = float __attribute__((vector_size(TransferField::kBlock * sizeof(float))));
using V4 = float __attribute__((vector_size(4 * sizeof(float))));

// Note [Relight traffic]
// The relight is a stream: per voxel it reads n² floats of transfer and writes 3 of RGB, so
// its time is its memory traffic. Three things keep that traffic at what the data needs:
//   * lanes are voxels (coefficient-major 8-voxel blocks), so the transfer is read once, in
//     order, with no shuffles;
//   * a block of 8 consecutive voxels (TransferField::runs) reads one index instead of eight
//     and writes its 24 output floats as three interleaved vectors;
//   * for an output larger than the caches, those writes are non-temporal (movntps, 16-byte
//     aligned: the run's first voxel a multiple of 4), so the cache lines of the output are
//     not first read from memory (write-allocate would add 12 bytes per voxel to the 64+12).
// Scattered blocks (cloud edges) write voxel by voxel. All paths compute the same sums in the
// same order, so the result does not depend on which path a block takes.
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
void relightBlocks(const TransferField& f, const float* L /* [3][n] */, std::size_t firstBlock, std::size_t lastBlock,
                   bool stream, float* radiance) {
    const int n = f.coefficientCount();
    const float* transfer = f.transfer.data();
    const std::uint32_t* runs = f.runs.data();
    const std::uint32_t* active = f.active.data();
    const std::size_t count = f.active.size();
    for (std::size_t blk = firstBlock; blk < lastBlock; ++blk) {
        const float* t = transfer + blk * TransferField::kBlock * std::size_t(n);
        V8 r{}, g{}, b{};
        for (int k = 0; k < n; ++k) {
            V8 tk;
            std::memcpy(&tk, t + std::size_t(k) * TransferField::kBlock, sizeof(V8));
            r += tk * L[k];
            g += tk * L[n + k];
            b += tk * L[2 * n + k];
        }
        const std::uint32_t run = runs[blk];
        if (run != TransferField::kScattered) {
            // Eight consecutive voxels: interleave to rgb rgb … (24 floats).
            const V8 rg0 = __builtin_shufflevector(r, g, 0, 8, 0, 1, 9, 1, 2, 10);   // r0 g0 _ r1 g1 _ r2 g2
            const V8 o0 = __builtin_shufflevector(rg0, b, 0, 1, 8, 3, 4, 9, 6, 7);   // r0 g0 b0 r1 g1 b1 r2 g2
            const V8 rb1 = __builtin_shufflevector(r, b, 3, 3, 11, 4, 4, 12, 5, 5);  // r3 _ b3 r4 _ b4 r5 _
            const V8 t1 = __builtin_shufflevector(rb1, g, 0, 11, 2, 3, 12, 5, 6, 13); // r3 g3 b3 r4 g4 b4 r5 g5
            const V8 o1 = __builtin_shufflevector(t1, b, 10, 0, 1, 2, 3, 4, 5, 6);   // b2 r3 g3 b3 r4 g4 b4 r5
            const V8 o1b = __builtin_shufflevector(t1, t1, 7, 7, 7, 7, 7, 7, 7, 7);  // g5
            const V8 gb2 = __builtin_shufflevector(g, b, 6, 14, 7, 15, 7, 15, 7, 15); // g6 b6 g7 b7 …
            const V8 o2 = __builtin_shufflevector(__builtin_shufflevector(o1b, b, 0, 13, 0, 0, 0, 0, 0, 0), // g5 b5
                                                  __builtin_shufflevector(r, gb2, 6, 8, 9, 7, 10, 11, 0, 0),  // r6 g6 b6 r7 g7 b7
                                                  0, 1, 8, 9, 10, 11, 12, 13);                                 // g5 b5 r6 g6 b6 r7 g7 b7
            float* out = radiance + std::size_t(run) * 3;
            if (stream && (reinterpret_cast<std::uintptr_t>(out) & 15) == 0) {
                _mm_stream_ps(out, __m128(__builtin_shufflevector(o0, o0, 0, 1, 2, 3)));
                _mm_stream_ps(out + 4, __m128(__builtin_shufflevector(o0, o0, 4, 5, 6, 7)));
                _mm_stream_ps(out + 8, __m128(__builtin_shufflevector(o1, o1, 0, 1, 2, 3)));
                _mm_stream_ps(out + 12, __m128(__builtin_shufflevector(o1, o1, 4, 5, 6, 7)));
                _mm_stream_ps(out + 16, __m128(__builtin_shufflevector(o2, o2, 0, 1, 2, 3)));
                _mm_stream_ps(out + 20, __m128(__builtin_shufflevector(o2, o2, 4, 5, 6, 7)));
            } else {
                std::memcpy(out, &o0, sizeof(V8));
                std::memcpy(out + 8, &o1, sizeof(V8));
                std::memcpy(out + 16, &o2, sizeof(V8));
            }
            continue;
        }
        const std::size_t a0 = blk * TransferField::kBlock;
        const std::size_t lanes = std::min(TransferField::kBlock, count - a0);
        for (std::size_t l = 0; l < lanes; ++l) {
            float* out = radiance + std::size_t(active[a0 + l]) * 3;
            out[0] = r[l];
            out[1] = g[l];
            out[2] = b[l];
        }
    }
    if (stream) _mm_sfence(); // the streamed stores are visible before the task ends
}

} // namespace

void relight(const TransferField& f, const sh::RadianceSH& lighting, std::vector<float>& radiance) {
    const int n = f.coefficientCount();
    if (lighting.order() != f.order)
        throw InvalidArgument("cloud relight: lighting: expected order " + std::to_string(f.order) + ", got " + std::to_string(lighting.order()));
    if (f.runs.size() != f.blockCount() || f.transfer.size() != f.blockCount() * TransferField::kBlock * std::size_t(n))
        throw InvalidArgument("cloud relight: field: transfer and runs not sized for its active voxels (call allocate())");
    radiance.resize(f.medium.voxelCount() * 3, 0.0f);
    float L[3 * 64];
    for (int k = 0; k < n; ++k)
        for (int ch = 0; ch < 3; ++ch) L[ch * n + k] = float(lighting[k][ch]);
    // Stream past the caches only when the output would not stay in them anyway.
    constexpr std::size_t kStreamBytes = std::size_t(8) << 20;
    const bool stream = radiance.size() * sizeof(float) >= kStreamBytes;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f.blockCount(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        relightBlocks(f, L, r.begin(), r.end(), stream, radiance.data());
    });
}

SunScattering sunScattering(const TransferField& f, const DeltaSun& sun) {
    const double len = glm::length(sun.direction);
    if (!(len > 0.0 && std::isfinite(len))) throw InvalidArgument("cloud sun: direction: expected a finite non-zero vector");
    for (int ch = 0; ch < 3; ++ch)
        if (!(sun.irradiance[ch] >= 0.0 && sun.irradiance[ch] <= 1e30))
            throw InvalidArgument("cloud sun: irradiance: expected finite values >= 0");
    const Medium& m = f.medium;
    SunScattering out;
    out.sun = {sun.direction / len, sun.irradiance};
    out.g = f.g;
    // Undo the similarity relation (effectiveMedium()): a' = a (1 − g) / (1 − a g) gives
    // a = a' / (1 − g + a' g), and σ_t = σ_t' / (1 − a g).
    out.albedo = m.albedo / (1.0 - f.g + m.albedo * f.g);
    out.extinctionScale = 1.0 / (1.0 - out.albedo * f.g);
    std::vector<float> sigma(m.voxelCount());
    for (std::size_t i = 0; i < sigma.size(); ++i) sigma[i] = float(m.extinction(i) * out.extinctionScale);
    out.opticalDepth.assign(m.voxelCount(), 0.0f);
    const Sweep sweep = makeSweep(out.sun.direction, m.voxelSize);
    runSweep(m, sigma, rowSpans(m, sigma, 1u << sweep.major), sweep, kOpticalDepth, nullptr,
             [&](std::size_t vi, const float* tau) { out.opticalDepth[vi] = tau[0]; });
    return out;
}

namespace {

std::string coeffName(int k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "transfer_%02d", k);
    return buf;
}

} // namespace

void writeTransfer(const std::filesystem::path& path, const TransferField& f) {
    requireFiniteOutput(f.transfer, path.string(), "transfer coefficients");
    requireFiniteOutput(f.medium.density, path.string(), "density");
    openvdb::initialize(); // idempotent and thread-safe
    const Medium& m = f.medium;
    const int n = f.coefficientCount();
    openvdb::math::Transform::Ptr xform = openvdb::math::Transform::createLinearTransform(m.voxelSize);
    xform->postTranslate(openvdb::Vec3d(m.origin.x, m.origin.y, m.origin.z));
    openvdb::GridPtrVec grids;
    auto makeGrid = [&](const std::string& name) {
        openvdb::FloatGrid::Ptr g = openvdb::FloatGrid::create(0.0f);
        g->setName(name);
        g->setTransform(xform);
        g->setGridClass(openvdb::GRID_FOG_VOLUME);
        g->insertMeta("nimbus_order", openvdb::Int32Metadata(f.order));
        g->insertMeta("nimbus_albedo", openvdb::DoubleMetadata(m.albedo));
        g->insertMeta("nimbus_density_scale", openvdb::DoubleMetadata(m.densityScale));
        g->insertMeta("nimbus_g", openvdb::DoubleMetadata(f.g));
        g->insertMeta("nimbus_bounces", openvdb::Int32Metadata(f.bounces));
        g->insertMeta("nimbus_converged", openvdb::BoolMetadata(f.converged));
        grids.push_back(g);
        return g;
    };
    openvdb::FloatGrid::Ptr density = makeGrid("density");
    std::vector<openvdb::FloatGrid::Ptr> coeff;
    for (int k = 0; k < n; ++k) coeff.push_back(makeGrid(coeffName(k)));
    {
        auto acc = density->getAccessor();
        std::vector<openvdb::FloatGrid::Accessor> accs;
        for (auto& g : coeff) accs.push_back(g->getAccessor());
        for (std::size_t a = 0; a < f.active.size(); ++a) {
            const std::size_t vi = f.active[a];
            const glm::ivec3 p = m.coord(vi);
            const openvdb::Coord c(p.x, p.y, p.z);
            acc.setValue(c, m.density[vi]);
            for (int k = 0; k < n; ++k) accs[std::size_t(k)].setValue(c, f.value(a, k));
        }
    }
    openvdb::MetaMap meta;
    meta.insertMeta("creator", openvdb::StringMetadata("nimbus cloud precompute"));
    vdb::writeVdbFile(path, openvdb::GridCPtrVec(grids.begin(), grids.end()), meta);
}

namespace {

TransferField readTransferGrids(const std::string& name, const Medium& m) {
    openvdb::io::File file(name);
    file.open();
    const openvdb::GridBase::Ptr first = file.readGridMetadata("density");
    auto metaInt = [&](const char* key) {
        const auto v = first->getMetadata<openvdb::Int32Metadata>(key);
        if (!v) throw FileError(name + ": grid 'density': metadata " + key + " missing; not written by nimbus cloud precompute");
        return v->value();
    };
    auto metaDouble = [&](const char* key) {
        const auto v = first->getMetadata<openvdb::DoubleMetadata>(key);
        if (!v) throw FileError(name + ": grid 'density': metadata " + key + " missing; not written by nimbus cloud precompute");
        return v->value();
    };
    TransferField f;
    f.order = metaInt("nimbus_order");
    if (f.order < 1 || f.order > kMaxFileOrder)
        throw FileError(name + ": metadata nimbus_order: expected 1 to " + std::to_string(kMaxFileOrder) + ", got " + std::to_string(f.order));
    f.bounces = metaInt("nimbus_bounces");
    const auto conv = first->getMetadata<openvdb::BoolMetadata>("nimbus_converged");
    f.converged = conv && conv->value();
    f.medium = m;
    f.medium.albedo = metaDouble("nimbus_albedo");
    f.medium.densityScale = metaDouble("nimbus_density_scale");
    if (!(f.medium.albedo >= 0.0 && f.medium.albedo <= 1.0))
        throw FileError(name + ": metadata nimbus_albedo: expected 0 to 1, got " + formatNumber(f.medium.albedo));
    if (!(f.medium.densityScale >= 0.0 && f.medium.densityScale <= 1e6))
        throw FileError(name + ": metadata nimbus_density_scale: expected 0 to 1e6 per metre, got " + formatNumber(f.medium.densityScale));
    if (f.bounces < 0) throw FileError(name + ": metadata nimbus_bounces: expected 0 or more, got " + std::to_string(f.bounces));
    // Files from before forward scattering have no asymmetry: they render as isotropic media.
    if (const auto g = first->getMetadata<openvdb::DoubleMetadata>("nimbus_g")) f.g = g->value();
    if (!(f.g > -1.0 && f.g < 1.0)) throw FileError(name + ": metadata nimbus_g: expected -1 < g < 1, got " + formatNumber(f.g));
    const int n = f.coefficientCount();
    for (std::size_t i = 0; i < m.voxelCount(); ++i)
        if (m.density[i] > 0.0f) f.active.push_back(std::uint32_t(i));
    f.allocate();
    for (int k = 0; k < n; ++k) {
        openvdb::GridBase::Ptr base;
        try {
            base = file.readGrid(coeffName(k));
        } catch (const openvdb::Exception&) {
            throw FileError(name + ": grid '" + coeffName(k) + "' missing (order " + std::to_string(f.order) + " needs " +
                            std::to_string(n) + " transfer grids)");
        }
        const openvdb::FloatGrid::Ptr g = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        if (!g) throw FileError(name + ": grid '" + coeffName(k) + "': expected float values");
        // The dense box starts at the index of loadMedium()'s origin in this grid.
        const openvdb::Coord lo = g->transform().worldToIndexNodeCentered(openvdb::Vec3d(m.origin.x, m.origin.y, m.origin.z));
        auto acc = g->getConstAccessor();
        for (std::size_t a = 0; a < f.active.size(); ++a) {
            const glm::ivec3 p = m.coord(f.active[a]);
            const openvdb::Coord c = lo + openvdb::Coord(p.x, p.y, p.z);
            const float v = acc.getValue(c);
            if (!std::isfinite(v)) throw FileError(name + ": grid '" + coeffName(k) + "': non-finite value");
            f.transfer[f.at(a, k)] = v;
        }
    }
    return f;
}

} // namespace

TransferField readTransfer(const std::filesystem::path& path) {
    openvdb::initialize(); // idempotent and thread-safe
    const std::string name = path.string();
    vdb::requireIntactVdb(path, "a cloud transfer file (nimbus cloud precompute)");
    const Medium m = loadMedium(path, "density");
    return guardLibraryRead(name, "OpenVDB file", [&] { return readTransferGrids(name, m); });
}

} // namespace nimbus::cloud
