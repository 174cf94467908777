#pragma once
/// @file delay_compensation.hpp
/// A controller that compensates a declared actuation delay of n control periods (the run key
/// control.delay), as a real deployment must: a command sent at step k acts from step k + n, so
/// the state it acts on is not the measured x_k but x_{k+n}. Each step predicts that state with
/// the controller's own nominal model (the full network, or the plant's model for a controller
/// on it) from x_k under the n commands already sent and not yet acting, oldest first (zero before
/// the first, as the plant's delay line is at rest), one integrator step of one control period
/// each; the wrapped controller then solves from the prediction. Its outcome's predicted next
/// state is therefore of x_{k+n+1}; the closed loop scores it against that state.
#include <deque>
#include <memory>

#include "dropout_mpc/control/controller.hpp"

namespace dmpc {

class DelayCompensated final : public Controller {
 public:
  DelayCompensated(std::unique_ptr<Controller> inner, std::unique_ptr<Dynamics> model, Integrator integ, double period,
                   int delay_steps);
  StepOutcome step(long long step, const Vec3& x, bool keep_horizons) override;
  void reset() override;
  int threads() const override { return inner_->threads(); }
  const SolveTrace* trace() const override { return inner_->trace(); }
  /// The state the last step solved from: the prediction of x_{k+n}.
  const Vec3& solved_from() const { return solved_from_; }

 private:
  std::unique_ptr<Controller> inner_;
  std::unique_ptr<Dynamics> model_;
  Integrator integ_;
  double period_;
  int n_;
  std::deque<Vec2> sent_;  ///< the commands sent and not yet acting, oldest first
  Vec3 solved_from_ = Vec3::Constant(NAN);
};

}  // namespace dmpc
