#pragma once
/// @file obstacles.hpp
/// Circular obstacles and the robot's circular footprint (docs/obstacles.md). The clearance of a
/// robot of radius r_robot at position p from obstacle j is |p - c_j| - r_j - r_robot; contact is
/// a clearance below 0. The plant judges collisions with it (closed_loop), and the MPC's obstacle
/// constraints are g = r_j + r_robot + margin - |p - c_j| <= 0 (shooting.hpp).
#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace dmpc {

struct Obstacle {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double radius = 0.0;
};

/// The smallest clearance of a robot of radius robot_radius at p over the obstacles (+inf when
/// there are none).
inline double clearance(const Eigen::Vector2d& p, double robot_radius, const std::vector<Obstacle>& obstacles) {
  double c = INFINITY;
  for (const Obstacle& o : obstacles) c = std::min(c, (p - o.center).norm() - o.radius - robot_radius);
  return c;
}

}  // namespace dmpc
