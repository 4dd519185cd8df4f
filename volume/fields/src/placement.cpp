#include <nimbus/fields/placement.h>

#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include <cmath>
#include <numbers>
#include <vector>

namespace nimbus::fields {

glm::dvec3 Placement::toObject(const glm::dvec3& p) const { return glm::transpose(rotation) * (p - translation) / scale; }

scene::Mesh placeMesh(const scene::Mesh& m, const Placement& pl) {
    scene::Mesh out = m;
    for (glm::vec3& p : out.positions) p = glm::vec3(pl.toWorld(glm::dvec3(p)));
    for (glm::vec3& n : out.normals) n = glm::vec3(pl.rotation * glm::dvec3(n));
    return out;
}

double rayTracedOcclusion(const scene::RayTracer& tracer, const glm::dvec3& p, const glm::dvec3& n, int samples, std::uint64_t seed) {
    const int side = std::max(1, int(std::lround(std::sqrt(double(samples)))));
    const Frame frame = Frame::fromZ(n);
    SplitMix64 rng(seed);
    std::vector<glm::vec3> dirs;
    dirs.reserve(std::size_t(side) * std::size_t(side));
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j) { // cosine-weighted: a uniform disc lifted to the hemisphere
            const double u = (i + rng.uniform()) / side, v = (j + rng.uniform()) / side;
            dirs.emplace_back(cosineHemisphereDirection(frame, u, v));
        }
    const glm::dvec3 origin = p + tracer.epsilon() * n;
    std::vector<scene::HitRecord> hits(dirs.size());
    tracer.intersectFrom(glm::vec3(origin), dirs, hits);
    std::size_t blocked = 0;
    for (const scene::HitRecord& h : hits) blocked += h.hit() ? 1 : 0;
    return double(blocked) / double(dirs.size());
}

} // namespace nimbus::fields
