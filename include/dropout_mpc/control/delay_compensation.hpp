#pragma once
/// @file delay_compensation.hpp
/// The prediction over a declared actuation delay of n control periods (the run key
/// control.delay), as a real deployment must make it: a command sent at step k acts from step
/// k + n, so the state it acts on is not the measured x_k but x_{k+n}. Each step predicts that
/// state with the controller's own nominal model (the full network, or the plant's model for a
/// controller on it) from x_k under the n commands already sent and not yet acting, oldest first
/// (zero before the first, as the plant's delay line is at rest), one mpc.integrator step of one
/// control period each. Every network controller (MemberSolvesControllerT) solves from it, in
/// either layout: over (x, y, theta), or over (x, y, theta, v_b, omega_b) from the velocity
/// state estimated from the measured poses. Its outcome's predicted next state is therefore of
/// x_{k+n+1}; the closed loop scores it against that state.
#include <deque>
#include <memory>

#include "dropout_mpc/mpc/dynamics.hpp"

namespace dmpc {

template <int NX>
class DelayPredictionT {
 public:
  DelayPredictionT(std::unique_ptr<DynamicsT<NX>> model, Integrator integ, double period, int delay_steps);
  /// The prediction of x_{k+n} from the measured state x_k.
  VecN<NX> predict(const VecN<NX>& x);
  /// This step's command, which acts after the n in flight.
  void sent(const Vec2& u);
  /// At rest: the n commands in flight are zero.
  void reset();

 private:
  std::unique_ptr<DynamicsT<NX>> model_;
  Integrator integ_;
  double period_;
  int n_;
  std::deque<Vec2> sent_;  ///< the commands sent and not yet acting, oldest first
};

extern template class DelayPredictionT<3>;
extern template class DelayPredictionT<5>;

}  // namespace dmpc
