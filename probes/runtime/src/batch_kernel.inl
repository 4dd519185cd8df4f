// The batch kernel's code (Note [Batch kernel] in probe_volume.cpp): included there once per
// instruction set, inside a namespace of its own, so that GCC lowers its vectors for that
// instruction set (Note [Kernel copies]). Not a header: no includes, no include guard.

// Bit l set where lane l of a comparison mask is true (a movemask in portable vector code).
template <int W>
[[gnu::always_inline]] inline unsigned laneBits(const VecI<W>& m) {
    using VI = VecI<W>;
    VI t;
    if constexpr (W == 4) {
        t = m & VI{1, 2, 4, 8};
        t |= __builtin_shufflevector(t, t, 2, 3, 0, 1);
        t |= __builtin_shufflevector(t, t, 1, 0, 3, 2);
    } else if constexpr (W == 8) {
        t = m & VI{1, 2, 4, 8, 16, 32, 64, 128};
        t |= __builtin_shufflevector(t, t, 4, 5, 6, 7, 0, 1, 2, 3);
        t |= __builtin_shufflevector(t, t, 2, 3, 0, 1, 6, 7, 4, 5);
        t |= __builtin_shufflevector(t, t, 1, 0, 3, 2, 5, 4, 7, 6);
    } else {
        static_assert(W == 16);
        t = m & VI{1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768};
        t |= __builtin_shufflevector(t, t, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7);
        t |= __builtin_shufflevector(t, t, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11);
        t |= __builtin_shufflevector(t, t, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13);
        t |= __builtin_shufflevector(t, t, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14);
    }
    return unsigned(t[0]);
}

// lattice::distanceBin of every lane's direction `dir`, branch-free: the same major axis and
// the same comparisons against the thirds of the face (3u in double, as there, so that a
// direction on a third's edge falls in the same bin). A zero or NaN direction gets some bin
// in range (leakFactors does not use it: such a lane's weight is 1).
template <int W>
[[gnu::always_inline]] inline void distanceBins(const VecF<W> dir[3], VecI<W>& out) {
    static_assert(lattice::kDistanceBinsPerEdge == 3, "the thirds of a face");
    NIMBUS_LANE_TYPES(W);
    using VD = typename LaneTypes<W>::VD;
    const V x = dir[0], y = dir[1], z = dir[2];
    const V ax = x < 0.0f ? -x : x, ay = y < 0.0f ? -y : y, az = z < 0.0f ? -z : z;
    const VI xMajor = (ax >= ay) & (ax >= az), yMajor = ~xMajor & (ay >= az); // else z
    const V u = xMajor ? (x >= 0.0f ? z : -z) : yMajor ? x : (z >= 0.0f ? -x : x);
    const V v = yMajor ? (y >= 0.0f ? z : -z) : y;
    const V m = xMajor ? ax : yMajor ? ay : az;
    const VI face = xMajor ? (x >= 0.0f ? VI{} : VI{} + 1) : yMajor ? (y >= 0.0f ? VI{} + 2 : VI{} + 3) : (z >= 0.0f ? VI{} + 4 : VI{} + 5);
    const VD u3 = 3.0 * __builtin_convertvector(u, VD), v3 = 3.0 * __builtin_convertvector(v, VD), md = __builtin_convertvector(m, VD);
    // A true comparison is −1 per lane: the counts are negated sums.
    const VI col = -(__builtin_convertvector(u3 >= -md, VI) + __builtin_convertvector(u3 >= md, VI));
    const VI row = -(__builtin_convertvector(v3 <= md, VI) + __builtin_convertvector(v3 <= -md, VI));
    out = (face * 3 + row) * 3 + col;
}

// The unit normals leakFactors() weighs with: `normal` / |normal| per lane (as leakFactor()
// divides), and which lanes have a normal at all.
template <int W>
struct LeakNormals {
    VecF<W> unit[3];
    VecI<W> has;
};
template <int W>
[[gnu::always_inline]] inline void leakNormals(const VecF<W> normal[3], LeakNormals<W>& out) {
    NIMBUS_LANE_TYPES(W);
    const V n2 = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
    V nlen;
    for (int l = 0; l < kLanes; ++l) nlen[l] = std::sqrt(n2[l]); // (vectorised: square roots without errno)
    out.has = nlen > 0.0f;
    const V safeLen = out.has ? nlen : (V{} + 1.0f);
    for (int a = 0; a < 3; ++a) out.unit[a] = normal[a] / safeLen;
}

// leakFactor() for every lane at once, with its operations per lane but for 1/dist, which
// multiplies: offsets `d` from probe slot `i` to the points, their normals `n`, into `out`, and
// the visibility factor alone into `visible`.
template <int W>
[[gnu::always_inline]] inline void leakFactors(const lattice::ProbeField& f, std::size_t i, const VecF<W> d[3], const LeakNormals<W>& n,
                                               VecF<W>& out, VecF<W>& visible) {
    NIMBUS_LANE_TYPES(W);
    const V d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    V dist;
    for (int l = 0; l < kLanes; ++l) dist[l] = std::sqrt(d2[l]);
    const VI far = dist > kCoincident * float(f.layout.spacing); // not: the probe is at the point (weight 1)
    const V inv = 1.0f / (far ? dist : (V{} + 1.0f));
    const V dir[3] = {d[0] * inv, d[1] * inv, d[2] * inv};
    const V cosine = -dir[0] * n.unit[0] + -dir[1] * n.unit[1] + -dir[2] * n.unit[2];
    const V wrap = 0.5f * (cosine + 1.0f);
    V w = n.has ? wrap * wrap + kWrapBias : (V{} + 1.0f);
    VI bin;
    distanceBins<W>(dir, bin);
    V mean, mean2;
    const float* stats = f.distances.data() + i * lattice::kDistanceBins * 2;
    for (int l = 0; l < kLanes; ++l) {
        mean[l] = stats[std::size_t(bin[l]) * 2];
        mean2[l] = stats[std::size_t(bin[l]) * 2 + 1];
    }
    const double spacing = f.layout.spacing;
    const V floorVar = V{} + kVarianceFloor * float(spacing * spacing);
    V var = mean2 - mean * mean;
    var = var < floorVar ? floorVar : var; // std::max(var, floor)
    const V gap = dist - mean;
    const V cheb = var / (var + gap * gap);
    static_assert(lattice::kLeakChebyshevPower == 3, "the power as lattice::leakChebyshevPower multiplies it out");
    V power = cheb * cheb * cheb;
    power = power < kChebyshevFloor ? (V{} + kChebyshevFloor) : power;
    w = dist > mean ? w * power : w;
    out = far ? w : (V{} + 1.0f);
    visible = far && dist > mean ? power : (V{} + 1.0f);
}



// Each runtime light's direct irradiance at the block's points times its visibility (one
// value per lane), added to er/eg/eb: lattice::incidentLight and directIrradiance in lanes.
// With `fog`, nrm are the view directions and the light is weighted by the phase
// p_HG(ω_l · v; g) instead of the cosine (ProbeVolume::inScattering).
template <int W>
[[gnu::always_inline]] inline void addRuntimeLight(const lattice::RuntimeLight& L, const VecF<W>& vis, const VecF<W> p[3], const VecF<W> nrm[3],
                                                   bool fog, float g, VecF<W>& er, VecF<W>& eg, VecF<W>& eb) {
    NIMBUS_LANE_TYPES(W);
    if (lattice::isAreaLight(L.type)) { // the closed forms, lane by lane
        for (int l = 0; l < kLanes; ++l) {
            const glm::vec3 at(p[0][l], p[1][l], p[2][l]), n(nrm[0][l], nrm[1][l], nrm[2][l]);
            glm::vec3 e;
            if (fog) {
                const lattice::Incident in = lattice::incidentLight(L, at);
                e = vis[l] * henyeyGreensteinPhase(glm::dot(in.towards, n), g) * in.irradiance;
            } else {
                e = vis[l] * lattice::directIrradiance(L, at, n);
            }
            er[l] += e.x;
            eg[l] += e.y;
            eb[l] += e.z;
        }
        return;
    }
    V tx, ty, tz, scale;
    if (L.type == lattice::RuntimeLightType::Directional) {
        tx = V{} - L.direction.x;
        ty = V{} - L.direction.y;
        tz = V{} - L.direction.z;
        scale = V{} + 1.0f;
    } else {
        const V lx = L.position.x - p[0], ly = L.position.y - p[1], lz = L.position.z - p[2];
        const V len2 = lx * lx + ly * ly + lz * lz;
        V len;
        for (int l = 0; l < kLanes; ++l) len[l] = std::sqrt(len2[l]);
        const VI usable = (len > 0.0f) & (len <= std::numeric_limits<float>::max());
        V dist = len > lattice::kRuntimeLightMinDistance ? len : (V{} + lattice::kRuntimeLightMinDistance);
        dist = usable ? dist : (V{} + lattice::kRuntimeLightMinDistance);
        const V inv = 1.0f / (usable ? len : (V{} + 1.0f));
        tx = usable ? lx * inv : V{};
        ty = usable ? ly * inv : (V{} - 1.0f);
        tz = usable ? lz * inv : V{};
        scale = 1.0f / (dist * dist);
        if (L.type == lattice::RuntimeLightType::Spot) {
            const V c = -(tx * L.direction.x + ty * L.direction.y + tz * L.direction.z);
            const float span = L.cosInner - L.cosOuter;
            const V x = (c - L.cosOuter) * (1.0f / (span > 0.0f ? span : 1.0f));
            const V smooth = x * x * (3.0f - 2.0f * x);
            scale = c <= L.cosOuter ? V{} : (c < L.cosInner ? scale * smooth : scale);
        }
    }
    V cosv = nrm[0] * tx + nrm[1] * ty + nrm[2] * tz;
    if (fog) { // henyeyGreensteinPhase in lanes
        V d = 1.0f + g * g - 2.0f * g * cosv;
        d = d > 1e-12f ? d : (V{} + 1e-12f);
        V root;
        for (int l = 0; l < kLanes; ++l) root[l] = std::sqrt(d[l]);
        cosv = (1.0f - g * g) / (4.0f * float(kPi) * d * root);
    } else {
        cosv = cosv > 0.0f ? cosv : V{};
    }
    const V f = vis * scale * cosv;
    er += f * L.intensity.x;
    eg += f * L.intensity.y;
    eb += f * L.intensity.z;
}

// The cosine-convolved basis Â_l Y_k(n) of orders 2 (N = 4) and 3 (N = 9):
// sh::basisPolynomials' constants times Â₀ = π, Â₁ = 2π/3, Â₂ = π/4 (one rounding where the
// general path has two: within the kernels' agreement with irradianceScalar).
template <int N, int W>
[[gnu::always_inline]] inline void convolvedBasis(const VecF<W>& x, const VecF<W>& y, const VecF<W>& z, VecF<W>* out) {
    using V = VecF<W>;
    out[0] = V{} + 0.886226925452757f;
    out[1] = -1.023326707946489f * y;
    out[2] = 1.023326707946489f * z;
    out[3] = -1.023326707946489f * x;
    if constexpr (N == 9) {
        out[4] = 0.858085530809783f * x * y;
        out[5] = -0.858085530809783f * y * z;
        out[6] = 0.247707956100376f * (3.0f * z * z - 1.0f);
        out[7] = -0.858085530809783f * x * z;
        out[8] = 0.429042765404892f * (x * x - y * y);
    }
}


// N: the coefficient count when known at compile time (4, 9), else 0 (read from the field).
// Leak, Lights, Gradients: false compiles that feature out (the common cases' instantiations:
// dead code and the registers it holds go); true reads it from `in`.
template <int W, int N, bool Leak, bool Lights, bool Gradients>
[[gnu::always_inline]] inline void runBlocks(const KernelInput& in, const Points& pts) {
    NIMBUS_LANE_TYPES(W);
    const bool leak = Leak && in.leak;
    const int lightCount = Lights ? in.lightCount : 0;
    const bool gradients = Gradients && in.gradients;
    const lattice::ProbeField& f = *in.field;
    const lattice::LatticeLayout& L = f.layout;
    const int n = N > 0 ? N : f.coefficientCount();
    const int order = N == 4 ? 2 : N == 9 ? 3 : f.order;
    const float h = float(L.spacing), invH = float(1.0 / L.spacing);
    const glm::vec3 origin(L.origin);
    const std::uint8_t usableFlags = leak ? std::uint8_t(lattice::kProbeValid) : std::uint8_t(lattice::kProbeValid | lattice::kProbeFilled);
    const bool fade = in.options.outside == Outside::Fade;
    const glm::ivec3 brickDims = L.brickDims();
    const std::int32_t* brickTable = f.brickTable.data();
    const std::uint8_t* flags = f.flags.data();
    const float* shBase = gradients ? in.shAtLattice : f.sh.data();
    const float* gradBase = gradients ? f.gradients.data() : nullptr;
    VI maxBase[3];
    V maxCoord[3];
    bool flat[3];
    for (int a = 0; a < 3; ++a) {
        maxBase[a] = VI{} + std::max(0, L.dims[a] - 2);
        maxCoord[a] = V{} + float(L.dims[a] - 1);
        flat[a] = L.dims[a] == 1;
    }

    struct CellCorners {
        glm::ivec3 cell{-1};
        std::size_t index[8];
        const float* corner[8];
        const float* grad[8];
        const float* vis[8]; // the corner's visibility row (runtime lights), or zeros
        const float* edge[8]; // its shadow-edge distances, or zeros
        float usable[8];
        bool any = false;
        bool all = false; // every corner usable
        // With gradients: each coefficient's range over the usable corners (Note [Bounded gradients]).
        float lo[3 * kMaxRuntimeCoefficients], hi[3 * kMaxRuntimeCoefficients];
    } cache;
    for (std::size_t i0 = 0; i0 < pts.count; i0 += kLanes) {
        const std::size_t m = std::min<std::size_t>(kLanes, pts.count - i0);
        V v[6];
        if (m == kLanes) {
            for (int a = 0; a < 6; ++a) std::memcpy(&v[a], pts.in[a] + i0, sizeof(V));
        } else { // the tail: pad with the last point (its lanes join that point's pass)
            for (int a = 0; a < 6; ++a) {
                float lanes[kLanes];
                for (int l = 0; l < kLanes; ++l) lanes[l] = pts.in[a][i0 + std::min<std::size_t>(std::size_t(l), m - 1)];
                std::memcpy(&v[a], lanes, sizeof(V));
            }
        }
        const V px = v[0], py = v[1], pz = v[2];

        // Unit normal (a zero normal means +Y) and the cosine-convolved basis Â_l Y_k(n).
        const V len2 = v[3] * v[3] + v[4] * v[4] + v[5] * v[5];
        // 1/|n|: engines pass unit normals, so near 1 two Newton steps from 1 give it to float
        // precision (relative error < 1e-8 for |len² − 1| < 0.01) without the square root and
        // division; other lanes take the exact path. Each lane's choice depends on its own
        // normal only.
        const V eps = len2 - 1.0f;
        const VI nearUnit = (eps < 0.01f) & (eps > -0.01f);
        V invLen = 1.5f - 0.5f * len2;
        invLen = invLen * (1.5f - 0.5f * len2 * invLen * invLen);
        const VI zeroNormal = len2 <= 0.0f;
        if (laneBits<W>(nearUnit) != (1u << kLanes) - 1) {
            V len;
            for (int l = 0; l < kLanes; ++l) len[l] = std::sqrt(len2[l]);
            invLen = nearUnit ? invLen : 1.0f / (zeroNormal ? (V{} + 1.0f) : len);
        }
        const V dx = zeroNormal ? V{} : v[3] * invLen;
        const V dy = zeroNormal ? (V{} + 1.0f) : v[4] * invLen;
        const V dz = zeroNormal ? V{} : v[5] * invLen;
        V y[N > 0 ? N : kMaxRuntimeCoefficients];
        if constexpr (N == 0) std::fill(std::begin(y), std::end(y), V{});
        if constexpr (N == 4 || N == 9) { // Â_l Y_k(n), the constants premultiplied
            if (in.fog) { // the phase's zonal harmonics instead
                sh::basisPolynomials(order, dx, dy, dz, y);
                for (int k = 0; k < n; ++k) y[k] *= in.scale[k];
            } else {
                convolvedBasis<N, W>(dx, dy, dz, y);
            }
        } else if (order <= sh::kMaxFastOrder) {
            sh::basisPolynomials(order, dx, dy, dz, y);
        } else {
            double yd[kMaxRuntimeCoefficients];
            for (int l = 0; l < kLanes; ++l) {
                sh::evalBasis(order, glm::dvec3(dx[l], dy[l], dz[l]), std::span<double>(yd, std::size_t(n)));
                for (int k = 0; k < n; ++k) y[k][l] = float(yd[k]);
            }
        }
        if constexpr (N != 4 && N != 9)
            for (int k = 0; k < n; ++k) y[k] *= in.scale[k];

        // Lattice cell, fractions and distance outside the lattice.
        const V p[3] = {px, py, pz};
        V frac[3], q[3], outside{};
        VI base[3];
        for (int a = 0; a < 3; ++a) {
            const V raw = (p[a] - origin[a]) * invH;
            V g = raw > 0.0f ? raw : V{}; // NaN → 0
            g = g < maxCoord[a] ? g : maxCoord[a];
            if (fade) {
                const V d = (raw - g) * h;
                const V ad = d < 0.0f ? -d : d;
                outside = ad > outside ? ad : outside;
            }
            const VI b = __builtin_convertvector(g, VI);
            base[a] = b < maxBase[a] ? b : maxBase[a];
            frac[a] = flat[a] ? V{} : g - __builtin_convertvector(base[a], V);
            q[a] = frac[a] * h; // clamped position − cell corner [m]
        }

        V outR{}, outG{}, outB{};
        V dirR{}, dirG{}, dirB{}; // the runtime lights' direct light (added after the fade)
        const V unitNormal[3] = {dx, dy, dz};
        unsigned remaining = (1u << kLanes) - 1;
        while (remaining) {
            const int lead = __builtin_ctz(remaining);
            const glm::ivec3 cell(base[0][lead], base[1][lead], base[2][lead]);
            const VI inCell = (base[0] == cell.x) & (base[1] == cell.y) & (base[2] == cell.z);
            const unsigned inCellBits = laneBits<W>(inCell);
            remaining &= ~inCellBits;

            // The usable corners of this cell and their weights per lane.
            const glm::vec3 cellPos = origin + h * glm::vec3(cell);
            // All eight corners, always: an unusable one reads a zero row with zero weight,
            // so the loops below have fixed trip counts and no branches.
            // The corners' data, cached: consecutive passes of a coherent batch share cells.
            if (cell != cache.cell) {
                cache.cell = cell;
                std::int64_t idx[8]; // data indices (−1: unallocated)
                const glm::ivec3 lc = cell & 3, cb0 = cell >> 2;
                const std::int32_t slot0 = brickTable[lattice::LatticeLayout::brickIndex(cb0, brickDims)];
                if (slot0 >= 0) { // the cell's brick, then its neighbours' slots
                    const std::int32_t* nb = in.brickNeighbours + std::size_t(slot0) * 8;
                    for (int c = 0; c < 8; ++c) {
                        const glm::ivec3 pc = lc + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); // 0…4 per axis
                        const std::int32_t slot = nb[(pc.x >> 2) + 2 * (pc.y >> 2) + 4 * (pc.z >> 2)];
                        const glm::ivec3 l = pc & 3;
                        idx[c] = slot < 0 ? -1 : std::int64_t(slot) * lattice::kProbesPerBrick + l.x + 4 * (l.y + 4 * l.z);
                    }
                } else { // the cell's own brick is not allocated; its neighbours may be
                    for (int c = 0; c < 8; ++c) {
                        const glm::ivec3 pc = cell + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
                        idx[c] = -1;
                        if (pc.x < L.dims.x && pc.y < L.dims.y && pc.z < L.dims.z) { // cell ≥ 0 by construction
                            const glm::ivec3 b = pc >> 2, l = pc & 3;
                            const std::int32_t slot = brickTable[lattice::LatticeLayout::brickIndex(b, brickDims)];
                            if (slot >= 0) idx[c] = std::int64_t(slot) * lattice::kProbesPerBrick + l.x + 4 * (l.y + 4 * l.z);
                        }
                    }
                }
                // A corner past the lattice's far face (a lattice one probe thick there) may be
                // a padding slot of an allocated brick: the dims test keeps it out.
                cache.any = false;
                cache.all = true;
                for (int c = 0; c < 8; ++c) {
                    const bool inside = cell.x + (c & 1) < L.dims.x && cell.y + ((c >> 1) & 1) < L.dims.y && cell.z + (c >> 2) < L.dims.z;
                    const bool usable = inside && idx[c] >= 0 && (flags[std::size_t(idx[c])] & usableFlags);
                    const std::size_t i = usable ? std::size_t(idx[c]) : 0;
                    cache.index[c] = i;
                    cache.corner[c] = usable ? shBase + i * std::size_t(n) * 3 : in.zeros;
                    cache.grad[c] = usable && gradients ? gradBase + i * std::size_t(n) * 9 : in.zeros;
                    cache.vis[c] = usable && lightCount > 0 ? f.visibilityOf(i) : in.zeros;
                    cache.edge[c] = usable && lightCount > 0 && in.edges ? f.edgeDistanceOf(i) : in.zeros;
                    cache.usable[c] = usable ? 1.0f : 0.0f;
                    cache.any |= usable;
                    cache.all &= usable;
                }
                if (gradients && cache.any) {
                    // The corners' own SH L_c: their K_c row (already in cache) unless relocated,
                    // as the constructor shifted only those.
                    // In lane vectors: whole chunks of 8 coefficients, then the rest one by one.
                    const int rowLength = 3 * n, chunks = rowLength / kLanes;
                    V lo[3 * kMaxRuntimeCoefficients / kLanes]{}, hi[3 * kMaxRuntimeCoefficients / kLanes]{};
                    bool first = true;
                    for (int c = 0; c < 8; ++c) {
                        if (cache.usable[c] == 0.0f) continue;
                        const float* o = &f.offsets[3 * cache.index[c]];
                        const float* s = o[0] == 0.0f && o[1] == 0.0f && o[2] == 0.0f ? cache.corner[c] : f.shOf(cache.index[c]);
                        for (int chunk = 0; chunk < chunks; ++chunk) {
                            V x;
                            std::memcpy(&x, s + chunk * kLanes, sizeof(V));
                            if (first) {
                                lo[chunk] = hi[chunk] = x;
                            } else {
                                lo[chunk] = x < lo[chunk] ? x : lo[chunk];
                                hi[chunk] = x > hi[chunk] ? x : hi[chunk];
                            }
                        }
                        for (int j = chunks * kLanes; j < rowLength; ++j) {
                            cache.lo[j] = first ? s[j] : std::min(cache.lo[j], s[j]);
                            cache.hi[j] = first ? s[j] : std::max(cache.hi[j], s[j]);
                        }
                        first = false;
                    }
                    std::memcpy(cache.lo, lo, sizeof(V) * std::size_t(chunks));
                    std::memcpy(cache.hi, hi, sizeof(V) * std::size_t(chunks));
                }
            }
            const float* const* corner = cache.corner;
            const float* const* grad = cache.grad;
            const float* usableF = cache.usable;
            const bool anyUsable = cache.any;

            // Trilinear weights per lane (times the leak-aware factors).
            V w[8];
            V wsum{};
            float leakF[8][kLanes];
            // The runtime lights' weights: without the normal term (Note [Light weights]).
            const bool lightWeights = leak && lightCount > 0;
            V wl[8];
            V lsum{};
            float visF[8][kLanes];
            const V wx[2] = {1.0f - frac[0], frac[0]}, wy[2] = {1.0f - frac[1], frac[1]}, wz[2] = {1.0f - frac[2], frac[2]};
            const V wxy[4] = {wx[0] * wy[0], wx[1] * wy[0], wx[0] * wy[1], wx[1] * wy[1]};
            // Note [Plain cells]: without leak-aware weights, light layers or gradients, in a cell
            // whose eight corners are all usable, the trilinear weights sum to 1 (to a rounding),
            // so nothing is normalised: each corner's irradiance at the lanes' normals
            // (Σ_k Â Y_k L_c,k, a chain per corner and channel: 24 independent chains), then
            // their weighted sum.
            if (!leak && lightCount == 0 && !gradients && cache.all && !in.general) {
                V accR{}, accG{}, accB{};
#pragma GCC unroll 8
                for (int c = 0; c < 8; ++c) {
                    const float* s = corner[c];
                    V er = y[0] * s[0], eg = y[0] * s[1], eb = y[0] * s[2];
#pragma GCC unroll 16
                    for (int k = 1; k < n; ++k) {
                        er += y[k] * s[3 * k];
                        eg += y[k] * s[3 * k + 1];
                        eb += y[k] * s[3 * k + 2];
                    }
                    const V wc = wxy[c & 3] * wz[c >> 2];
                    accR += wc * er;
                    accG += wc * eg;
                    accB += wc * eb;
                }
                outR = inCell ? accR : outR;
                outG = inCell ? accG : outG;
                outB = inCell ? accB : outB;
                continue;
            }
            // Set when leak, read only then; GCC at -O1 (the TSan build) cannot see that.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
            LeakNormals<W> leakN{};
            if (leak && !in.fog) leakNormals<W>(v + 3, leakN); // fog: no normal term
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
            for (int c = 0; c < 8; ++c) {
                V tri = wxy[c & 3] * wz[c >> 2] * usableF[c];
                wl[c] = V{};
                if (leak && usableF[c] > 0.0f) {
                    const std::size_t i = cache.index[c];
                    const glm::vec3 cb(float(c & 1), float((c >> 1) & 1), float(c >> 2));
                    const glm::vec3 probePos = cellPos + h * cb + glm::vec3(f.offsets[3 * i], f.offsets[3 * i + 1], f.offsets[3 * i + 2]);
                    const V d[3] = {(cellPos.x + q[0]) - probePos.x, (cellPos.y + q[1]) - probePos.y, (cellPos.z + q[2]) - probePos.z};
                    V lf, vf;
                    leakFactors<W>(f, i, d, leakN, lf, vf);
                    lf = inCell ? lf : (V{} + 1.0f);
                    for (int l = 0; l < kLanes; ++l) leakF[c][l] = lf[l];
                    if (lightWeights) {
                        vf = inCell ? vf : (V{} + 1.0f);
                        for (int l = 0; l < kLanes; ++l) visF[c][l] = vf[l];
                        const V vw = tri * vf;
                        wl[c] = tri > 0.0f ? (vw > kWeightFloor ? vw : (V{} + kWeightFloor)) : V{};
                        lsum += wl[c];
                    }
                    const V lw = tri * lf;
                    tri = tri > 0.0f ? (lw > kWeightFloor ? lw : (V{} + kWeightFloor)) : V{};
                }
                w[c] = tri;
                wsum += tri;
            }
            if (!anyUsable) { // no usable probe: zero lighting (then the fade, if any)
                outR = inCell ? V{} : outR;
                outG = inCell ? V{} : outG;
                outB = inCell ? V{} : outB;
                continue;
            }
            // Every usable corner has zero trilinear weight (the point lies on the far face
            // of the cell from them): weight them equally, as radianceSH() does.
            const VI none = wsum <= 0.0f;
            if (laneBits<W>(none) & inCellBits) {
                wsum = V{};
                lsum = V{};
                for (int c = 0; c < 8; ++c) {
                    V alt = V{} + usableF[c], altL = alt;
                    if (leak && usableF[c] > 0.0f)
                        for (int l = 0; l < kLanes; ++l) alt[l] = std::max(leakF[c][l], kWeightFloor);
                    if (lightWeights && usableF[c] > 0.0f)
                        for (int l = 0; l < kLanes; ++l) altL[l] = std::max(visF[c][l], kWeightFloor);
                    w[c] = none ? alt : w[c];
                    wsum += w[c];
                    wl[c] = none ? altL : wl[c];
                    lsum += wl[c];
                }
            }
            const V invSum = 1.0f / (wsum > 0.0f ? wsum : (V{} + 1.0f));

            // Sums over the corners in two chains of four (FMA latency bounds one chain of
            // eight; a full tree costs more additions).
            V accR{}, accG{}, accB{};
            if (!gradients) {
#pragma GCC unroll 16
                for (int k = 0; k < n; ++k) {
                    V t[3];
                    for (int ch = 0; ch < 3; ++ch) {
                        V half[2];
                        for (int hh = 0; hh < 2; ++hh) {
                            const int c = 4 * hh;
                            half[hh] = w[c] * corner[c][3 * k + ch];
                            half[hh] += w[c + 1] * corner[c + 1][3 * k + ch];
                            half[hh] += w[c + 2] * corner[c + 2][3 * k + ch];
                            half[hh] += w[c + 3] * corner[c + 3][3 * k + ch];
                        }
                        t[ch] = half[0] + half[1];
                    }
                    accR += y[k] * t[0];
                    accG += y[k] * t[1];
                    accB += y[k] * t[2];
                }
            } else {
                V qa[3][2];
                for (int a = 0; a < 3; ++a) {
                    qa[a][0] = q[a];
                    qa[a][1] = q[a] - h;
                }
                for (int k = 0; k < n; ++k) {
                    V t[3];
                    for (int ch = 0; ch < 3; ++ch) {
                        const V lo = V{} + cache.lo[3 * k + ch], hi = V{} + cache.hi[3 * k + ch];
                        V term[8];
                        for (int c = 0; c < 8; ++c) {
                            const float* g = grad[c] + 9 * k + 3 * ch;
                            V x = corner[c][3 * k + ch] + g[0] * qa[0][c & 1] + g[1] * qa[1][(c >> 1) & 1] + g[2] * qa[2][(c >> 2) & 1];
                            x = x < lo ? lo : x; // Note [Bounded gradients]: within the cell's range
                            x = x > hi ? hi : x;
                            term[c] = w[c] * x;
                        }
                        t[ch] = ((term[0] + term[1]) + (term[2] + term[3])) + ((term[4] + term[5]) + (term[6] + term[7]));
                    }
                    accR += y[k] * t[0];
                    accG += y[k] * t[1];
                    accB += y[k] * t[2];
                }
            }
            outR = inCell ? accR * invSum : outR;
            outG = inCell ? accG * invSum : outG;
            outB = inCell ? accB * invSum : outB;
            if (lightCount > 0) {
                V er{}, eg{}, eb{};
                const V* lw = lightWeights ? wl : w;
                const V invLSum = lightWeights ? 1.0f / (lsum > 0.0f ? lsum : (V{} + 1.0f)) : invSum;
                for (int l = 0; l < lightCount; ++l) {
                    V vis{};
                    if (in.edges && lattice::hasShadowEdge(in.lights[l].type)) { // lattice::edgeVisibility in lanes
                        V d{};
                        for (int c = 0; c < 8; ++c) d += lw[c] * cache.edge[c][l];
                        vis = 0.5f + (d * invLSum) * (1.0f / in.edgeRamp);
                        vis = vis < 0.0f ? V{} : vis;
                        vis = vis > 1.0f ? (V{} + 1.0f) : vis;
                    } else {
                        for (int c = 0; c < 8; ++c) vis += lw[c] * cache.vis[c][l];
                        vis *= invLSum;
                    }
                    if (pts.lightT) { // the tail's lanes repeat the last point, as its inputs do
                        const float* t = pts.lightT + std::size_t(l) * pts.lightStride + i0;
                        V tl;
                        for (int k = 0; k < kLanes; ++k) tl[k] = t[std::min<std::size_t>(std::size_t(k), m - 1)];
                        vis *= tl;
                    }
                    addRuntimeLight<W>(in.lights[l], vis, p, unitNormal, in.fog, in.fogG, er, eg, eb);
                }
                dirR = inCell ? er : dirR;
                dirG = inCell ? eg : dirG;
                dirB = inCell ? eb : dirB;
            }
        }

        if (fade) {
            if (laneBits<W>(outside > 0.0f)) {
                const float fd = in.options.fadeDistance;
                V t = fd > 0.0f ? outside * (1.0f / fd) : (outside > 0.0f ? (V{} + 1.0f) : V{});
                t = t < 1.0f ? t : (V{} + 1.0f);
                V fr{}, fg{}, fb{};
                for (int k = 0; k < n; ++k) {
                    fr += y[k] * in.fallback[k].x;
                    fg += y[k] * in.fallback[k].y;
                    fb += y[k] * in.fallback[k].z;
                }
                outR = (1.0f - t) * outR + t * fr;
                outG = (1.0f - t) * outG + t * fg;
                outB = (1.0f - t) * outB + t * fb;
                dirR *= 1.0f - t;
                dirG *= 1.0f - t;
                dirB *= 1.0f - t;
            }
        }
        outR += dirR;
        outG += dirG;
        outB += dirB;
        if (m == kLanes) {
            std::memcpy(pts.out[0] + i0, &outR, sizeof(V));
            std::memcpy(pts.out[1] + i0, &outG, sizeof(V));
            std::memcpy(pts.out[2] + i0, &outB, sizeof(V));
        } else {
            for (std::size_t l = 0; l < m; ++l) {
                pts.out[0][i0 + l] = outR[l];
                pts.out[1][i0 + l] = outG[l];
                pts.out[2][i0 + l] = outB[l];
            }
        }
    }
}

// The instantiations of runBlocks for W lanes: the common cases (no leak-aware weights, no
// light layers) without their code.
template <int W>
[[gnu::always_inline]] inline void runKernel(const KernelInput& in, const Points& pts) {
    const bool plain = !in.leak && in.lightCount == 0 && !in.general;
    switch (in.field->coefficientCount()) {
    case 4:
        if (plain && !in.gradients) runBlocks<W, 4, false, false, false>(in, pts);
        else if (plain) runBlocks<W, 4, false, false, true>(in, pts);
        else runBlocks<W, 4, true, true, true>(in, pts);
        break;
    case 9:
        if (plain && !in.gradients) runBlocks<W, 9, false, false, false>(in, pts);
        else if (plain) runBlocks<W, 9, false, false, true>(in, pts);
        else runBlocks<W, 9, true, true, true>(in, pts);
        break;
    default: runBlocks<W, 0, true, true, true>(in, pts); break;
    }
}
