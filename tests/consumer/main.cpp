// Uses the installed nimbus::sh: the irradiance of a uniform sky is π·L.
#include <nimbus/sh/convolution.h>
#include <nimbus/sh/projection.h>

#include <cmath>
#include <cstdio>
#include <numbers>

int main() {
    const auto sh = nimbus::sh::projectQuadrature(3, [](const glm::dvec3&) { return glm::dvec3(1.0); }, 4);
    const double e = nimbus::sh::irradiance(sh, {0.0, 1.0, 0.0}).x;
    std::printf("consumer: E = %.12f (expected pi)\n", e);
    return std::abs(e - std::numbers::pi) < 1e-12 ? 0 : 1;
}
