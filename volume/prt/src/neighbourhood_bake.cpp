// Neighbourhood transfer, precomputed (nimbus/prt/neighbourhood_bake.h).
#include <nimbus/prt/neighbourhood_bake.h>

#include <nimbus/prt/transfer.h>

#include "ray_origin.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/scene/ray_tracer.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/projection.h>

#include <glm/geometric.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace nimbus::prt {

namespace {

// The ground coupling G of every vertex (nimbus/prt/neighbourhood.h): each vertex's hemisphere
// (the transfer's pattern, turned per vertex), the rays that go down and reach the plane
// without meeting the object, N where they land.
std::vector<float> groundCoupling(const TransferField& f, const NeighbourhoodTransfer& nb, const scene::RayTracer& tracer,
                                  const std::vector<glm::dvec3>& hemisphere, std::uint64_t seed) {
    const std::size_t n = std::size_t(f.coefficientCount()), vertices = f.vertexCount();
    const double solidAngle = 2.0 * kPi / double(hemisphere.size());
    const std::vector<glm::dvec3> centroids = vertexCentroids(f.positions, f.triangles);
    std::vector<float> ground(vertices * n * 3, 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertices, 64), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<glm::vec3> at(n);
        std::vector<double> acc(n * 3);
        for (std::size_t v = range.begin(); v != range.end(); ++v) {
            const glm::dvec3 normal(f.normals[v]);
            if (glm::length(normal) == 0.0) continue;
            const glm::dmat3 toWorld = vertexDirections(normal, seed, v);
            const glm::dvec3 p = rayOrigin(glm::dvec3(f.positions[v]), centroids[v], normal);
            std::fill(acc.begin(), acc.end(), 0.0);
            for (const glm::dvec3& d : hemisphere) {
                const glm::dvec3 dir = glm::normalize(toWorld * d);
                if (!(dir.y < 0.0)) continue; // up or level: not towards the ground
                const double t = std::max(0.0, (double(nb.planeY) - p.y) / dir.y);
                if (t > 0.0) {
                    scene::Ray ray;
                    ray.origin = glm::vec3(tracer.offsetFrom(p, normal, dir));
                    ray.direction = glm::vec3(dir);
                    ray.tfar = float(t);
                    if (tracer.occluded(ray)) continue; // the object is in the way
                }
                if (!neighbourhoodTransferAt(nb, glm::vec3(p + t * dir), at)) continue; // beyond the square: no change
                const double w = solidAngle * d.z;
                for (std::size_t k = 0; k < n; ++k)
                    for (int c = 0; c < 3; ++c) acc[3 * k + std::size_t(c)] += w * double(at[k][c]);
            }
            const glm::dvec3 rho(f.albedo[v]);
            for (std::size_t k = 0; k < n; ++k)
                for (int c = 0; c < 3; ++c) ground[(v * n + k) * 3 + std::size_t(c)] = float(rho[c] / kPi * acc[3 * k + std::size_t(c)]);
        }
    });
    return ground;
}

} // namespace

NeighbourhoodTransfer computeNeighbourhood(const TransferField& f, const NeighbourhoodOptions& o) {
    if (o.resolution < 2 || o.resolution > 1024) throw InvalidArgument("computeNeighbourhood: resolution: expected 2 to 1024, got " + std::to_string(o.resolution));
    if (o.directions < 16 || o.directions > (1 << 20)) throw InvalidArgument("computeNeighbourhood: directions: expected 16 to 1048576, got " + std::to_string(o.directions));
    if (!(o.size >= 0.0) || !std::isfinite(o.size)) throw InvalidArgument("computeNeighbourhood: size: expected a finite number >= 0");
    if (!(o.planeOffset >= 0.0) || !std::isfinite(o.planeOffset)) throw InvalidArgument("computeNeighbourhood: plane offset: expected a finite number >= 0");
    if (f.triangles.empty()) throw InvalidArgument("computeNeighbourhood: the object has no triangles (a version 1 .nprt file?)");
    const int n = f.coefficientCount();
    const VertexBounds box = vertexBounds(f.positions);
    const glm::dvec3 lo(box.lo), hi(box.hi);
    NeighbourhoodTransfer out;
    out.order = f.order;
    out.resolution = o.resolution;
    out.planeY = float(lo.y - o.planeOffset);
    out.centreX = float(0.5 * (lo.x + hi.x));
    out.centreZ = float(0.5 * (lo.z + hi.z));
    out.size = float(o.size > 0.0 ? o.size : 4.0 * std::max(hi.x - lo.x, hi.z - lo.z));
    if (!(out.size > 0.0f)) throw InvalidArgument("computeNeighbourhood: size: the object has no horizontal extent; give one");

    // The object alone, in its frame: the field's own triangles, so hits index them directly.
    const scene::Scene sc = objectScene(f);
    const scene::RayTracer tracer(sc);

    std::vector<glm::dvec3> hemisphere; // about +Z, turned to +Y below
    fibonacciCapDirections(o.directions, 0.0, 0.0, hemisphere);
    const double solidAngle = 2.0 * kPi / double(o.directions);
    // Note [Bounce from above]: the light the object bounces onto the plane is its response to
    // the lighting from above the plane only, L_up = M L with M_jk = ∫_{ω·y > 0} Y_j Y_k dω (the
    // lighting times the upper hemisphere, projected): below the plane is the ground the object
    // stands on, which near it lies in its shadow, so its light does not reach the object's
    // underside that the receiver sees. With the whole lighting, the bunny's belly sent the
    // sunlit ground's light back under it: 4.7 times the path tracer's radiance there.
    const TransferField* source = &f;
    TransferField masked;
    if (o.upperLightOnly) {
        const int nodes = 2 * f.order + 2; // exact for the products of two bands < order in y, φ
        std::vector<double> gx, gw;
        sh::gaussLegendre(nodes, gx, gw);
        std::vector<double> M(std::size_t(n * n), 0.0), y(std::size_t(n), 0.0);
        for (int a = 0; a < nodes; ++a) {
            const double cy = 0.5 * (gx[std::size_t(a)] + 1.0), sy = std::sqrt(std::max(0.0, 1.0 - cy * cy));
            for (int b = 0; b < 2 * nodes; ++b) {
                const double phi = 2.0 * kPi * (double(b) + 0.5) / double(2 * nodes);
                const double w = 0.5 * gw[std::size_t(a)] * 2.0 * kPi / double(2 * nodes);
                sh::evalBasis(f.order, glm::dvec3(sy * std::cos(phi), cy, sy * std::sin(phi)), y);
                for (int j = 0; j < n; ++j)
                    for (int k = 0; k < n; ++k) M[std::size_t(j * n + k)] += w * y[std::size_t(j)] * y[std::size_t(k)];
            }
        }
        masked = f;
        for (std::size_t v = 0; v < f.vertexCount(); ++v) {
            const float* t = f.of(v);
            float* out2 = masked.transfer.data() + v * std::size_t(n) * 3;
            for (int k = 0; k < n; ++k)
                for (int c = 0; c < 3; ++c) {
                    double sum = 0.0;
                    for (int j = 0; j < n; ++j) sum += double(t[3 * j + c]) * M[std::size_t(j * n + k)];
                    out2[3 * k + c] = float(sum);
                }
        }
        source = &masked;
    }
    const std::size_t res = std::size_t(o.resolution), points = res * res;
    out.transfer.assign(points * std::size_t(n) * 3, 0.0f);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points, 16), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> y(std::size_t(n), 0.0), acc(std::size_t(n) * 3, 0.0);
        for (std::size_t p = range.begin(); p != range.end(); ++p) {
            const std::size_t i = p % res, j = p / res;
            const double side = double(out.size);
            const glm::dvec3 x(double(out.centreX) + ((double(i) + 0.5) / double(res) - 0.5) * side, double(out.planeY),
                               double(out.centreZ) + ((double(j) + 0.5) / double(res) - 0.5) * side);
            const double turn = 2.0 * kPi * SplitMix64(streamSeed(o.seed, p)).uniform();
            const double ct = std::cos(turn), st = std::sin(turn);
            std::fill(acc.begin(), acc.end(), 0.0);
            for (const glm::dvec3& d : hemisphere) {
                // +Z of the Fibonacci cap is the plane's normal +Y; turned per point about it.
                const glm::dvec3 dir(ct * d.x - st * d.y, d.z, st * d.x + ct * d.y);
                scene::Ray ray;
                ray.origin = glm::vec3(x);
                ray.direction = glm::vec3(dir);
                scene::HitRecord rec;
                tracer.intersect(std::span<const scene::Ray>(&ray, 1), std::span<scene::HitRecord>(&rec, 1));
                if (!rec.hit()) continue;                  // V = 1: no change
                const double w = solidAngle * d.z / kPi;  // cos θ dω / π
                sh::evalBasis(f.order, dir, y);
                for (int k = 0; k < n; ++k)
                    for (int c = 0; c < 3; ++c) acc[std::size_t(k) * 3 + std::size_t(c)] -= w * y[std::size_t(k)]; // the light it blocks
                const bool front = glm::dot(glm::dvec3(rec.ng), dir) < 0.0;
                if (!front) continue; // a back face sends nothing
                const glm::uvec3 tri = f.triangles[rec.primitive];
                const double b[3] = {1.0 - double(rec.u) - double(rec.v), double(rec.u), double(rec.v)};
                for (int corner = 0; corner < 3; ++corner) {
                    const float* t = source->of(tri[corner]);
                    for (int k = 0; k < 3 * n; ++k) acc[std::size_t(k)] += w * b[corner] * double(t[k]); // what it sends instead
                }
            }
            for (int k = 0; k < 3 * n; ++k) out.transfer[p * std::size_t(n) * 3 + std::size_t(k)] = float(acc[std::size_t(k)]);
        }
    });
    if (o.groundCoupling) out.ground = groundCoupling(f, out, tracer, hemisphere, o.seed);
    return out;
}

} // namespace nimbus::prt
