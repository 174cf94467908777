#include "dropout_mpc/control/member_solves.hpp"

#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/util/angles.hpp"

#include <cmath>

namespace dmpc {

namespace {

/// The poses (x, y, theta) of a rollout (the horizons that horizons.csv writes).
std::vector<Vec3> poses(const std::vector<Vec3>& xs) { return xs; }
std::vector<Vec3> poses(const std::vector<Vec5>& xs) {
  std::vector<Vec3> p(xs.size());
  for (std::size_t k = 0; k < xs.size(); ++k) p[k] = xs[k].head<3>();
  return p;
}

/// The velocity states (v_b, omega_b) of a rollout over (x, y, theta, v_b, omega_b); none for a
/// kinematic one.
std::vector<Vec2> velocities(const std::vector<Vec3>&) { return {}; }
std::vector<Vec2> velocities(const std::vector<Vec5>& xs) {
  std::vector<Vec2> v(xs.size());
  for (std::size_t k = 0; k < xs.size(); ++k) v[k] = xs[k].tail<2>();
  return v;
}

/// Each solve from its own previous solution, shifted (the design).
template <int NX>
class OwnWarmStart : public WarmStartPolicyT<NX> {
 public:
  const std::vector<double>& guess(int i, ShootingProblemT<NX>&, const std::vector<std::vector<double>>& warm,
                                   std::vector<double>& start) override {
    start = warm[i];
    return warm[i];
  }
};

/// The members start at this step's full-network solution: solve 0 first, its solution (warm[0]
/// after the shift, shifted back) seeds every member.
template <int NX>
class FullNetworkWarmStart final : public OwnWarmStart<NX> {
 public:
  explicit FullNetworkWarmStart(int N) : N_(N) {}
  bool solve_first() const override { return true; }
  void seed_members(const MemberOutcome& nn, std::vector<std::vector<double>>& warm) override {
    const int n = 2 * N_;
    for (std::size_t i = 1; i < warm.size(); ++i) {
      std::vector<double>& w = warm[i];
      w[0] = nn.u0[0];
      w[1] = nn.u0[1];
      for (int j = 2; j < n; ++j) w[j] = warm[0][j - 2];
    }
  }

 private:
  int N_;
};

/// Every solve from the full network's previous solution shifted, rolled out on the solve's own
/// (masked) network in closed loop through that solution's box_ddp feedback gains.
template <int NX>
class FeedbackWarmStart final : public WarmStartPolicyT<NX> {
 public:
  explicit FeedbackWarmStart(int N) : N_(N) {}
  void reset() override {
    ref_u_.clear();
    ref_x_.clear();
    next_ref_x_.clear();
    ref_K_.clear();
    next_ref_K_.clear();
  }
  void begin_step(const std::vector<std::vector<double>>& warm) override { ref_u_ = warm[0]; }
  const std::vector<double>& guess(int, ShootingProblemT<NX>& prob, const std::vector<std::vector<double>>&,
                                   std::vector<double>& start) override {
    feedback_rollout(prob, ref_u_, ref_x_, ref_K_, start);
    return ref_u_;  // the open-loop reference
  }
  void solved(int i, const ShootingProblemT<NX>& prob, const MemberSolverT<NX>& solver, SolveStatus status) override {
    if (i != 0) return;
    // The next step's reference: these states and gains shifted by one knot, like the inputs.
    // Without usable gains (a failed solve) the next guess is the open-loop shifted solution.
    const std::vector<VecN<NX>>& xs = prob.states();
    next_ref_x_.assign(xs.begin() + 1, xs.end());
    next_ref_K_.clear();
    const std::vector<MatN<2, NX>>* K = solver.feedback_gains();
    if (status_usable(status) && K && static_cast<int>(K->size()) == N_) {
      next_ref_K_.assign(K->begin() + 1, K->end());
      next_ref_K_.push_back(K->back());
    }
  }
  void end_step() override {
    std::swap(ref_x_, next_ref_x_);
    std::swap(ref_K_, next_ref_K_);
  }

 private:
  int N_;
  /// This step's reference (the full network's previous solution shifted: inputs, states, gains)
  /// and the one solve 0 makes for the next step.
  std::vector<double> ref_u_;
  std::vector<VecN<NX>> ref_x_, next_ref_x_;
  std::vector<MatN<2, NX>> ref_K_, next_ref_K_;
};

}  // namespace

template <int NX>
std::unique_ptr<WarmStartPolicyT<NX>> make_warm_start(WarmStart w, int N) {
  switch (w) {
    case WarmStart::FullNetwork:
      return std::make_unique<FullNetworkWarmStart<NX>>(N);
    case WarmStart::Feedback:
      return std::make_unique<FeedbackWarmStart<NX>>(N);
    case WarmStart::Own:
      break;
  }
  return std::make_unique<OwnWarmStart<NX>>();
}

Vec5 VelocityEstimate::state(const Vec3& x) {
  Vec5 s;
  s.head<3>() = x;
  s.tail<2>().setZero();
  if (have_) {
    const double c = std::cos(prev_[2]), sn = std::sin(prev_[2]);
    s[3] = (c * (x[0] - prev_[0]) + sn * (x[1] - prev_[1])) / period_;
    s[4] = wrap_angle(x[2] - prev_[2]) / period_;
  }
  prev_ = x;
  have_ = true;
  return s;
}

template <>
OcpT<3> layout_ocp<3>(const ControllerContext& c) {
  return c.mpc;
}
template <>
OcpT<5> layout_ocp<5>(const ControllerContext& c) {
  return velocity_ocp(c.mpc, c.P_velocity);
}
template <>
Vec3 layout_goal<3>(const ControllerContext& c) {
  return c.goal;
}
template <>
Vec5 layout_goal<5>(const ControllerContext& c) {
  return OcpT<5>::padded(c.goal, c.goal_velocity);
}

template <int NX>
MemberSolvesT<NX>::MemberSolvesT(const Mlp& mlp, const OcpT<NX>& ocp, const SolverOptions& solver,
                                 const EnsembleSettings& ens, const VecX& x_ref, const ModelFactory& prediction_model)
    : mlp_(mlp),
      mpc_(ocp),
      ens_(ens),
      pool_(ens.threads),
      masks_(ens.M + 1),
      warm_(ens.M + 1),
      start_(ens.M + 1),
      solution_(ens.M + 1) {
  for (int w = 0; w < pool_.size(); ++w) {
    solvers_.push_back(
        make_member_solver<NX>(mpc_, solver, prediction_model ? prediction_model() : network_dynamics<NX>(mlp_)));
    solvers_.back()->problem().set_reference(x_ref);
  }
  for (int i = 1; i <= ens_.M; ++i) init_mask(mlp_, masks_[i]);
  predictor_ = network_dynamics<NX>(mlp_);
  warm_start_ = make_warm_start<NX>(ens_.warm_start, mpc_.N);
  reset();
}

template <int NX>
void MemberSolvesT<NX>::reset() {
  for (auto& w : warm_) {
    w.resize(2 * mpc_.N);
    for (int k = 0; k < mpc_.N; ++k) {
      w[2 * k] = ens_.initial_guess[0];
      w[2 * k + 1] = ens_.initial_guess[1];
    }
  }
  last_solves_ = 0;
  u_prev_ = Vec2::Zero();
  warm_start_->reset();
}

template <int NX>
void MemberSolvesT<NX>::draw_masks(long long step) {
  for (int i = 1; i <= ens_.M; ++i) {
    Rng rng(ens_.seed, static_cast<std::uint64_t>(Stream::DropoutMask), static_cast<std::uint64_t>(step),
            static_cast<std::uint64_t>(i));
    draw_mask(mlp_, ens_.dropout_p, rng, masks_[i]);
  }
}

template <int NX>
void MemberSolvesT<NX>::shift_into(int i, const std::vector<double>& u) {
  auto& w = warm_[i];
  const int n = 2 * mpc_.N;
  for (int j = 0; j + 2 < n; ++j) w[j] = u[j + 2];
  w[n - 2] = u[n - 2];
  w[n - 1] = u[n - 1];
}

template <int NX>
const std::vector<double>& MemberSolvesT<NX>::begin_own_solve() {
  last_solves_ = 1;
  start_[0] = warm_[0];
  return start_[0];
}

template <int NX>
void MemberSolvesT<NX>::end_own_solve(const std::vector<double>& u) {
  solution_[0] = u;
  shift_into(0, u);
}

template <int NX>
std::vector<double> MemberSolvesT<NX>::member_spread(const VecX& x) {
  const int N = mpc_.N;
  std::vector<std::vector<Vec2>> pos(N + 1, std::vector<Vec2>(ens_.M));
  const std::vector<double>& u = warm_[0];
  for (int i = 1; i <= ens_.M; ++i) {
    predictor_->set_mask(&masks_[i]);
    VecX xk = x;
    pos[0][i - 1] = xk.template head<2>();
    for (int k = 0; k < N; ++k) {
      xk = predictor_->step(mpc_.integrator, mpc_.dt, xk, Vec2(u[2 * k], u[2 * k + 1]), nullptr, nullptr);
      pos[k + 1][i - 1] = xk.template head<2>();
    }
  }
  std::vector<double> s(N + 1);
  for (int k = 0; k <= N; ++k) s[k] = position_spread(pos[k]);
  return s;
}

template <int NX>
MemberOutcome MemberSolvesT<NX>::solve_one(int i, int worker, const VecX& x, bool keep_horizon,
                                           const std::vector<double>* margins) {
  MemberSolverT<NX>& solver = *solvers_[worker];
  ShootingProblemT<NX>& prob = solver.problem();
  prob.set_mask(i == 0 ? nullptr : &masks_[i]);
  prob.set_initial_state(x);
  prob.set_previous_input(u_prev_);
  std::vector<double>& start = start_[i];
  const std::vector<double>& fallback = warm_start_->guess(i, prob, warm_, start);
  // Cautious margins back off when infeasible (below): that is their way out, so no restarts.
  solver.set_infeasible_restarts(margins == nullptr);
  SolveResult r = solver.solve(start, fallback);
  MemberOutcome o;
  if (margins && r.obstacle_violation > mpc_.obstacle_tol) {
    // Back off the margins until this solve's problem is feasible (or they are gone).
    std::vector<double> scaled(margins->size());
    int evaluations = r.evaluations;
    for (const double scale : kMarginBackoff) {
      for (std::size_t k = 0; k < scaled.size(); ++k) scaled[k] = scale * (*margins)[k];
      prob.set_margins(scaled);
      r = solver.solve(start, fallback);
      evaluations += r.evaluations;
      o.margin_scale = scale;
      if (r.obstacle_violation <= mpc_.obstacle_tol) break;
    }
    r.evaluations = evaluations;
    prob.set_margins(*margins);  // the next solve on this worker starts from the full margins
    std::vector<double> z(prob.n());
    prob.to_decision(r.u.data(), z.data());
    prob.cost(z.data(), nullptr);  // problem().states() is again the rollout of r.u
  }
  o.status = r.status;
  o.cost = r.cost;
  o.u0 = Vec2(r.u[0], r.u[1]);
  o.terminal_met = r.terminal_met;
  o.terminal_violation = r.terminal_violation;
  o.obstacle_violation = r.obstacle_violation;
  o.evaluations = r.evaluations;
  solution_[i] = r.u;  // reuses the buffer's capacity after the first step
  if (keep_horizon) {  // the rollout of r.u (see MemberSolver::solve)
    o.horizon = poses(prob.states());
    o.horizon_velocity = velocities(prob.states());
  }
  // Warm start of the next step: this solution shifted by one knot, the last knot repeated.
  shift_into(i, r.u);
  warm_start_->solved(i, prob, solver, r.status);
  return o;
}

template <int NX>
std::vector<MemberOutcome> MemberSolvesT<NX>::solve(int n, const VecX& x, bool keep_horizons,
                                                    const std::vector<double>* margins) {
  if (margins)
    for (auto& solver : solvers_) solver->problem().set_margins(*margins);
  std::vector<MemberOutcome> outcomes(n);
  last_solves_ = n;
  warm_start_->begin_step(warm_);
  if (warm_start_->solve_first() && n > 1) {
    outcomes[0] = solve_one(0, 0, x, keep_horizons, margins);
    warm_start_->seed_members(outcomes[0], warm_);
    pool_.parallel_for(n - 1, [&](int task, int worker) {
      outcomes[task + 1] = solve_one(task + 1, worker, x, keep_horizons, margins);
    });
  } else {
    pool_.parallel_for(
        n, [&](int task, int worker) { outcomes[task] = solve_one(task, worker, x, keep_horizons, margins); });
  }
  warm_start_->end_step();
  return outcomes;
}

template <int NX>
void MemberSolvesT<NX>::predict(const VecX& x, const Vec2& u, StepOutcome& out) {
  const int M = ens_.M;
  // A velocity-state network is a map at its sample period T: one Euler step of T is that map
  // (VelocityNetworkDynamics), where RK4 would integrate its relaxation, another model.
  const Integrator integ = NX == 3 ? Integrator::RK4 : Integrator::Euler;
  out.predicted.resize(M);
  std::vector<Vec2> vel(NX == 5 ? M : 0);
  for (int i = 1; i <= M; ++i) {
    predictor_->set_mask(&masks_[i]);
    const VecX next = predictor_->step(integ, ens_.period, x, u, nullptr, nullptr);
    out.predicted[i - 1] = next.template head<3>();
    if constexpr (NX == 5) vel[i - 1] = next.template tail<2>();
  }
  mean_and_std(out.predicted, out.mean, out.std);
  if constexpr (NX == 5) mean_and_std(vel, out.mean_velocity, out.std_velocity);
}

template class MemberSolvesT<3>;
template class MemberSolvesT<5>;

}  // namespace dmpc

namespace dmpc {

const std::vector<std::pair<std::string, WarmStart>>& warm_start_names() {
  static const std::vector<std::pair<std::string, WarmStart>> n = {
      {"own", WarmStart::Own}, {"full_network", WarmStart::FullNetwork}, {"feedback", WarmStart::Feedback}};
  return n;
}

}  // namespace dmpc
