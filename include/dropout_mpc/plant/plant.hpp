#pragma once
/// @file plant.hpp
/// The simulated robot, whichever it is (plant.robot names it; the Clearpath Jackal's parameters
/// by default, a fitted robot's from the fragment fit-plant writes): unicycle kinematics with
/// slip, an optional yaw-rate bias, actuator lag and delay, and additive Gaussian noise on the
/// derivatives, integrated with RK4 at the plant step.
///
///   xdot = s_v v cos(theta) + w_x,  ydot = s_v v sin(theta) + w_y,  thetadot = s_w omega + b_w + w_theta
///
/// w ~ N(0, diag(noise_std^2)), resampled every plant step and held over it. The input is
/// saturated at the robot's limits before it acts: the Jackal's 2.0 m/s and 4.0 rad/s by default, the figures
/// of the project's foundation issue (Clearpath quotes 2.0 m/s as the Jackal's top speed); both are
/// configurable as plant.u_limit.
#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <vector>

#include "dropout_mpc/plant/obstacles.hpp"

namespace dmpc {

using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;

/// The defaults are the run config's (plant_keys.hpp): slip and noise on. An ideal plant is
/// slip 1 and noise 0.
struct PlantParams {
  double dt = 0.01;         ///< plant step [s]
  double slip_v = 0.95;     ///< s_v: fraction of commanded speed realised
  double slip_omega = 0.9;  ///< s_w: fraction of commanded turn rate realised
  /// b_w [rad/s]: a yaw rate the plant adds to s_w omega whatever the command (a skid-steer robot
  /// that turns one way more easily than the other); 0: none.
  double omega_bias = 0.0;
  Vec3 noise_std = Vec3(0.01, 0.01, 0.02);  ///< std of the additive derivative noise
  Vec2 u_limit = Vec2(2.0, 4.0);            ///< |v| <= 2.0 m/s, |omega| <= 4.0 rad/s
  /// Actuator dynamics between the saturated command and the kinematics (Plant): a first-order
  /// lag per channel with these time constants [s] (0: none) after a pure delay [s] (a whole
  /// number of plant steps). Both zero: the command acts at once, as plant_step has it.
  Vec2 time_constant = Vec2::Zero();
  double delay = 0.0;
  std::uint64_t seed = 0;
  bool has_actuator() const { return delay > 0.0 || (time_constant.array() > 0.0).any(); }
  /// The delay in plant steps (delay / dt, rounded; the config refuses one that is not whole).
  int delay_steps() const;
};

/// The plant's deterministic vector field under an already saturated input plus noise w.
Vec3 jackal_derivative(const PlantParams& p, const Vec3& x, const Vec2& u, const Vec3& w);

/// Symmetric saturation at the plant's limits.
Vec2 saturate(const Vec2& u, const Vec2& limit);

/// Box saturation u_min <= u <= u_max.
Vec2 saturate(const Vec2& u, const Vec2& u_min, const Vec2& u_max);

/// The noise of plant step `k` (the same for every controller run on the same seed).
Vec3 plant_noise(const PlantParams& p, std::uint64_t k);

/// One RK4 step of length p.dt under input u (saturated inside) with the noise w held constant.
Vec3 plant_step(const PlantParams& p, const Vec3& x, const Vec2& u, const Vec3& w);

/// Advances `steps` plant steps from global plant-step index `k0` with the seeded noise.
/// The returned heading is not wrapped: the plant's state is continuous.
Vec3 plant_advance(const PlantParams& p, const Vec3& x, const Vec2& u, std::uint64_t k0, int steps);

/// What the plant's footprint met over an advance (obstacles.hpp).
struct PlantContact {
  double min_clearance = INFINITY;  ///< smallest clearance over the states visited after the start
  int contact_substep = 0;          ///< first plant step (1-based) that ended in contact; 0: none
};

/// plant_advance that watches a footprint of radius `radius`: stops at the first plant step whose
/// state has a clearance below 0 (a collision is the plant's fact) and returns that state.
Vec3 plant_advance(const PlantParams& p, const Vec3& x, const Vec2& u, std::uint64_t k0, int steps, double radius,
                   const std::vector<Obstacle>& obstacles, PlantContact& contact);

/// The plant with its state: the pose and, with actuator dynamics, the realized command (the lag's
/// output, which the kinematics see) and the commands still in the delay line (at rest before
/// the first). Without actuator dynamics it is plant_advance, bit for bit.
///
/// Each plant step: the saturated command enters the delay line; the one leaving it drives the
/// lag, r <- r + (1 - exp(-dt / tau)) (u_delayed - r) per channel (exact for a command held over
/// the step; tau = 0: r = u_delayed); then one RK4 step of the kinematics under r.
class Plant {
 public:
  Plant(const PlantParams& p, const Vec3& x0);
  const Vec3& state() const { return x_; }
  /// The command the kinematics see (the lag's output); the saturated command without actuator dynamics.
  const Vec2& realized() const { return r_; }
  /// Starts the actuator in motion (a replay from a logged state): the lag's output `realized` and
  /// the delay line's commands, oldest first (delay_steps() of them, else InputError).
  void prime(const Vec2& realized, const std::vector<Vec2>& line);
  /// Advances `steps` plant steps from global plant-step index k0 (the seeded noise) under command u.
  void advance(const Vec2& u, std::uint64_t k0, int steps);
  /// The same, watching a footprint: stops at the first plant step in contact (PlantContact below).
  void advance(const Vec2& u, std::uint64_t k0, int steps, double radius, const std::vector<Obstacle>& obstacles,
               PlantContact& contact);

 private:
  Vec2 actuate(const Vec2& u);  ///< one plant step of the delay line and the lag

  PlantParams p_;
  Vec3 x_;
  Vec2 r_ = Vec2::Zero();
  Vec2 alpha_ = Vec2::Ones();  ///< 1 - exp(-dt / tau) per channel
  std::deque<Vec2> line_;      ///< the delay line: delay_steps() commands, oldest first
};

}  // namespace dmpc
