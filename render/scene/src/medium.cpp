#include <nimbus/scene/medium.h>

#include <nimbus/core/error.h>

#include <glm/geometric.hpp>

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

MediumRay::MediumRay(std::span<const Medium> media, const glm::dvec3& o, const glm::dvec3& d, double tMax) {
    if (media.size() > kMaxMedia) throw InvalidArgument("scene::MediumRay: expected at most " + std::to_string(kMaxMedia) + " media");
    // Each box contributes its σ from where the ray enters it to where it leaves.
    struct Event {
        double t;
        std::size_t medium;
        bool enters;
    };
    std::vector<Event> events;
    for (std::size_t i = 0; i < media.size(); ++i) {
        const Medium& m = media[i];
        if (!(m.density > 0.0)) continue;
        const auto [t0, t1] = clipToBox(m, o, d, tMax);
        if (!(t0 < t1)) continue;
        events.push_back({t0, i, true});
        events.push_back({t1, i, false});
    }
    if (events.empty()) return;
    std::sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t < b.t; });
    std::uint64_t active = 0;
    double tau = 0.0;
    for (std::size_t i = 0; i < events.size();) {
        const double t = events[i].t;
        if (!mBreaks.empty()) tau += mBreaks.back().sigma * (t - mBreaks.back().t);
        for (; i < events.size() && events[i].t == t; ++i) {
            const std::uint64_t bit = std::uint64_t(1) << events[i].medium;
            active = events[i].enters ? active | bit : active & ~bit;
        }
        // The sum over the active set, not a running sum: no rounding residue once a box is left.
        double sigma = 0.0;
        for (std::size_t m = 0; m < media.size(); ++m)
            if (active >> m & 1u) sigma += media[m].density;
        mBreaks.push_back({t, sigma, tau, active});
    }
    mTotal = tau;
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
    for (const Medium& m : media)
        if (m.contains(p)) s += m.density;
    return s;
}

glm::dvec3 scatteringAt(std::span<const Medium> media, const glm::dvec3& p) {
    glm::dvec3 s(0.0);
    for (const Medium& m : media)
        if (m.contains(p)) s += m.density * m.albedo;
    return s;
}

double transmittance(std::span<const Medium> media, const glm::dvec3& a, const glm::dvec3& b) {
    const glm::dvec3 d = b - a;
    const double len = glm::length(d);
    if (!(len > 0.0)) return 1.0;
    return std::exp(-MediumRay(media, a, d / len, len).opticalDepth());
}

} // namespace nimbus::scene
