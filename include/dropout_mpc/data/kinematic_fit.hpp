#pragma once
/// @file kinematic_fit.hpp
/// The plant's own model fitted to examples: the unicycle with slip (plant/plant.hpp),
///   xdot = s_v v cos(theta), ydot = s_v v sin(theta), thetadot = s_w omega,
/// by least squares, s_v = sum v (xdot cos + ydot sin) / sum v^2, s_w = sum omega thetadot /
/// sum omega^2. It is the baseline a learned model must beat and the plant `fit-plant` writes.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "dropout_mpc/data/dataset.hpp"

namespace dmpc {

struct SlipFit {
  double slip_v = 1.0, slip_omega = 1.0;
  double omega_bias = 0.0;  ///< b_w [rad/s]: thetadot = s_w omega + b_w (fit_unicycle_slip_bias; else 0)
};

/// The body-frame forward rate of an example's target: its world-frame velocity along the heading.
double forward_rate(const Example& e);

SlipFit fit_unicycle_slip(const std::vector<Example>& data);
/// The same with a yaw-rate bias: s_w and b_w by least squares of thetadot on (omega, 1); s_v as
/// fit_unicycle_slip. A skid-steer robot that turns one way more easily than the other.
SlipFit fit_unicycle_slip_bias(const std::vector<Example>& data);

/// The fitted unicycle's (xdot, ydot, thetadot) at an example's pose and command.
Eigen::Vector3d unicycle_rates(const SlipFit& f, const Example& e);

/// The first-order lag line, the baseline of a velocity-state model: per body channel, the rate as
/// a line of the previous measured rate (Example::prev) and the command, with no intercept,
///   forward = a_v prev.forward + b_v v,   heading rate = a_w prev.heading + b_w omega,   lateral = 0,
/// by least squares on the examples whose previous rates are known. It is a discrete first-order
/// lag with pole a and gain b / (1 - a) under a command held over the step and no delay (the
/// delayed, two-command form is fit_first_order_lag below). World-frame rates rotate forward by
/// theta, as the unicycle's.
struct LagLine {
  Eigen::Vector2d pole = Eigen::Vector2d::Zero(), input = Eigen::Vector2d::Zero();  ///< (a_v, a_w), (b_v, b_w)
  std::size_t rows = 0;                                                             ///< examples it was fitted on
};
/// Throws InputError when no example knows its previous rates (`dataset --previous-rates`).
LagLine fit_lag_line(const std::vector<Example>& data, const std::string& origin);
/// The line's (xdot, ydot, thetadot) at an example (its previous rates must be known).
Eigen::Vector3d lag_line_rates(const LagLine& f, const Example& e);

/// Per output: MSE, and R^2 = 1 - SSE / SST (about the outputs' mean), of predictions p_i.
struct FitQuality {
  Eigen::Vector3d mse = Eigen::Vector3d::Zero(), r2 = Eigen::Vector3d::Zero();
};
FitQuality fit_quality(const std::vector<Example>& data, const std::vector<Eigen::Vector3d>& predicted);

/// The residual of a difference-quotient target split into pose noise and process noise. With
/// e_i = h_i (target_i - model_i) over consecutive steps of one segment (pose noise n iid with
/// std sigma_m, process noise of std sigma_p held over plant steps dt_p):
///   E[e_i e_{i+1}] = -sigma_m^2,  E[e_i^2] = 2 sigma_m^2 + sigma_p^2 dt_p h_i,
/// so sigma_m^2 = -mean(e_i e_{i+1}) and sigma_p^2 = (mean e^2 - 2 sigma_m^2) / (dt_p mean h),
/// each clamped at 0. Model misfit that persists over neighbouring steps counts as process noise.
struct NoiseSplit {
  Eigen::Vector3d pose_std = Eigen::Vector3d::Zero();      ///< sigma_m [m, m, rad]
  Eigen::Vector3d process_std = Eigen::Vector3d::Zero();   ///< sigma_p at plant step dt_p [m/s, m/s, rad/s]
  Eigen::Vector3d residual_std = Eigen::Vector3d::Zero();  ///< std of target - model
  std::size_t pairs = 0;
};
/// `segment[i]` and `h[i]` are example i's segment and step (DatasetReport's per-example origin).
NoiseSplit split_residual_noise(const std::vector<Example>& data, const std::vector<Eigen::Vector3d>& model,
                                const std::vector<std::size_t>& segment, const std::vector<double>& h, double dt_p);

/// The actuators' first-order lag and delay (the DRIVE authors' powertrain form), fitted on
/// consecutive examples of one segment whose steps are within 10 % of the log's median step h:
/// per channel c (the body forward rate xdot cos theta + ydot sin theta, the heading rate),
///   y_{i+1} = a y_i + b1 u_{i+1-d} + b0 u_{i-d}  by least squares,  tau = -h / ln a,
///   gain = (b0 + b1) / (1 - a):
/// the exact relation of a first-order lag's averages over successive steps (the difference
/// quotients) under commands held over each step and delayed by d steps,
/// with one delay d in log steps (0 .. max_delay) for both channels, each channel by least squares
/// or by its instrumental-variable refinement (unbiased where the measured rate is noisy). The
/// delay and the estimators are those whose fitted lag best predicts the rates over `horizon_s` (rolled out from each
/// row's measured rate under the logged commands), summed over the channels relative to their variances, on segments
/// held out from the fit (`folds` folds by segment, segments cut after 30 s; in-sample with one
/// unit), not
/// the one-step fit: one step of a slowly varying rate is predicted well by any pole near 1. A
/// channel whose a comes out below 0 has no lag the form expresses at this step: it is fitted
/// with a = 0 (the least squares under a >= 0), time constant 0. ok is false when fewer than 20
/// rows fit or a channel's a is 1 or more.
struct LagFit {
  Eigen::Vector2d gain = Eigen::Vector2d::Ones(), time_constant = Eigen::Vector2d::Zero(), r2 = Eigen::Vector2d::Zero(),
                  pole = Eigen::Vector2d::Zero();
  /// The chosen delay's rollout error on held-out segments per channel, MSE / the rate's variance.
  Eigen::Vector2d rollout_nmse = Eigen::Vector2d::Zero();
  /// Per channel: the instrumental-variable refinement of the least squares was chosen (it
  /// predicted the held-out rollouts better), else the least squares.
  bool refined[2] = {false, false};
  int delay_steps = 0;
  int horizon_steps = 0;  ///< rollout length in log steps
  double step = 0.0;      ///< h [s]
  std::size_t rows = 0, segments = 0;
  std::size_t command_changes = 0;  ///< between consecutive rows, in either channel
  bool heldout = false;             ///< the delay was chosen on held-out segments (or 30 s pieces of one)
  bool ok = false;
};
LagFit fit_first_order_lag(const std::vector<Example>& data, const std::vector<std::size_t>& segment,
                           const std::vector<double>& step, int max_delay = 5, double horizon_s = 3.0, int folds = 5);

}  // namespace dmpc
