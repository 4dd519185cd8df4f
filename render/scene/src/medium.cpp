#include <nimbus/scene/medium.h>

#include <nimbus/core/error.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace nimbus::scene {

namespace {

// The ray's parameter interval inside a box (slabs), clipped to [0, tMax]; empty when t0 ≥ t1.
std::pair<double, double> clipToBox(const Medium& m, const glm::dvec3& o, const glm::dvec3& d, double tMax) {
    double t0 = 0.0, t1 = tMax;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < m.lo[a] || o[a] > m.hi[a]) return {1.0, 0.0};
            continue;
        }
        double ta = (m.lo[a] - o[a]) / d[a], tb = (m.hi[a] - o[a]) / d[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta);
        t1 = std::min(t1, tb);
    }
    return {t0, t1};
}

} // namespace

double MediumGrid::sigmaAt(const glm::dvec3& p) const {
    const glm::dvec3 u = (p - lo) / voxelSize;
    glm::ivec3 c;
    for (int a = 0; a < 3; ++a) {
        if (!(u[a] >= 0.0 && u[a] <= double(dims[a]))) return 0.0; // outside (or NaN), before any conversion to int
        c[a] = std::min(int(u[a]), dims[a] - 1);                    // a point on the far faces is in the last voxel
    }
    return double(sigma[index(c)]);
}

namespace {

// From t on, medium `medium` has extinction `sigma` along the ray.
struct Event {
    double t;
    std::size_t medium;
    double sigma;
};

// A grid medium's voxels along the ray's stretch [t0, t1] inside its box, by a 3D DDA: an event
// where the extinction changes (runs of equal voxels, empty space too, are one piece).
void gridEvents(const MediumGrid& g, std::size_t medium, const glm::dvec3& o, const glm::dvec3& d, double t0, double t1, std::vector<Event>& out) {
    const double h = g.voxelSize;
    glm::ivec3 v, step;
    glm::dvec3 next, delta;
    for (int a = 0; a < 3; ++a) {
        // The voxel the ray is in just after t0: on a face, the one it is heading into.
        const double u = (o[a] + t0 * d[a] - g.lo[a]) / h;
        const double f = std::floor(u);
        v[a] = std::clamp(int(f) - (d[a] < 0.0 && u == f ? 1 : 0), 0, g.dims[a] - 1);
        if (d[a] > 0.0) {
            step[a] = 1;
            next[a] = (g.lo[a] + double(v[a] + 1) * h - o[a]) / d[a];
            delta[a] = h / d[a];
        } else if (d[a] < 0.0) {
            step[a] = -1;
            next[a] = (g.lo[a] + double(v[a]) * h - o[a]) / d[a];
            delta[a] = -h / d[a];
        } else {
            step[a] = 0;
            next[a] = std::numeric_limits<double>::infinity();
            delta[a] = std::numeric_limits<double>::infinity();
        }
    }
    double t = t0, last = -1.0;
    while (t < t1) {
        const double s = double(g.sigma[g.index(v)]);
        if (s != last) {
            out.push_back({t, medium, s});
            last = s;
        }
        const int a = next.x <= next.y && next.x <= next.z ? 0 : next.y <= next.z ? 1 : 2;
        t = std::max(t, next[a]);
        v[a] += step[a];
        next[a] += delta[a];
        if (v[a] < 0 || v[a] >= g.dims[a]) break;
    }
    out.push_back({t1, medium, 0.0});
}

} // namespace

MediumRay::MediumRay(std::span<const Medium> media, const glm::dvec3& o, const glm::dvec3& d, double tMax) {
    if (media.size() > kMaxMedia) throw InvalidArgument("scene::MediumRay: expected at most " + std::to_string(kMaxMedia) + " media");
    std::vector<Event> events;
    for (std::size_t i = 0; i < media.size(); ++i) {
        const Medium& m = media[i];
        if (!(m.density > 0.0)) continue;
        // In the medium's frame the ray is o' + t d' with the same t (d' is not a unit vector
        // unless the map is rigid), so the slabs and the DDA give world distances.
        const glm::dvec3 oL = m.toLocal(o), dL = m.placed ? glm::dvec3(m.worldToLocal * glm::dvec4(d, 0.0)) : d;
        const auto [t0, t1] = clipToBox(m, oL, dL, tMax);
        if (!(t0 < t1)) continue;
        if (m.grid) {
            gridEvents(*m.grid, i, oL, dL, t0, t1, events);
        } else {
            events.push_back({t0, i, m.density});
            events.push_back({t1, i, 0.0});
        }
    }
    if (events.empty()) return;
    // Each medium's own events are in order; among media, by distance.
    std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
    double current[kMaxMedia] = {};
    std::uint64_t active = 0;
    for (std::size_t i = 0; i < events.size();) {
        const double t = events[i].t;
        const double tau = mBreaks.empty() ? 0.0 : mBreaks.back().tau + mBreaks.back().sigma * (t - mBreaks.back().t);
        for (; i < events.size() && events[i].t == t; ++i) {
            const std::uint64_t bit = std::uint64_t(1) << events[i].medium;
            current[events[i].medium] = events[i].sigma;
            active = events[i].sigma > 0.0 ? active | bit : active & ~bit;
        }
        // The sum over the active set, not a running sum: no rounding residue once a box is left.
        double sigma = 0.0;
        for (std::size_t m = 0; m < media.size(); ++m)
            if (active >> m & 1u) sigma += current[m];
        if (!mBreaks.empty() && mBreaks.back().sigma == sigma && mBreaks.back().media == active) continue; // no change
        mBreaks.push_back({t, sigma, tau, active});
    }
    mTotal = mBreaks.back().tau; // the last break closes every medium: σ = 0 after it
}

double MediumRay::opticalDepth(double t) const {
    if (mBreaks.empty() || !(t > mBreaks.front().t)) return 0.0;
    // The last break at or before t.
    auto it = std::upper_bound(mBreaks.begin(), mBreaks.end(), t, [](double x, const Break& b) { return x < b.t; });
    const Break& b = *(it - 1);
    return b.tau + b.sigma * (t - b.t);
}

MediumRay::Collision MediumRay::distanceAt(double tau) const {
    if (mBreaks.empty() || !(tau <= mTotal)) return {};
    // The first piece that reaches tau: the one before the first break whose optical depth is
    // at least tau (the front break's is 0, so tau ≤ 0 is met where the media start).
    auto it = std::lower_bound(mBreaks.begin(), mBreaks.end(), tau, [](const Break& b, double x) { return b.tau < x; });
    if (it == mBreaks.begin()) return {mBreaks.front().t, mBreaks.front().media};
    const Break& b = *(it - 1);
    return {b.t + (tau - b.tau) / b.sigma, b.media};
}

double extinctionAt(std::span<const Medium> media, const glm::dvec3& p) {
    double s = 0.0;
    for (const Medium& m : media) s += m.extinctionAt(p);
    return s;
}

} // namespace nimbus::scene
