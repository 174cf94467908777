#pragma once
/// @file angles.hpp
#include <cmath>

namespace dmpc {

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a) {
  double w = std::remainder(a, 2.0 * M_PI);  // [-pi, pi]
  if (w <= -M_PI) w += 2.0 * M_PI;
  return w;
}

}  // namespace dmpc
