// Local, deformable PRT: zonal lobes fitted to each vertex's transfer (nimbus/prt/lobe_fit.h).
#include <nimbus/prt/lobe_fit.h>

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

namespace nimbus::prt {

namespace {

constexpr int kCandidates = 256;   // axes tried for each lobe before the local search
constexpr int kRefineRounds = 200;  // local-search rounds at most (a step halves when none improves)
constexpr double kFirstStep = 0.2;  // [rad] the local search's first step (about the candidates' spacing)
constexpr double kLastStep = 1e-5;  // [rad] where it stops
// Rec. 709 luminance weights: the axes are fitted to the luminance transfer.
constexpr double kLuma[3] = {0.2126, 0.7152, 0.0722};


// Σ_l (c_l T_l(s))²: the energy one lobe at s takes from a transfer T (n² values), with y the
// basis at s. A single lobe's best zonal coefficients are g_l = c_l Σ_m T_lm Y_lm(s).
double capturedEnergy(const double* t, const double* y, int order) {
    double e = 0.0;
    for (int l = 0; l < order; ++l) {
        double d = 0.0;
        for (int m = -l; m <= l; ++m) d += t[l * (l + 1) + m] * y[l * (l + 1) + m];
        e += zonalScale(l) * zonalScale(l) * d * d;
    }
    return e;
}

// Least squares per band for fixed axes: min ‖Σ_j g_j a_j − T_l‖ with a_j = c_l Y_l·(s_j), by
// the normal equations with a small ridge (band 0's columns are all alike). K ≤ kMaxLobes.
void solveBand(int l, int lobes, const std::vector<std::vector<double>>& basis, const double* t, double* g) {
    double a[kMaxLobes][kMaxLobes] = {}, b[kMaxLobes] = {};
    const double c = zonalScale(l);
    for (int i = 0; i < lobes; ++i) {
        for (int j = 0; j < lobes; ++j) {
            double d = 0.0;
            for (int m = -l; m <= l; ++m) d += basis[std::size_t(i)][std::size_t(l * (l + 1) + m)] * basis[std::size_t(j)][std::size_t(l * (l + 1) + m)];
            a[i][j] = c * c * d;
        }
        double d = 0.0;
        for (int m = -l; m <= l; ++m) d += basis[std::size_t(i)][std::size_t(l * (l + 1) + m)] * t[l * (l + 1) + m];
        b[i] = c * d;
    }
    double trace = 0.0;
    for (int i = 0; i < lobes; ++i) trace += a[i][i];
    for (int i = 0; i < lobes; ++i) a[i][i] += 1e-9 * trace + 1e-300;
    // Gaussian elimination with partial pivoting (K ≤ 8).
    for (int col = 0; col < lobes; ++col) {
        int p = col;
        for (int r = col + 1; r < lobes; ++r)
            if (std::abs(a[r][col]) > std::abs(a[p][col])) p = r;
        if (p != col) {
            for (int k = 0; k < lobes; ++k) std::swap(a[p][k], a[col][k]);
            std::swap(b[p], b[col]);
        }
        for (int r = col + 1; r < lobes; ++r) {
            const double f = a[r][col] / a[col][col];
            for (int k = col; k < lobes; ++k) a[r][k] -= f * a[col][k];
            b[r] -= f * b[col];
        }
    }
    for (int i = lobes - 1; i >= 0; --i) {
        double s = b[i];
        for (int k = i + 1; k < lobes; ++k) s -= a[i][k] * g[k];
        g[i] = s / a[i][i];
    }
}

} // namespace

LobeTransfer fitLobes(const TransferField& f, int lobes, LobeFitReport* report) {
    if (lobes < 1 || lobes > kMaxLobes) throw InvalidArgument("fitLobes: lobes: expected 1 to " + std::to_string(kMaxLobes) + ", got " + std::to_string(lobes));
    const int n = f.coefficientCount(), order = f.order;
    const std::size_t V = f.vertexCount();
    if (f.transfer.size() != V * std::size_t(n) * 3 || f.normals.size() != V)
        throw InvalidArgument("fitLobes: the field's arrays disagree with its " + std::to_string(V) + " vertices");
    const auto start = std::chrono::steady_clock::now();
    LobeTransfer out;
    out.order = order;
    out.lobes = lobes;
    out.normals = f.normals;
    out.axes.assign(V * std::size_t(lobes), glm::vec3(0.0f, 0.0f, 1.0f));
    out.coefficients.assign(V * std::size_t(lobes * order) * 3, 0.0f);
    std::vector<glm::dvec3> candidates;
    fibonacciCapDirections(kCandidates, -1.0, 0.0, candidates);
    std::vector<double> candidateBasis(std::size_t(kCandidates * n));
    for (int i = 0; i < kCandidates; ++i)
        sh::evalBasis(order, candidates[std::size_t(i)], std::span<double>(candidateBasis.data() + std::size_t(i * n), std::size_t(n)));
    std::vector<double> errors(V, -1.0);

    // Vertices are independent (each fit reads only its own transfer): the result does not
    // depend on how they are split over threads.
    const auto fitRange = [&](std::size_t begin, std::size_t end) {
        std::vector<double> lum(std::size_t(n), 0.0), residual(std::size_t(n), 0.0), y(std::size_t(n), 0.0);
        std::vector<std::vector<double>> basis(std::size_t(lobes), std::vector<double>(std::size_t(n), 0.0));
        std::vector<glm::dvec3> axes(std::size_t(lobes), glm::dvec3(0.0));
        for (std::size_t v = begin; v < end; ++v) {
            const glm::dvec3 normal(f.normals[v]);
            if (glm::length(normal) == 0.0) continue; // no transfer
            const float* t = f.of(v);
            double norm2 = 0.0;
            for (int k = 0; k < n; ++k) {
                lum[std::size_t(k)] = kLuma[0] * double(t[3 * k]) + kLuma[1] * double(t[3 * k + 1]) + kLuma[2] * double(t[3 * k + 2]);
                norm2 += lum[std::size_t(k)] * lum[std::size_t(k)];
            }
            residual = lum;
            double g[kMaxLobes];
            for (int j = 0; j < lobes; ++j) {
                // The best candidate for the residual, then a local search about it.
                int best = 0;
                double bestEnergy = -1.0;
                for (int i = 0; i < kCandidates; ++i) {
                    const double e = capturedEnergy(residual.data(), candidateBasis.data() + std::size_t(i * n), order);
                    if (e > bestEnergy) bestEnergy = e, best = i;
                }
                glm::dvec3 s = candidates[std::size_t(best)];
                double step = kFirstStep;
                for (int round = 0; round < kRefineRounds && step > kLastStep; ++round) {
                    const Frame frame = Frame::fromZ(s);
                    bool moved = false;
                    for (const glm::dvec2 d : {glm::dvec2(1, 0), glm::dvec2(-1, 0), glm::dvec2(0, 1), glm::dvec2(0, -1)}) {
                        const glm::dvec3 trial = glm::normalize(s + step * (d.x * frame.x + d.y * frame.y));
                        sh::evalBasis(order, trial, y);
                        const double e = capturedEnergy(residual.data(), y.data(), order);
                        if (e > bestEnergy) bestEnergy = e, s = trial, moved = true;
                    }
                    if (!moved) step *= 0.5; // stay at this step while it improves
                }
                // s and −s hold the same lobe (odd bands negated): keep the one its band 1 points along.
                sh::evalBasis(order, s, y);
                if (order > 1) {
                    double band1 = 0.0;
                    for (int m = -1; m <= 1; ++m) band1 += residual[std::size_t(2 + m)] * y[std::size_t(2 + m)];
                    if (band1 < 0.0) s = -s;
                }
                axes[std::size_t(j)] = s;
                sh::evalBasis(order, s, basis[std::size_t(j)]);
                // Every lobe so far together, then what they leave.
                residual = lum;
                for (int l = 0; l < order; ++l) {
                    solveBand(l, j + 1, basis, lum.data(), g);
                    for (int i = 0; i <= j; ++i)
                        for (int m = -l; m <= l; ++m)
                            residual[std::size_t(l * (l + 1) + m)] -= g[i] * zonalScale(l) * basis[std::size_t(i)][std::size_t(l * (l + 1) + m)];
                }
            }
            double res2 = 0.0;
            for (const double r : residual) res2 += r * r;
            errors[v] = norm2 > 0.0 ? std::sqrt(res2 / norm2) : 0.0;
            // Coefficients per channel for the final axes; axes stored in the rest frame.
            const Frame rest = Frame::fromZ(glm::normalize(normal));
            for (int j = 0; j < lobes; ++j) out.axes[v * std::size_t(lobes) + std::size_t(j)] = glm::vec3(rest.toLocal(axes[std::size_t(j)]));
            std::vector<double> channel(std::size_t(n), 0.0);
            for (int c = 0; c < 3; ++c) {
                for (int k = 0; k < n; ++k) channel[std::size_t(k)] = double(t[3 * k + c]);
                for (int l = 0; l < order; ++l) {
                    solveBand(l, lobes, basis, channel.data(), g);
                    for (int j = 0; j < lobes; ++j)
                        out.coefficients[((v * std::size_t(lobes) + std::size_t(j)) * std::size_t(order) + std::size_t(l)) * 3 + std::size_t(c)] = float(g[j]);
                }
            }
        }
    };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, V, 256), [&](const tbb::blocked_range<std::size_t>& r) { fitRange(r.begin(), r.end()); });

    if (report) {
        std::vector<double> e;
        for (const double x : errors)
            if (x >= 0.0) e.push_back(x);
        *report = {};
        if (!e.empty()) {
            for (const double x : e) report->meanError += x / double(e.size());
            std::sort(e.begin(), e.end());
            report->p95Error = e[std::min(e.size() - 1, std::size_t(0.95 * double(e.size())))];
            report->maxError = e.back();
        }
        report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
}


} // namespace nimbus::prt
