// bench/cloud_sweep_baseline.h — one bounce of the cloud transfer as nimbus computed it when
// issue 19 was filed (commit 68dcaa1): one direction at a time over the whole box, every voxel
// of every row that is not upstream empty space, per voxel its scalar step and a C-channel
// gather. Kept, unchanged but for its packaging, as the baseline that BM_BounceDisneyVsIssueStart
// sets the current sweep against in the same run (the speed aim is a ratio to it).
// Not used by nimbus itself; transfer.cpp's Note [Sweeps] documents the method.
#pragma once

#include <nimbus/cloud/medium.h>
#include <nimbus/sh/windowing.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace nimbus::bench::baseline {

struct Sweep {
    int major = 0, b = 1, c = 2;
    int sign = 1;
    int ob = 0, oc = 0;
    float tb = 0.0f, tc = 0.0f;
    float step = 0.0f;
};

inline Sweep makeSweep(const glm::dvec3& w, double h) {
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
    if (s.ob == 1) s.ob = 0, s.tb = 1.0f;
    if (s.oc == 1) s.oc = 0, s.tc = 1.0f;
    s.step = float(h * std::sqrt(1.0 + fb * fb + fc * fc));
    return s;
}

// The gather of `source` (C values per voxel, voxel-major, dense) along one sweep; visit(vi, g).
template <class Visit>
void runSweep(const cloud::Medium& m, const std::vector<float>& sigma, const Sweep& s, int C, const std::vector<float>& source,
              Visit&& visit) {
    const glm::ivec3 d = m.dims;
    const int nb = d[s.b], nc = d[s.c], layers = d[s.major];
    const std::size_t pitch = std::size_t(nb) + 2, cells = pitch * (std::size_t(nc) + 2);
    std::vector<float> prev(cells * std::size_t(C), 0.0f), cur(prev);
    std::vector<float> prevSigma(cells, 0.0f), curSigma(cells, 0.0f);
    std::vector<float> prevSrc(prev.size(), 0.0f), curSrc(prevSrc.size(), 0.0f);
    std::vector<char> prevAtBoundary(std::size_t(nc) + 2, 1), curAtBoundary(prevAtBoundary);
    std::ptrdiff_t off4[4];
    float w4[4];
    for (int q = 0; q < 4; ++q) {
        off4[q] = std::ptrdiff_t(s.oc + (q >> 1)) * std::ptrdiff_t(pitch) + (s.ob + (q & 1));
        w4[q] = ((q & 1) ? s.tb : 1.0f - s.tb) * ((q >> 1) ? s.tc : 1.0f - s.tc);
    }
    for (int li = 0; li < layers; ++li) {
        const int layer = s.sign > 0 ? layers - 1 - li : li;
        tbb::parallel_for(tbb::blocked_range<int>(0, nc), [&](const tbb::blocked_range<int>& rows) {
            for (int ic = rows.begin(); ic < rows.end(); ++ic) {
                const std::size_t row = std::size_t(ic) + 1;
                if (prevAtBoundary[std::size_t(std::ptrdiff_t(row) + s.oc)] && prevAtBoundary[std::size_t(std::ptrdiff_t(row) + s.oc + 1)]) {
                    bool empty = true;
                    glm::ivec3 p;
                    p[s.major] = layer;
                    p[s.c] = ic;
                    for (int ib = 0; ib < nb && empty; ++ib) {
                        p[s.b] = ib;
                        empty = sigma[m.index(p)] == 0.0f;
                    }
                    if (empty) {
                        if (!curAtBoundary[row]) {
                            const std::size_t c0 = row * pitch + 1;
                            std::fill_n(cur.begin() + std::ptrdiff_t(c0 * std::size_t(C)), std::size_t(nb) * std::size_t(C), 0.0f);
                            std::fill_n(curSigma.begin() + std::ptrdiff_t(c0), nb, 0.0f);
                            std::fill_n(curSrc.begin() + std::ptrdiff_t(c0 * std::size_t(C)), std::size_t(nb) * std::size_t(C), 0.0f);
                            curAtBoundary[row] = 1;
                        }
                        continue;
                    }
                }
                curAtBoundary[row] = 0;
                for (int ib = 0; ib < nb; ++ib) {
                    glm::ivec3 p;
                    p[s.major] = layer;
                    p[s.b] = ib;
                    p[s.c] = ic;
                    const std::size_t vi = m.index(p);
                    const std::size_t cell = (std::size_t(ic) + 1) * pitch + std::size_t(ib) + 1;
                    const float sx = sigma[vi];
                    curSigma[cell] = sx;
                    std::size_t n4[4];
                    float su = 0.0f;
                    for (int q = 0; q < 4; ++q) {
                        n4[q] = std::size_t(std::ptrdiff_t(cell) + off4[q]);
                        su += w4[q] * prevSigma[n4[q]];
                    }
                    const float e = std::exp(-0.5f * (sx + su) * s.step);
                    float* out = &cur[cell * std::size_t(C)];
                    const float tau = 0.5f * (sx + su) * s.step;
                    float wu = tau < 0.05f ? tau * (0.5f - tau * (1.0f / 3.0f - tau * 0.125f)) : (1.0f - e) / tau - e;
                    float wx = (1.0f - e) - wu;
                    if (su <= 0.0f) wx += wu, wu = 0.0f;
                    if (sx <= 0.0f) wu += wx, wx = 0.0f;
                    const float a0 = wx;
                    float bq[4], cq[4];
                    for (int q = 0; q < 4; ++q) {
                        bq[q] = su > 0.0f ? wu * (w4[q] * prevSigma[n4[q]] / su) : 0.0f;
                        cq[q] = e * w4[q];
                    }
                    const float* sxv = source.data() + vi * std::size_t(C);
                    float* srcOut = &curSrc[cell * std::size_t(C)];
                    const float* g0 = &prev[n4[0] * std::size_t(C)];
                    const float* g1 = &prev[n4[1] * std::size_t(C)];
                    const float* g2 = &prev[n4[2] * std::size_t(C)];
                    const float* g3 = &prev[n4[3] * std::size_t(C)];
                    const float* s0 = &prevSrc[n4[0] * std::size_t(C)];
                    const float* s1 = &prevSrc[n4[1] * std::size_t(C)];
                    const float* s2 = &prevSrc[n4[2] * std::size_t(C)];
                    const float* s3 = &prevSrc[n4[3] * std::size_t(C)];
                    for (int k = 0; k < C; ++k) {
                        srcOut[k] = sxv[k];
                        out[k] = a0 * sxv[k] + bq[0] * s0[k] + bq[1] * s1[k] + bq[2] * s2[k] + bq[3] * s3[k] + cq[0] * g0[k] + cq[1] * g1[k] +
                                 cq[2] * g2[k] + cq[3] * g3[k];
                    }
                    visit(vi, out);
                }
            }
        });
        std::swap(prev, cur);
        std::swap(prevSigma, curSigma);
        std::swap(prevSrc, curSrc);
        std::swap(prevAtBoundary, curAtBoundary);
    }
}

// One bounce from `last` (n = order² values per voxel with density, in the medium's voxel
// order) into the returned next bounce, and its seconds: the dense source built, D directions
// swept, each voxel's gathers added up. As the bounce loop of 68dcaa1's precomputeTransfer().
inline std::vector<float> bounce(const cloud::Medium& m, int order, int D, const std::vector<float>& last, double& seconds) {
    const int n = order * order;
    std::vector<float> sigma(m.voxelCount());
    std::vector<std::int32_t> slot(m.voxelCount(), -1);
    std::vector<std::uint32_t> active;
    for (std::size_t i = 0; i < sigma.size(); ++i) {
        sigma[i] = float(m.extinction(i));
        if (m.density[i] > 0.0f) {
            slot[i] = std::int32_t(active.size());
            active.push_back(std::uint32_t(i));
        }
    }
    const float cb = float(m.albedo / D);
    const std::vector<glm::dvec3> dirs = sh::fibonacciSphere(D);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<float> dense(m.voxelCount() * std::size_t(n), 0.0f);
    for (std::size_t a = 0; a < active.size(); ++a)
        std::copy_n(last.data() + a * std::size_t(n), n, dense.data() + std::size_t(active[a]) * std::size_t(n));
    std::vector<float> next(active.size() * std::size_t(n), 0.0f);
    for (const glm::dvec3& w : dirs)
        runSweep(m, sigma, makeSweep(w, m.voxelSize), n, dense, [&](std::size_t vi, const float* g) {
            if (slot[vi] < 0) return;
            float* t = next.data() + std::size_t(slot[vi]) * std::size_t(n);
            for (int k = 0; k < n; ++k) t[k] += cb * g[k];
        });
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return next;
}

} // namespace nimbus::bench::baseline
