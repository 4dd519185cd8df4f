// nimbus/core/constants.h — mathematical constants, defined once for every module.
#pragma once

#include <numbers>

namespace nimbus {

inline constexpr double kPi = std::numbers::pi;

} // namespace nimbus
