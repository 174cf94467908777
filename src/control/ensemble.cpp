#include "dropout_mpc/control/ensemble.hpp"

#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"

#include <stdexcept>

namespace dmpc {

ControllerKind controller_kind(const std::string& name) {
  if (name == "neural_mpc") return ControllerKind::Neural;
  if (name == "dropout_mpc") return ControllerKind::Dropout;
  if (name == "oracle_mpc") return ControllerKind::Oracle;
  if (name == "cautious_dropout_mpc") return ControllerKind::CautiousDropout;
  if (name == "scenario_mpc") return ControllerKind::Scenario;
  throw std::logic_error("not a controller: " + name);
}

EnsembleController::EnsembleController(const Mlp& mlp, const MpcSettings& mpc, const EnsembleSettings& ens,
                                       const Vec3& x_ref, const ModelFactory& prediction_model)
    : mlp_(mlp), mpc_(mpc), ens_(ens), x_ref_(x_ref), pool_(ens.threads), masks_(ens.M + 1), warm_(ens.M + 1), start_(ens.M + 1),
      solution_(ens.M + 1) {
  for (int w = 0; w < pool_.size(); ++w) {
    if (prediction_model)
      solvers_.push_back(make_member_solver(mpc_, prediction_model()));
    else
      solvers_.push_back(make_member_solver(mpc_, mlp_));
    solvers_.back()->problem().set_reference(x_ref_);
  }
  for (int i = 1; i <= ens_.M; ++i) init_mask(mlp_, masks_[i]);
  // The first guess breaks the stationary point u = 0 of the parking problem (DESIGN.md §1).
  for (auto& w : warm_) {
    w.resize(2 * mpc_.N);
    for (int k = 0; k < mpc_.N; ++k) {
      w[2 * k] = ens_.initial_guess[0];
      w[2 * k + 1] = ens_.initial_guess[1];
    }
  }
  predictor_ = std::make_unique<NetworkDynamics>(mlp_);
  if (ens_.controller == ControllerKind::Scenario) {
    // SLSQP over all members at once: the unblocked NLP unless SLSQP is the configured method.
    scenario_ = std::make_unique<ScenarioSolver>(mpc_, mlp_, ens_.M);
    for (int i = 0; i < scenario_->members(); ++i) scenario_->problem(i).set_reference(x_ref_);
  }
}

void EnsembleController::shift_into(int i, const std::vector<double>& u) {
  auto& w = warm_[i];
  const int n = 2 * mpc_.N;
  for (int j = 0; j + 2 < n; ++j) w[j] = u[j + 2];
  w[n - 2] = u[n - 2];
  w[n - 1] = u[n - 1];
}

std::vector<double> EnsembleController::cautious_margins(const Vec3& x) {
  const int N = mpc_.N;
  std::vector<std::vector<Vec2>> pos(N + 1, std::vector<Vec2>(ens_.M));
  const std::vector<double>& u = warm_[0];
  for (int i = 1; i <= ens_.M; ++i) {
    predictor_->set_mask(&masks_[i]);
    Vec3 xk = x;
    pos[0][i - 1] = xk.head<2>();
    for (int k = 0; k < N; ++k) {
      xk = predictor_->step(mpc_.integrator, mpc_.dt, xk, Vec2(u[2 * k], u[2 * k + 1]), nullptr, nullptr);
      pos[k + 1][i - 1] = xk.head<2>();
    }
  }
  std::vector<double> m(N + 1);
  for (int k = 0; k <= N; ++k) m[k] = ens_.cautious_k * position_spread(pos[k]);
  return m;
}

MemberOutcome EnsembleController::solve_one(int i, int worker, const Vec3& x, bool keep_horizon) {
  MemberSolver& solver = *solvers_[worker];
  ShootingProblem& prob = solver.problem();
  prob.set_mask(i == 0 ? nullptr : &masks_[i]);
  prob.set_initial_state(x);
  std::vector<double>& start = start_[i];
  const bool feedback = ens_.warm_start == WarmStart::Feedback;
  if (feedback)
    feedback_rollout(prob, ref_u_, ref_x_, ref_K_, start);
  else
    start = warm_[i];
  // Fallback: the plain shifted solution (for feedback, the open-loop reference).
  const std::vector<double>& fallback = feedback ? ref_u_ : warm_[i];
  SolveResult r = solver.solve(start, fallback);
  MemberOutcome o;
  if (!margins_.empty() && r.obstacle_violation > mpc_.obstacle_tol) {
    // Cautious: back off the margins until this solve's problem is feasible (or they are gone).
    std::vector<double> scaled(margins_.size());
    int evaluations = r.evaluations;
    for (const double scale : kMarginBackoff) {
      for (std::size_t k = 0; k < scaled.size(); ++k) scaled[k] = scale * margins_[k];
      prob.set_margins(scaled);
      r = solver.solve(start, fallback);
      evaluations += r.evaluations;
      o.margin_scale = scale;
      if (r.obstacle_violation <= mpc_.obstacle_tol) break;
    }
    r.evaluations = evaluations;
    prob.set_margins(margins_);  // the next solve on this worker starts from the full margins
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
  if (keep_horizon) o.horizon = prob.states();  // the rollout of r.u (see MemberSolver::solve)
  // Warm start of the next step: this solution shifted by one knot, the last knot repeated.
  shift_into(i, r.u);
  if (feedback && i == 0) {
    // The next step's reference: these states and gains shifted by one knot, like the inputs.
    // Without usable gains (a failed solve) the next guess is the open-loop shifted solution.
    const std::vector<Vec3>& xs = prob.states();
    next_ref_x_.assign(xs.begin() + 1, xs.end());
    next_ref_K_.clear();
    const std::vector<Mat23>* K = solver.feedback_gains();
    if (status_usable(r.status) && K && static_cast<int>(K->size()) == mpc_.N) {
      next_ref_K_.assign(K->begin() + 1, K->end());
      next_ref_K_.push_back(K->back());
    }
  }
  return o;
}

StepOutcome EnsembleController::step(long long step, const Vec3& x, bool keep_horizons) {
  StepOutcome out;
  const int M = ens_.M;
  // New masks every step, each a function of (seed, step, member) only.
  for (int i = 1; i <= M; ++i) {
    Rng rng(ens_.seed, static_cast<std::uint64_t>(Stream::DropoutMask), static_cast<std::uint64_t>(step),
            static_cast<std::uint64_t>(i));
    draw_mask(mlp_, ens_.dropout_p, rng, masks_[i]);
  }
  if (ens_.controller == ControllerKind::Scenario) {
    // One solve over all members' rollouts; its first input is applied.
    for (int i = 0; i < scenario_->members(); ++i) scenario_->problem(i).set_mask(M > 0 ? &masks_[i + 1] : nullptr);
    scenario_->set_initial_state(x);
    start_[0] = warm_[0];
    const SolveResult r = scenario_->solve(start_[0], warm_[0]);
    MemberOutcome& o = out.nn;
    o.status = r.status;
    o.cost = r.cost;
    o.u0 = Vec2(r.u[0], r.u[1]);
    o.obstacle_violation = r.obstacle_violation;
    o.evaluations = r.evaluations;
    if (keep_horizons) o.horizon = scenario_->problem(0).states();
    solution_[0] = r.u;
    shift_into(0, r.u);
    out.u_nn = out.u_ens = o.u0;
    out.u = o.u0.cwiseMax(mpc_.u_min).cwiseMin(mpc_.u_max);
  } else {
    solve_step(step, x, keep_horizons, out);
  }
  // Uncertainty of the next state: each member's network, RK4 over one control period under u.
  out.predicted.resize(M);
  for (int i = 1; i <= M; ++i) {
    predictor_->set_mask(&masks_[i]);
    out.predicted[i - 1] = predictor_->step(Integrator::RK4, ens_.period, x, out.u, nullptr, nullptr);
  }
  mean_and_std(out.predicted, out.mean, out.std);
  return out;
}

void EnsembleController::solve_step(long long /*step*/, const Vec3& x, bool keep_horizons, StepOutcome& out) {
  const int M = ens_.M;
  if (ens_.controller == ControllerKind::CautiousDropout && !mpc_.obstacles.empty()) {
    out.margins = margins_ = cautious_margins(x);
    for (auto& solver : solvers_) solver->problem().set_margins(out.margins);
  }
  // Dropout MPC and its cautious form solve their members (with M = 0 they are neural MPC).
  const bool members =
      (ens_.controller == ControllerKind::Dropout || ens_.controller == ControllerKind::CautiousDropout) && M > 0;
  const int n_solves = members ? M + 1 : 1;
  std::vector<MemberOutcome> outcomes(n_solves);
  if (ens_.warm_start == WarmStart::Feedback) ref_u_ = warm_[0];  // solve 0 overwrites warm_[0]
  if (ens_.warm_start == WarmStart::FullNetwork && n_solves > 1) {
    // The full network first; its solution (warm_[0] after the shift, shifted back) starts every member.
    outcomes[0] = solve_one(0, 0, x, keep_horizons);
    const int n = 2 * mpc_.N;
    for (int i = 1; i <= M; ++i) {
      std::vector<double>& w = warm_[i];
      w[0] = outcomes[0].u0[0];
      w[1] = outcomes[0].u0[1];
      for (int j = 2; j < n; ++j) w[j] = warm_[0][j - 2];
    }
    pool_.parallel_for(n_solves - 1, [&](int task, int worker) {
      outcomes[task + 1] = solve_one(task + 1, worker, x, keep_horizons);
    });
  } else {
    pool_.parallel_for(n_solves, [&](int task, int worker) { outcomes[task] = solve_one(task, worker, x, keep_horizons); });
  }
  if (ens_.warm_start == WarmStart::Feedback) {
    std::swap(ref_x_, next_ref_x_);
    std::swap(ref_K_, next_ref_K_);
  }
  out.nn = outcomes[0];
  out.u_nn = out.nn.u0;
  if (members) {
    std::vector<double> costs(M);
    std::vector<bool> usable(M);
    std::vector<Vec2> u0(M);
    for (int i = 0; i < M; ++i) {
      costs[i] = outcomes[i + 1].cost;
      usable[i] = status_usable(outcomes[i + 1].status);
      u0[i] = outcomes[i + 1].u0;
    }
    const Vote v = vote(costs, usable, u0, ens_.kappa, out.u_nn);
    for (int i = 0; i < M; ++i) outcomes[i + 1].weight = v.weights[i];
    out.u_ens = v.u_ens;
    out.voters = v.voters;
    out.u = blend(out.u_nn, out.u_ens, ens_.lambda, ens_.xi, mpc_.u_min, mpc_.u_max);
    out.members.assign(outcomes.begin() + 1, outcomes.end());
  } else {
    out.u_ens = out.u_nn;
    out.u = out.u_nn.cwiseMax(mpc_.u_min).cwiseMin(mpc_.u_max);
  }
}

}  // namespace dmpc
