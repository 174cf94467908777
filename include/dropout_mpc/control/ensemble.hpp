#pragma once
/// @file ensemble.hpp
/// What every controller of the ensemble family is set with and what one of its steps gives
/// (design.md §1 steps 1-5): the ensemble's settings, the warm starts, each solve's outcome and
/// the step's outcome. The controllers themselves are in controller.hpp's registry; the solves
/// they share are member_solves.hpp's.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/control/thread_pool.hpp"
#include "dropout_mpc/mpc/scenario.hpp"
#include "dropout_mpc/mpc/solver.hpp"

namespace dmpc {

/// Initial guesses of the solves of a step.
enum class WarmStart {
  Own,          ///< each solve's own previous solution shifted by one knot (the design)
  FullNetwork,  ///< members: the full network's solution of this step, which is solved first
  /// every solve: the full network's previous solution shifted by one knot, rolled out on the
  /// solve's own (masked) network in closed loop through that solution's box_ddp feedback gains
  /// (feedback_rollout). Members then start on the full network's state trajectory, not on its
  /// inputs. Needs box_ddp (SLSQP has no gains).
  Feedback,
};

/// ensemble.warm_start's names.
const std::vector<std::pair<std::string, WarmStart>>& warm_start_names();

/// The margin fractions a cautious solve tries after the full margins, in order.
inline constexpr double kMarginBackoff[] = {0.5, 0.0};

struct EnsembleSettings {
  int M = 10;
  double dropout_p = 0.2;
  double kappa = 1.0;
  double lambda = 0.7;
  double xi = 0.3;
  std::uint64_t seed = 0;
  int threads = 0;  ///< 0: all cores
  Vec2 initial_guess = Vec2(0.3, 0.3);
  WarmStart warm_start = WarmStart::Own;
  double period = 0.1;      ///< control period: horizon of the uncertainty prediction
  double cautious_k = 2.0;  ///< cautious_dropout_mpc: margin_k = cautious_k sigma_k
};

struct MemberOutcome {
  SolveStatus status = SolveStatus::Failed;
  double cost = NAN;
  double weight = 0.0;
  Vec2 u0 = Vec2::Zero();
  bool terminal_met = true;
  double terminal_violation = 0.0;
  double obstacle_violation = 0.0;
  double margin_scale = 1.0;           ///< cautious_dropout_mpc: the fraction of the margins this solve kept
  int evaluations = 0;                 ///< every try of a backed-off solve included
  std::vector<Vec3> horizon;           ///< predicted poses x_0..x_N, filled when requested
  std::vector<Vec2> horizon_velocity;  ///< a velocity-state rollout's (v_b, omega_b) at x_0..x_N, likewise
};

struct StepOutcome {
  Vec2 u = Vec2::Zero(), u_nn = Vec2::Zero(), u_ens = Vec2::Zero();
  MemberOutcome nn;
  std::vector<MemberOutcome> members;  ///< empty for neural MPC
  std::vector<Vec3> predicted;         ///< each member's next pose under u (MemberSolvesT::predict)
  Vec3 mean = Vec3::Constant(NAN), std = Vec3::Constant(NAN);
  /// A velocity-state controller's: the members' mean and std of the next (v_b, omega_b) (NaN for a
  /// kinematic one), and the velocity state this step solved from (its estimate from the poses,
  /// predicted over a declared delay).
  Vec2 mean_velocity = Vec2::Constant(NAN), std_velocity = Vec2::Constant(NAN);
  Vec2 velocity = Vec2::Constant(NAN);
  /// The pose this step solved from: the measured one, or its prediction over a declared delay.
  Vec3 solved_pose = Vec3::Constant(NAN);
  int voters = 0;
  /// cautious_dropout_mpc: the margins k sigma_k of knots 0..N used by this step's solves.
  std::vector<double> margins;
};

}  // namespace dmpc
