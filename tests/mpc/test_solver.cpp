#include <gtest/gtest.h>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/solver.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

const Mlp& shipped() { return test::shipped_model(); }

using test::constant_guess;

// The parking problem at its start: at rest in the origin, goal (0, 1, 0).
void parking_from_rest(SlsqpSolver& solver) {
  solver.problem().set_initial_state(Vec3::Zero());
  solver.problem().set_reference(Vec3(0, 1, 0));
}

TEST(Solver, ParkingFromRestReachesABoundConstrainedStationaryPoint) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  SlsqpSolver solver(s, s.solver.slsqp, shipped());
  parking_from_rest(solver);
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const double J0 = solver.problem().cost(guess.data(), nullptr);
  const SolveResult r = solver.solve(guess, guess);
  EXPECT_TRUE(status_usable(r.status)) << status_name(r.status);
  EXPECT_LT(r.cost, 0.8 * J0) << status_name(r.status) << " evals " << r.evaluations;
  // First-order optimality for a box: the projected gradient vanishes (relative to the start).
  std::vector<double> g0(2 * s.N), g(2 * s.N);
  solver.problem().cost(guess.data(), g0.data());
  std::vector<double> u = r.u;
  solver.problem().cost(u.data(), g.data());
  double g0max = 0.0, proj = 0.0;
  for (int i = 0; i < 2 * s.N; ++i) {
    g0max = std::max(g0max, std::abs(g0[i]));
    const double lo = i % 2 ? s.u_min[1] : s.u_min[0], hi = i % 2 ? s.u_max[1] : s.u_max[0];
    double pg = g[i];
    if (u[i] <= lo + 1e-9) pg = std::min(0.0, pg);  // at the lower bound only a negative slope counts
    if (u[i] >= hi - 1e-9) pg = std::max(0.0, pg);
    proj = std::max(proj, std::abs(pg));
  }
  EXPECT_LT(proj, 1e-3 * g0max) << "projected gradient " << proj << " vs initial " << g0max;
  for (int k = 0; k < s.N; ++k) {
    EXPECT_GE(r.u[2 * k], s.u_min[0]);
    EXPECT_LE(r.u[2 * k], s.u_max[0]);
    EXPECT_GE(r.u[2 * k + 1], s.u_min[1]);
    EXPECT_LE(r.u[2 * k + 1], s.u_max[1]);
  }
  EXPECT_GT(r.evaluations, 1);
}

TEST(Solver, ABudgetOfFifteenEvaluationsStopsWithAUsableDescent) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.solver.slsqp.maxeval = 15;  // the shipped run configs' budget
  SlsqpSolver solver(s, s.solver.slsqp, shipped());
  parking_from_rest(solver);
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const double J0 = solver.problem().cost(guess.data(), nullptr);
  const SolveResult r = solver.solve(guess, guess);
  // A cold start needs ~90 evaluations to converge: the budget ends it, with SLSQP's iterate.
  EXPECT_EQ(r.status, SolveStatus::MaxEval);
  EXPECT_TRUE(status_usable(r.status));
  EXPECT_EQ(r.evaluations, 15);
  EXPECT_LT(r.cost, 0.9 * J0);
  // Solving again from that iterate (the closed loop's warm start) keeps descending.
  const SolveResult r2 = solver.solve(r.u, r.u);
  EXPECT_LT(r2.cost, r.cost);
}

TEST(Solver, TerminalEqualityIsCheckedIndependently) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.terminal = TerminalConstraint::Equality;
  s.solver.slsqp.maxeval = 500;
  SlsqpSolver solver(s, s.solver.slsqp, shipped());
  solver.problem().set_initial_state(Vec3(0, 0.8, 0));
  solver.problem().set_reference(Vec3(0, 1, 0));
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const SolveResult r = solver.solve(guess, guess);
  // Whatever SLSQP says, terminal_met is the recomputed violation against the tolerance.
  EXPECT_EQ(r.terminal_met, r.terminal_violation <= s.terminal_tol);
  std::vector<double> u = r.u;
  EXPECT_NEAR(solver.problem().terminal_violation(u.data()), r.terminal_violation, 1e-15);
}

TEST(Solver, OverflowingNetworkGivesAFiniteFallbackAndNonFiniteStatus) {
  Mlp m = shipped();
  m.layers[1].W *= 1e306;  // outputs overflow to +-inf
  MpcSettings s = test::unblocked_slsqp_nlp();
  SlsqpSolver solver(s, s.solver.slsqp, m);
  parking_from_rest(solver);
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const auto fallback = constant_guess(s.N, 0.1, -0.2);
  const SolveResult r = solver.solve(guess, fallback);
  EXPECT_EQ(r.status, SolveStatus::NonFinite);
  EXPECT_FALSE(status_usable(r.status));
  for (double v : r.u) EXPECT_TRUE(std::isfinite(v));
  EXPECT_EQ(r.u, fallback);
}

TEST(Solver, TinyTimeLimitStillReturnsAFiniteIterate) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.solver.slsqp.maxtime = 1e-9;
  SlsqpSolver solver(s, s.solver.slsqp, shipped());
  parking_from_rest(solver);
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const SolveResult r = solver.solve(guess, guess);
  EXPECT_EQ(r.status, SolveStatus::MaxTime) << status_name(r.status);
  for (double v : r.u) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(std::isfinite(r.cost));
}

TEST(Solver, AnNloptExceptionGivesTheFallbackAndStatusFailed) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.u_min = Vec2(1.0, 1.0);  // lower above upper: NLopt refuses the problem (invalid_argument)
  s.u_max = Vec2(-1.0, -1.0);
  SlsqpSolver solver(s, s.solver.slsqp, shipped());
  parking_from_rest(solver);
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const SolveResult r = solver.solve(guess, guess);
  EXPECT_EQ(r.status, SolveStatus::Failed);
  EXPECT_FALSE(r.message.empty());
  for (double v : r.u) EXPECT_TRUE(std::isfinite(v));
}

TEST(Solver, ReusingOneSolverGivesTheSameAnswerAsAFreshOne) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  SlsqpSolver a(s, s.solver.slsqp, shipped()), b(s, s.solver.slsqp, shipped());
  for (auto* sv : {&a, &b}) sv->problem().set_reference(Vec3(1, 2, 0.78));
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  a.problem().set_initial_state(Vec3(0.5, 0.5, 0.3));
  a.solve(guess, guess);  // a has solved something else before
  a.problem().set_initial_state(Vec3::Zero());
  b.problem().set_initial_state(Vec3::Zero());
  EXPECT_EQ(a.solve(guess, guess).u, b.solve(guess, guess).u);
}

}  // namespace
}  // namespace dmpc
