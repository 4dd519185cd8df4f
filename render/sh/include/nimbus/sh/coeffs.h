// nimbus/sh/coeffs.h — RGB coefficient vectors, typed by what they mean.
//
// RadianceSH holds the projection of an incident radiance field L(ω) [W·sr⁻¹·m⁻²].
// IrradianceSH holds the projection of E(n) = ∫ L(ω) max(0, n·ω) dω [W·m⁻²], the result of
// convolving radiance with the clamped cosine (nimbus/sh/convolution.h). They are distinct
// types so that one can never be passed where the other is meant (Filament's pre-scaled
// irradiance sharing radiance's type is the bug this prevents). Coefficients are in the
// index order of nimbus/sh/basis.h, one glm::dvec3 (r, g, b) each.
//
// Thread-safety: value types; concurrent const access is safe.
#pragma once

#include <nimbus/sh/basis.h>

#include <glm/vec3.hpp>

#include <cstddef>
#include <vector>

namespace nimbus::sh {

struct RadianceTag {};
struct IrradianceTag {};

template <typename Tag>
class ShRgb {
public:
    ShRgb() = default;
    /// An order-n expansion with all n² coefficients zero.
    explicit ShRgb(int order) : mOrder(order), mCoeffs(std::size_t(coefficientCount(order))) {
        requireOrder(order, kMaxShOrder, "ShRgb");
    }

    int order() const { return mOrder; }
    std::size_t size() const { return mCoeffs.size(); }

    glm::dvec3& operator[](std::size_t i) { return mCoeffs[i]; }
    const glm::dvec3& operator[](std::size_t i) const { return mCoeffs[i]; }

    std::vector<glm::dvec3>& coefficients() { return mCoeffs; }
    const std::vector<glm::dvec3>& coefficients() const { return mCoeffs; }

    /// One colour channel (0 = r, 1 = g, 2 = b) as a scalar coefficient vector.
    std::vector<double> channel(int c) const {
        std::vector<double> out(mCoeffs.size());
        for (std::size_t i = 0; i < out.size(); ++i) out[i] = mCoeffs[i][c];
        return out;
    }
    void setChannel(int c, const std::vector<double>& v) {
        for (std::size_t i = 0; i < mCoeffs.size() && i < v.size(); ++i) mCoeffs[i][c] = v[i];
    }

    /// Value of the expansion at `dir` (any length, normalised inside).
    glm::dvec3 eval(const glm::dvec3& dir) const {
        std::vector<double> y = evalBasis(mOrder, dir);
        glm::dvec3 sum(0.0);
        for (std::size_t i = 0; i < mCoeffs.size(); ++i) sum += mCoeffs[i] * y[i];
        return sum;
    }

private:
    int mOrder = 0;
    std::vector<glm::dvec3> mCoeffs;
};

using RadianceSH = ShRgb<RadianceTag>;
using IrradianceSH = ShRgb<IrradianceTag>;

} // namespace nimbus::sh
