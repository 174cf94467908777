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

/// R(theta) r: the planar part (first two components) rotated by theta, the third unchanged. A
/// body-frame vector (along-track, cross-track, heading rate) to the world frame at heading theta.
/// The same with c = cos(theta), s = sin(theta) given (computed once for several rotations).
inline Eigen::Vector3d rotate_planar(const Eigen::Vector3d& r, double c, double s) {
  return Eigen::Vector3d(c * r[0] - s * r[1], s * r[0] + c * r[1], r[2]);
}
inline Eigen::Vector3d rotate_planar(const Eigen::Vector3d& r, double theta) {
  return rotate_planar(r, std::cos(theta), std::sin(theta));
}

/// R(theta)' r: a world-frame vector to the body frame at heading theta (the inverse rotation);
/// with c, s given as above.
inline Eigen::Vector3d unrotate_planar(const Eigen::Vector3d& r, double c, double s) {
  return Eigen::Vector3d(c * r[0] + s * r[1], -s * r[0] + c * r[1], r[2]);
}
inline Eigen::Vector3d unrotate_planar(const Eigen::Vector3d& r, double theta) {
  return unrotate_planar(r, std::cos(theta), std::sin(theta));
}

}  // namespace dmpc
