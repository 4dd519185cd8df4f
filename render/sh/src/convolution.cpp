#include <nimbus/sh/convolution.h>

#include <nimbus/core/error.h>

#include <cmath>
#include <numbers>
#include <string>

namespace nimbus::sh {

double clampedPowerLegendreMoment(double s, int l) {
    if (l < 0) NIMBUS_THROW(InvalidArgument("sh::clampedPowerLegendreMoment: l: expected >= 0, got " + std::to_string(l)));
    if (!(s > -1.0)) NIMBUS_THROW(InvalidArgument("sh::clampedPowerLegendreMoment: s: expected > -1"));
    // I_0 = 1/(s+1), I_1 = 1/(s+2), I_l = (s−l+2)/(s+l+1) · I_l−2.
    double value = (l % 2 == 0) ? 1.0 / (s + 1.0) : 1.0 / (s + 2.0);
    for (int k = (l % 2 == 0) ? 2 : 3; k <= l; k += 2) value *= (s - k + 2.0) / (s + k + 1.0);
    return value;
}

double clampedCosineCoefficient(int l) { return 2.0 * std::numbers::pi * clampedPowerLegendreMoment(1.0, l); }

double phongLobeCoefficient(double exponent, int l) {
    if (!(exponent >= 0.0) || !std::isfinite(exponent))
        NIMBUS_THROW(InvalidArgument("sh::phongLobeCoefficient: exponent: expected a finite value >= 0"));
    return (exponent + 1.0) * clampedPowerLegendreMoment(exponent, l);
}

IrradianceSH irradianceFromRadiance(const RadianceSH& radiance) {
    IrradianceSH out(radiance.order());
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = radiance[i] * clampedCosineCoefficient(bandOf(int(i)));
    return out;
}

glm::dvec3 evalIrradiance(const IrradianceSH& irradiance, const glm::dvec3& normal) {
    return irradiance.eval(normal);
}

glm::dvec3 irradiance(const RadianceSH& radiance, const glm::dvec3& normal) {
    return evalIrradiance(irradianceFromRadiance(radiance), normal);
}

} // namespace nimbus::sh
