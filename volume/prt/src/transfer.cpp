#include <nimbus/prt/transfer.h>

#include "ray_origin.h"

#include <nimbus/core/constants.h>
#include <nimbus/core/error.h>
#include <nimbus/core/format.h>
#include <nimbus/core/frame.h>
#include <nimbus/core/random.h>
#include <nimbus/core/sampling.h>
#include <nimbus/sh/basis.h>
#include <nimbus/sh/rotation.h>

#include <glm/geometric.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <span>
#include <string>

namespace nimbus::prt {

namespace {

void validate(const TransferOptions& o) {
    if (o.order < 1 || o.order > kMaxTransferOrder)
        throw InvalidArgument("TransferOptions::order: expected 1 to " + std::to_string(kMaxTransferOrder) + ", got " + std::to_string(o.order));
    if (o.directions < 16 || o.directions > (1 << 20))
        throw InvalidArgument("TransferOptions::directions: expected 16 to 1048576, got " + std::to_string(o.directions));
    if (o.maxBounces < 0 || o.maxBounces > 100000)
        throw InvalidArgument("TransferOptions::maxBounces: expected 0 to 100000, got " + std::to_string(o.maxBounces));
    if (!(o.tolerance >= 0.0) || !std::isfinite(o.tolerance))
        throw InvalidArgument("TransferOptions::tolerance: expected a finite number >= 0, got " + formatNumber(o.tolerance));
}

// What a vertex's rays that land on the object's own front faces bring back: for each
// vertex they reach (a hit's triangle corners, by barycentric weight), the summed weight
// 2 cos θ / N · barycentric of every such hit; sorted by vertex, each vertex once.
struct Reach {
    std::uint32_t vertex;
    float weight;
};

// A ray's hit before merging: a vertex of the triangle it landed on, and its share of the
// ray's weight.
struct CornerShare {
    std::uint32_t vertex;
    double weight;
};

// Sums the shares by vertex, in the order of the vertices (deterministic).
std::vector<Reach> mergeShares(std::vector<CornerShare>& shares) {
    std::stable_sort(shares.begin(), shares.end(), [](const CornerShare& a, const CornerShare& b) { return a.vertex < b.vertex; });
    std::vector<Reach> merged;
    for (std::size_t i = 0; i < shares.size();) {
        double w = 0.0;
        std::size_t j = i;
        for (; j < shares.size() && shares[j].vertex == shares[i].vertex; ++j) w += shares[j].weight;
        if (w > 0.0) merged.push_back({shares[i].vertex, float(w)});
        i = j;
    }
    return merged;
}

// Note [Local accumulation]
// A vertex's directions are the same Fibonacci hemisphere about +Z for every vertex, carried
// to the vertex by one rotation Q (its normal's frame, turned about the normal). Since
// Y_k(Q d) = Σ_j D(Q)_kj Y_j(d) (D the SH rotation of nimbus/sh/rotation.h), the sum
//     t_k = Σ_{i visible} w_i Y_k(Q d_i) = Σ_j D(Q)_kj Σ_{i visible} w_i Y_j(d_i)
// needs the basis only at the fixed local directions, evaluated once (w_i = 2π/N · cos θ_i,
// folded in), and one rotation per vertex (ZyzRotator: O(n³), no basis evaluation) instead
// of the basis at every direction of every vertex. The unshadowed sum is the same for every
// vertex; the shadowed one keeps the visible directions' rows. The rows are a table of 8 n² N
// bytes up to 64 MiB (past it, e.g. order 8 with 2¹⁸ directions, each row is evaluated where
// it is needed, the same values). Measured (bench_prt_bake,
// docs/prt.md "Speed"): the unshadowed order-6 bunny went from 2.09 s to 11 ms on 2 cores,
// and the shadowed one from 0.76× to 1.07× the speed of raw Embree on its rays.

} // namespace

TransferField computeTransfer(const scene::RayTracer& object, const TransferOptions& o) {
    validate(o);
    const auto start = std::chrono::steady_clock::now();
    const scene::Scene& sc = object.scene();
    TransferField out;
    out.order = o.order;
    out.kind = o.kind;
    const int n = o.order * o.order;

    // Every mesh's vertices and triangles, in one numbering; each vertex's normal (the mesh's
    // or its triangles' area-weighted) and albedo (its triangles' area-weighted mean, each
    // triangle's material's albedo, times its texture at the vertex where it has one).
    std::vector<glm::uvec3>& triangles = out.triangles;
    std::vector<glm::dvec3> normalSum, albedoSum, centroidSum;
    std::vector<double> areaSum;
    std::vector<glm::vec3> given;
    std::vector<std::uint32_t> firstTriangle; // per mesh, its first triangle's global index
    for (const scene::Mesh& m : sc.meshes) {
        const std::uint32_t base = std::uint32_t(out.positions.size());
        firstTriangle.push_back(std::uint32_t(triangles.size()));
        out.positions.insert(out.positions.end(), m.positions.begin(), m.positions.end());
        if (m.normals.size() == m.positions.size())
            given.insert(given.end(), m.normals.begin(), m.normals.end());
        else
            given.resize(out.positions.size(), glm::vec3(0.0f));
        normalSum.resize(out.positions.size(), glm::dvec3(0.0));
        albedoSum.resize(out.positions.size(), glm::dvec3(0.0));
        centroidSum.resize(out.positions.size(), glm::dvec3(0.0));
        areaSum.resize(out.positions.size(), 0.0);
        for (std::size_t t = 0; t < m.triangles.size(); ++t) {
            const glm::uvec3 tri = m.triangles[t] + base;
            triangles.push_back(tri);
            const glm::dvec3 a(out.positions[tri.x]), b(out.positions[tri.y]), c(out.positions[tri.z]);
            const glm::dvec3 cr = glm::cross(b - a, c - a); // |cr| = twice the area
            const double area = 0.5 * glm::length(cr);
            const scene::Material* material = m.materials.empty() ? nullptr : &sc.materials.at(m.materials[t]);
            const bool textured = material && material->albedoTexture && m.uvs.size() == m.positions.size();
            for (int k = 0; k < 3; ++k) {
                // A textured material's albedo at this corner's texture coordinates.
                const glm::dvec3 albedo = !material ? glm::dvec3(0.0) : textured ? material->albedoAt(glm::dvec2(m.uvs[m.triangles[t][k]])) : material->albedo;
                normalSum[tri[k]] += cr;
                albedoSum[tri[k]] += area * albedo;
                centroidSum[tri[k]] += area * (a + b + c) / 3.0;
                areaSum[tri[k]] += area;
            }
        }
    }
    if (triangles.empty()) throw InvalidArgument("computeTransfer: the object has no triangle");
    const std::size_t vertices = out.positions.size();
    out.normals.resize(vertices);
    out.albedo.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) {
        const glm::dvec3 g(given[v]);
        const glm::dvec3 s = glm::length(g) > 0.0 ? g : normalSum[v];
        const double len = glm::length(s);
        out.normals[v] = areaSum[v] > 0.0 && len > 0.0 && std::isfinite(len) ? glm::vec3(s / len) : glm::vec3(0.0f);
        out.albedo[v] = areaSum[v] > 0.0 ? glm::vec3(albedoSum[v] / areaSum[v]) : glm::vec3(0.0f);
    }

    // The hemisphere's directions about +Z and, once for every vertex, their weighted basis
    // values there (Note [Local accumulation]).
    std::vector<glm::dvec3> local;
    fibonacciCapDirections(o.directions, 0.0, 0.0, local);
    const double solidAngle = 2.0 * kPi / double(o.directions);
    const std::size_t coefficients = std::size_t(n);
    // Direction i's row w_i Y(d_i), into `scratch`; the table holds every row when it fits in
    // kBasisTableBytes (295 KB at order 6 with 1,024 directions), else each is evaluated where
    // it is needed: the same values either way.
    constexpr std::size_t kBasisTableBytes = std::size_t(64) << 20;
    const auto evalRow = [&](std::size_t i, double* row) {
        const std::span<double> y(row, coefficients);
        sh::evalBasis(o.order, local[i], y);
        for (double& c : y) c *= solidAngle * local[i].z;
    };
    const bool tabled = local.size() * coefficients * sizeof(double) <= kBasisTableBytes;
    std::vector<double> weightedBasis(tabled ? local.size() * coefficients : 0), unshadowedLocal(coefficients, 0.0), row(coefficients);
    for (std::size_t i = 0; i < local.size(); ++i) {
        double* y = tabled ? weightedBasis.data() + i * coefficients : row.data();
        evalRow(i, y);
        for (std::size_t k = 0; k < coefficients; ++k) unshadowedLocal[k] += y[k];
    }
    const sh::ZyzRotator rotator(o.order);
    out.transfer.assign(vertices * coefficients * 3, 0.0f);
    const bool shadowed = o.kind != TransferKind::Unshadowed, bounces = o.kind == TransferKind::Interreflected && o.maxBounces > 0;
    std::vector<std::vector<Reach>> reach(bounces ? vertices : 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertices, 64), [&](const tbb::blocked_range<std::size_t>& range) {
        std::vector<double> tLocal(coefficients), t(coefficients), scratch(tabled ? 0 : coefficients);
        std::vector<CornerShare> shares;
        for (std::size_t v = range.begin(); v != range.end(); ++v) {
            const glm::dvec3 nv(out.normals[v]);
            if (glm::length(nv) == 0.0) continue; // no triangle: no transfer
            const glm::dmat3 toWorld = vertexDirections(nv, o.seed, v); // local direction d goes to toWorld · d
            if (!shadowed) {
                std::copy(unshadowedLocal.begin(), unshadowedLocal.end(), tLocal.begin());
            } else {
                std::fill(tLocal.begin(), tLocal.end(), 0.0);
                const glm::dvec3 p = rayOrigin(glm::dvec3(out.positions[v]), centroidSum[v] / areaSum[v], nv);
                shares.clear();
                for (std::size_t i = 0; i < local.size(); ++i) {
                    const glm::dvec3 dir = glm::normalize(toWorld * local[i]);
                    scene::Ray ray;
                    ray.origin = glm::vec3(object.offsetFrom(p, nv, dir));
                    ray.direction = glm::vec3(dir);
                    if (bounces) {
                        scene::HitRecord rec; // Embree's barycentric u, v with the hit
                        object.intersect(std::span<const scene::Ray>(&ray, 1), std::span<scene::HitRecord>(&rec, 1));
                        if (rec.hit()) {
                            const scene::Hit h = object.resolve(ray, rec);
                            if (h.kind == scene::HitKind::Surface && h.frontFace) {
                                const glm::uvec3 tri = triangles[firstTriangle[h.mesh] + h.triangle];
                                const double w = solidAngle * local[i].z / kPi, bu = double(rec.u), bv = double(rec.v);
                                shares.push_back({tri.x, w * (1.0 - bu - bv)});
                                shares.push_back({tri.y, w * bu});
                                shares.push_back({tri.z, w * bv});
                            }
                            continue;
                        }
                    } else if (object.occluded(ray)) {
                        continue;
                    }
                    const double* y = tabled ? weightedBasis.data() + i * coefficients : (evalRow(i, scratch.data()), scratch.data());
                    for (std::size_t k = 0; k < coefficients; ++k) tLocal[k] += y[k];
                }
                if (bounces) reach[v] = mergeShares(shares);
            }
            rotator.apply(toWorld, tLocal, t);
            const glm::dvec3 rho(out.albedo[v]);
            for (std::size_t k = 0; k < coefficients; ++k)
                for (int c = 0; c < 3; ++c) out.transfer[(v * coefficients + k) * 3 + std::size_t(c)] = float(rho[c] / kPi * t[k]);
        }
    });

    // Interreflection: T_b = T_0 + ρ Σ_reached w T_{b−1}(vertex), Jacobi style (every vertex
    // from the previous bounce), until the largest change is below the tolerance of the
    // largest L0. A hit's transfer is the barycentric blend of its triangle's vertices', so the
    // hits fold into one weight per vertex reached (Reach), summed once.
    if (bounces) {
        const std::vector<float> direct = out.transfer;
        std::vector<float> previous = out.transfer, next(out.transfer.size());
        float largestL0 = 0.0f;
        for (std::size_t v = 0; v < vertices; ++v)
            for (int c = 0; c < 3; ++c) largestL0 = std::max(largestL0, std::abs(direct[v * std::size_t(n) * 3 + std::size_t(c)]));
        out.converged = false;
        for (int b = 1; b <= o.maxBounces; ++b) {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertices, 256), [&](const tbb::blocked_range<std::size_t>& range) {
                std::vector<double> sum(std::size_t(n) * 3);
                for (std::size_t v = range.begin(); v != range.end(); ++v) {
                    std::fill(sum.begin(), sum.end(), 0.0);
                    for (const Reach& r : reach[v]) {
                        const double w = double(r.weight);
                        const float* src = previous.data() + std::size_t(r.vertex) * std::size_t(n) * 3;
                        for (std::size_t j = 0; j < sum.size(); ++j) sum[j] += w * double(src[j]);
                    }
                    const glm::dvec3 rho(out.albedo[v]);
                    for (std::size_t j = 0; j < sum.size(); ++j) {
                        const std::size_t at = v * std::size_t(n) * 3 + j;
                        next[at] = float(double(direct[at]) + rho[int(j % 3)] * sum[j]);
                    }
                }
            });
            double change = 0.0;
            for (std::size_t j = 0; j < next.size(); ++j) change = std::max(change, double(std::abs(next[j] - previous[j])));
            previous.swap(next);
            out.bounces = b;
            out.lastChange = largestL0 > 0.0f ? change / double(largestL0) : 0.0;
            if (out.lastChange <= o.tolerance) {
                out.converged = true;
                break;
            }
        }
        out.transfer = std::move(previous);
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return out;
}

scene::Scene objectScene(const TransferField& field) {
    scene::Scene sc;
    sc.materials.push_back(scene::Material{"object", glm::dvec3(0.5), glm::dvec3(0.0), nullptr, ""});
    scene::Mesh mesh;
    mesh.name = "object";
    mesh.positions = field.positions;
    mesh.triangles = field.triangles;
    mesh.materials.assign(mesh.triangles.size(), 0);
    sc.meshes.push_back(std::move(mesh));
    return sc;
}

} // namespace nimbus::prt
