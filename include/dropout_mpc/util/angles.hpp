#pragma once
/// @file angles.hpp
#include <Eigen/Core>
#include <cmath>

namespace dmpc {

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double a) {
  // Most angles are already wrapped; std::remainder returns them unchanged but costs ~5 % of a
  // box_ddp solve (profile of a parking run).
  if (a > -M_PI && a <= M_PI) return a;
  double w = std::remainder(a, 2.0 * M_PI);  // [-pi, pi]
  if (w <= -M_PI) w += 2.0 * M_PI;
  return w;
}

/// a - b for poses (x, y, theta): the heading difference wrapped to (-pi, pi].
inline Eigen::Vector3d pose_difference(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Vector3d e = a - b;
  e[2] = wrap_angle(e[2]);
  return e;
}

}  // namespace dmpc
