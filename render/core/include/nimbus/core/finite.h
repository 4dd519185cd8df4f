// nimbus/core/finite.h — the last check before an output is written: every value finite.
//
// Inputs are bounded where they enter (kMaxSceneCoordinate, kMaxRadiometricValue in
// nimbus/core/limits.h), which keeps every result inside float range. What still overflows
// (a point light a nanometre from a probe, say) is refused here, by each writer, before a
// byte is written: nimbus never writes a file its own loaders would refuse, and the old file
// at the path stays as it was.
#pragma once

#include <nimbus/core/error.h>
#include <nimbus/core/format.h>

#include <cmath>
#include <cstddef>
#include <string>

namespace nimbus {

/// Throws FileError naming `output`, `what` and the first non-finite value's index.
template <typename Values>
void requireFiniteOutput(const Values& values, const std::string& output, const std::string& what) {
    std::size_t i = 0;
    for (const auto v : values) {
        if (!std::isfinite(v))
            NIMBUS_THROW(FileError(output + ": " + what + ": value " + std::to_string(i) + " is " + formatNumber(double(v)) +
                                   ": expected finite values (the inputs' magnitudes overflow 32-bit floats; nothing was written)"));
        ++i;
    }
}

} // namespace nimbus
