// The input-rate terms (ocp.hpp: R_delta, du_max) in both solvers: the cost's gradient and the
// rate rows against central differences, box_ddp's pass over (x, u_{k-1}) exact on a
// linear-quadratic problem (and a wrong term caught), its slope the forward pass's derivative,
// and both solvers on the same NLP keeping the limits.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/mpc/kkt.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using test::constant_guess;

Mlp kinematics_mlp(const std::vector<int>& widths, std::uint64_t seed) {
  Mlp m = test::random_mlp(widths, Activation::Sigmoid, 0.2, seed);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  return m;
}

Ocp rate_ocp() {
  Ocp s;
  s.N = 12;
  s.R_delta = Vec2(0.8, 0.3);
  s.du_max = Vec2(2.0, INFINITY);  // a limit on v only: rows for v alone
  return s;
}

TEST(RateTerms, CostGradientAndRateRowsMatchCentralDifferences) {
  const Mlp mlp = kinematics_mlp({5, 30, 3}, 41);
  for (const MoveBlocking blocking : {MoveBlocking{}, MoveBlocking{4, 3}}) {
    const Ocp s = rate_ocp();
    ShootingProblem prob(s, mlp, blocking);
    prob.set_initial_state(Vec3(0.1, -0.2, 0.4));
    prob.set_reference(Vec3(0.5, 1.0, 0.3));
    prob.set_previous_input(Vec2(0.4, -0.7));
    const int n = prob.n();
    Rng rng(5);
    for (int trial = 0; trial < 4; ++trial) {
      Eigen::VectorXd z(n), g(n);
      for (int i = 0; i < n; ++i) z[i] = rng.uniform(-1, 1);
      prob.cost(z.data(), g.data());
      auto J = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd::Constant(1, prob.cost(zz.data(), nullptr)); };
      const Eigen::MatrixXd g_fd = test::fd_jacobian(J, z);
      EXPECT_LT(test::jacobian_error(g.transpose(), g_fd), 1e-6) << trial;
      // The same check sees the rate term: the gradient without it is refused.
      Ocp off = s;
      off.R_delta.setZero();
      ShootingProblem plain(off, mlp, blocking);
      plain.set_initial_state(Vec3(0.1, -0.2, 0.4));
      plain.set_reference(Vec3(0.5, 1.0, 0.3));
      Eigen::VectorXd g0(n);
      plain.cost(z.data(), g0.data());
      EXPECT_GT(test::jacobian_error(g0.transpose(), g_fd), 1e-3) << trial;
      // Rate rows: one pair per block for v.
      const int m = prob.n_rate_rows();
      ASSERT_EQ(m, 2 * n / 2);
      Eigen::VectorXd c(m);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jac(m, n);
      prob.rate_constraints(z.data(), c.data(), jac.data());
      auto C = [&](const Eigen::VectorXd& zz) {
        Eigen::VectorXd out(m);
        prob.rate_constraints(zz.data(), out.data(), nullptr);
        return out;
      };
      EXPECT_LT(test::jacobian_error(jac, test::fd_jacobian(C, z)), 1e-9);
      // By hand: the first block's v against u_{-1} = 0.4, w = 2.0 x dt 0.1 = 0.2.
      EXPECT_DOUBLE_EQ(c[0], (z[0] - 0.4) - 0.2);
      EXPECT_DOUBLE_EQ(c[1], -(z[0] - 0.4) - 0.2);
      EXPECT_DOUBLE_EQ(c[2], (z[2] - z[0]) - 0.2);
    }
  }
}

// A linear network and no binding bound: the rate cost keeps the NLP quadratic, so one pass of
// the augmented DDP lands on the minimum and predicts the decrease exactly; a pass with a wrong
// rate weight does neither.
TEST(RateTerms, OneAugmentedPassSolvesALinearQuadraticProblemAndAWrongRateTermIsCaught) {
  Mlp mlp = kinematics_mlp({5, 3}, 7);
  mlp.dropout_sites.clear();
  Ocp s;
  s.N = 10;
  s.P = Mat3(Vec3(30, 40, 5).asDiagonal());
  s.u_min = Vec2(-50, -50);
  s.u_max = Vec2(50, 50);
  s.R_delta = Vec2(2.0, 0.5);
  ShootingProblem p(s, mlp);
  p.set_initial_state(Vec3(0.2, -0.1, 0.3));
  p.set_reference(Vec3(0.5, 1.0, 0.2));
  p.set_previous_input(Vec2(-0.3, 0.6));
  const int N = s.N;
  std::vector<double> u = constant_guess(N, 0.3, -0.2), g(2 * N);
  const double J = p.cost(u.data(), g.data());
  DdpStateCost lc;
  ddp_state_cost(p, lc);
  const std::vector<Vec3> xs = p.states();
  const std::vector<Mat3> A = p.A();
  const std::vector<Mat32> B = p.B();
  double gmax0 = 0.0;
  for (double v : g) gmax0 = std::max(gmax0, std::abs(v));
  auto step = [&](const ShootingProblem& model, double& J_new, double& predicted) {
    DdpGains gains;
    gains.resize(N);
    gains.rate = true;
    EXPECT_TRUE(ddp_backward_pass_rate(lc, u.data(), model, 0.0, gains));
    Vec3 x = xs[0];
    Vec2 p_new = p.previous_input(), p_old = p_new;
    std::vector<double> u_new(2 * N), g_new(2 * N);
    for (int k = 0; k < N; ++k) {
      const Vec2 uk(u[2 * k], u[2 * k + 1]);
      const Vec2 un = uk + gains.k[k] + gains.K[k] * (x - xs[k]) + gains.Kp[k] * (p_new - p_old);
      u_new[2 * k] = un[0];
      u_new[2 * k + 1] = un[1];
      p_old = uk;
      p_new = un;
      x = p.dynamics().step(s.integrator, s.dt, x, un, nullptr, nullptr);
    }
    predicted = gains.d1 + gains.d2;
    J_new = p.cost(u_new.data(), g_new.data());
    double gmax = 0.0;
    for (double v : g_new) gmax = std::max(gmax, std::abs(v));
    return gmax;
  };
  double J_new, predicted;
  EXPECT_LT(step(p, J_new, predicted), 1e-9 * gmax0);
  EXPECT_NEAR(J_new - J, predicted, 1e-9 * J);
  // The pass's model with the rate weight 10 % off on v (the same rollout: p's A and B).
  Ocp wrong = s;
  wrong.R_delta[0] *= 1.1;
  ShootingProblem q(wrong, mlp);
  q.set_initial_state(p.initial_state());
  q.set_reference(Vec3(0.5, 1.0, 0.2));
  q.set_previous_input(p.previous_input());
  std::vector<double> gq(2 * N);
  q.cost(u.data(), gq.data());  // its cached rollout: the same A, B
  EXPECT_GT(step(q, J_new, predicted), 1e-6 * gmax0);
  EXPECT_GT(std::abs((J_new - J) - predicted), 1e-6 * J);
}

// Without rate terms the augmented pass is the plain one: the same step and gains, and no gain
// on the previous input.
TEST(RateTerms, TheAugmentedPassWithoutRateTermsIsThePlainPass) {
  const Mlp& m = test::shipped_model();
  Ocp s;
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  ShootingProblem p(s, m);
  p.set_initial_state(Vec3(0.1, 0.2, 0.3));
  p.set_reference(Vec3(0, 1, 0));
  std::vector<double> u = constant_guess(s.N, 0.3, 0.3), g(2 * s.N);
  p.cost(u.data(), g.data());
  DdpStateCost lc;
  ddp_state_cost(p, lc);
  DdpGains a, b;
  a.resize(s.N);
  b.resize(s.N);
  ASSERT_TRUE(ddp_backward_pass(lc, u.data(), p.A(), p.B(), s.R, s.u_min, s.u_max, 1e-6, a));
  ASSERT_TRUE(ddp_backward_pass_rate(lc, u.data(), p, 1e-6, b));
  for (int k = 0; k < s.N; ++k) {
    EXPECT_LT((a.k[k] - b.k[k]).norm(), 1e-10 * (1.0 + a.k[k].norm())) << k;
    EXPECT_LT((a.K[k] - b.K[k]).norm(), 1e-10 * (1.0 + a.K[k].norm())) << k;
    EXPECT_EQ(b.Kp[k].norm(), 0.0) << k;
  }
}

TEST(RateTerms, TheAugmentedSlopeIsTheForwardPassDerivative) {
  const Mlp& m = test::shipped_model();
  Ocp s;
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  s.u_min = Vec2(-50, -50);
  s.u_max = Vec2(50, 50);
  s.R_delta = Vec2(1.0, 0.4);
  ShootingProblem p(s, m);
  p.set_initial_state(Vec3(0.1, 0.2, 0.3));
  p.set_reference(Vec3(0, 1, 0));
  p.set_previous_input(Vec2(0.5, -0.5));
  const int N = s.N;
  std::vector<double> u = constant_guess(N, 0.3, 0.3), g(2 * N);
  p.cost(u.data(), g.data());
  DdpStateCost lc;
  ddp_state_cost(p, lc);
  const std::vector<Vec3> xs = p.states();
  DdpGains gains;
  gains.resize(N);
  gains.rate = true;
  ASSERT_TRUE(ddp_backward_pass_rate(lc, u.data(), p, 0.0, gains));
  const double slope = ddp_slope(gains, g.data(), p.A(), p.B());
  auto J_at = [&](double alpha) {
    Vec3 x = xs[0];
    Vec2 p_new = p.previous_input(), p_old = p_new;
    std::vector<double> un(2 * N);
    for (int k = 0; k < N; ++k) {
      const Vec2 uk(u[2 * k], u[2 * k + 1]);
      const Vec2 v = uk + alpha * gains.k[k] + gains.K[k] * (x - xs[k]) + gains.Kp[k] * (p_new - p_old);
      un[2 * k] = v[0];
      un[2 * k + 1] = v[1];
      p_old = uk;
      p_new = v;
      x = p.dynamics().step(s.integrator, s.dt, x, v, nullptr, nullptr);
    }
    return p.cost(un.data(), nullptr);
  };
  const double h = 1e-6, fd = (J_at(h) - J_at(-h)) / (2 * h);
  EXPECT_LT(slope, 0.0);
  EXPECT_NEAR(slope, fd, 1e-6 * std::abs(fd));
}

// Both solvers on the same rate-penalized, rate-limited NLP of the shipped model: each keeps the
// limits to rounding (SLSQP's solution is moved into its rate windows: on its own it broke them by
// up to 1.7e-8 against the 1e-9 asked, issue 47), and box_ddp's cost is within 1 % of converged SLSQP's or lower
// (measured: equal to 7 digits in two cases, 16 % lower in the third; before the rate-held gain
// rows of ddp_backward_pass_rate, box_ddp stalled 33 % and 51 % above SLSQP in two).
TEST(RateTerms, BothSolversKeepTheLimitsAndAgreeOnTheCost) {
  const Mlp& m = test::shipped_model();
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  s.R_delta = Vec2(1.0, 0.2);
  s.du_max = Vec2(1.5, 3.0);
  s.solver.slsqp.maxeval = 2000;
  s.solver.method = SolverMethod::Slsqp;
  const auto slsqp = make_member_solver(s, m);
  s.solver.method = SolverMethod::BoxDdp;
  const auto ddp = make_member_solver(s, m);
  const Vec2 w = s.du_max * s.dt;
  int agree = 0;
  const Vec3 starts[3] = {Vec3(0, 0, 0), Vec3(0.3, -0.2, 0.5), Vec3(-0.5, 0.4, -1.0)};
  const Vec2 prevs[3] = {Vec2(0, 0), Vec2(0.6, -1.0), Vec2(-0.4, 0.8)};
  for (int c = 0; c < 3; ++c) {
    double cost[2];
    int i = 0;
    for (MemberSolver* sv : {slsqp.get(), ddp.get()}) {
      sv->problem().set_initial_state(starts[c]);
      sv->problem().set_reference(Vec3(0, 1, 0));
      sv->problem().set_previous_input(prevs[c]);
      const std::vector<double> guess = constant_guess(s.N, 0.3, 0.3);
      const SolveResult r = sv->solve(guess, guess);
      ASSERT_TRUE(status_usable(r.status)) << c << " " << i;
      Vec2 before = prevs[c];
      for (int k = 0; k < s.N; ++k) {
        const Vec2 uk(r.u[2 * k], r.u[2 * k + 1]);
        for (int j = 0; j < 2; ++j) EXPECT_LE(std::abs(uk[j] - before[j]), w[j] + 1e-12) << c << " " << i << " " << k;
        before = uk;
      }
      cost[i++] = r.cost;
    }
    agree += cost[1] <= 1.01 * cost[0];
  }
  EXPECT_EQ(agree, 3);
}

// The polish's condensed Hessian against central differences of the gradient, on a
// linear-quadratic problem with the rate cost (where Gauss-Newton is the exact Hessian); the same
// Hessian of a model with the rate weight 10 % off is caught.
TEST(RateTerms, TheCondensedHessianMatchesCentralDifferencesAndAWrongRateWeightIsCaught) {
  Mlp mlp = kinematics_mlp({5, 3}, 7);
  mlp.dropout_sites.clear();
  Ocp s = rate_ocp();
  s.N = 8;
  s.P = Mat3(Vec3(30, 40, 5).asDiagonal());
  auto hessian = [&](const Ocp& o, const std::vector<double>& u) {
    ShootingProblem p(o, mlp);
    p.set_initial_state(Vec3(0.2, -0.1, 0.3));
    p.set_reference(Vec3(0.5, 1.0, 0.2));
    p.set_previous_input(Vec2(-0.3, 0.6));
    std::vector<double> g(2 * s.N);
    p.cost(u.data(), g.data());
    DdpStateCost lc;
    ddp_state_cost(p, lc);
    return condensed_hessian(p, lc, nullptr);
  };
  ShootingProblem p(s, mlp);
  p.set_initial_state(Vec3(0.2, -0.1, 0.3));
  p.set_reference(Vec3(0.5, 1.0, 0.2));
  p.set_previous_input(Vec2(-0.3, 0.6));
  const int n = 2 * s.N;
  Eigen::VectorXd z(n);
  Rng rng(3);
  for (int i = 0; i < n; ++i) z[i] = rng.uniform(-0.5, 0.5);
  auto grad = [&](const Eigen::VectorXd& zz) {
    Eigen::VectorXd g(n);
    p.cost(zz.data(), g.data());
    return g;
  };
  const Eigen::MatrixXd H_fd = test::fd_jacobian(grad, z);
  const std::vector<double> u(z.data(), z.data() + n);
  EXPECT_LT(test::jacobian_error(hessian(s, u), H_fd), 1e-6);
  Ocp wrong = s;
  wrong.R_delta[0] *= 1.1;
  EXPECT_GT(test::jacobian_error(hessian(wrong, u), H_fd), 1e-3);
}

// box_ddp's polish step (rate_qp_step) on a linear-quadratic problem whose rate limits and box
// bind in chains (the corner where DDP's per-knot QP stalls, issue 47): from a feasible start
// it reaches the constrained minimum (the KKT residual of kkt.hpp at rounding) in at most three
// steps, each lowering J and inside the limits to 1e-9 before the clamp that box_ddp applies.
TEST(RateTerms, ThePolishStepReachesTheKktPointOfALinearQuadraticProblemWhereTheLimitsBind) {
  Mlp mlp = kinematics_mlp({5, 3}, 7);
  mlp.dropout_sites.clear();
  Ocp s;
  s.N = 10;
  s.P = Mat3(Vec3(300, 400, 50).asDiagonal());
  s.u_min = Vec2(-0.4, -2.0);
  s.u_max = Vec2(0.4, 2.0);
  s.R_delta = Vec2(2.0, 0.5);
  s.du_max = Vec2(1.5, 2.0);
  const Vec2 prev(-0.3, 0.45), w = s.du_max * s.dt;
  ShootingProblem p(s, mlp);
  p.set_initial_state(Vec3(0.2, -0.1, 0.3));
  p.set_reference(Vec3(0.5, 0.6, 0.2));
  p.set_previous_input(prev);
  std::vector<double> u = constant_guess(s.N, prev[0], prev[1]), g(2 * s.N), d;
  double J = p.cost(u.data(), g.data());
  double gmax0 = 0.0;
  for (double v : g) gmax0 = std::max(gmax0, std::abs(v));
  auto kkt = [&] { return box_rate_kkt_residual(u.data(), g.data(), s.N, s.u_min, s.u_max, prev, w); };
  int steps = 0;
  for (; steps < 3 && kkt() > 1e-12 * gmax0; ++steps) {
    DdpStateCost lc;
    ddp_state_cost(p, lc);
    ASSERT_LT(rate_qp_step(p, lc, nullptr, u.data(), g.data(), d), 0.0) << steps;
    Vec2 lo, hi;
    for (int i = 0; i < 2 * s.N; ++i) {
      if (i % 2 == 0) p.rate_window(i == 0 ? prev : Vec2(u[i - 2], u[i - 1]), lo, hi);
      const double v = u[i] + d[i];
      EXPECT_LE(std::max(v - hi[i % 2], lo[i % 2] - v), 1e-9) << steps << " " << i;
      u[i] = std::clamp(v, lo[i % 2], hi[i % 2]);
    }
    const double J_new = p.cost(u.data(), g.data());
    EXPECT_LT(J_new, J) << steps;
    J = J_new;
  }
  EXPECT_LE(kkt(), 1e-12 * gmax0) << steps;
  // The limits bind (v on its box, omega ramping at its rate limit up and down), so this is not
  // the unconstrained minimum.
  int at_rate = 0, at_box = 0;
  for (int k = 0; k < s.N; ++k)
    for (int j = 0; j < 2; ++j) {
      const double v = u[2 * k + j], before = k == 0 ? prev[j] : u[2 * k + j - 2];
      at_rate += std::abs(v - before) >= w[j] - 1e-12;
      at_box += std::abs(v) >= s.u_max[j] - 1e-12;
    }
  EXPECT_GE(at_rate, 5);
  EXPECT_GE(at_box, 5);
  // The whole solver from the same start ends there too, converged.
  BoxDdpSolver solver(s, BoxDdpOptions{}, mlp);
  solver.problem().set_initial_state(Vec3(0.2, -0.1, 0.3));
  solver.problem().set_reference(Vec3(0.5, 0.6, 0.2));
  solver.problem().set_previous_input(prev);
  const std::vector<double> guess = constant_guess(s.N, prev[0], prev[1]);
  const SolveResult r = solver.solve(guess, guess);
  EXPECT_EQ(r.status, SolveStatus::Ok);
  EXPECT_NEAR(r.cost, J, 1e-9 * J);
}

// The SLSQP driver tells its own breakdown from the model's: a callback handed a non-finite
// iterate ends the run as failed, with the best finite iterate kept; a non-finite model value at
// a finite point is nonfinite.
TEST(SlsqpDriver, ANonFiniteIterateIsAFailureAndANonFiniteValueIsNonFinite) {
  Ocp s;
  s.N = 2;
  for (const bool bad_iterate : {true, false}) {
    SlsqpDriver d(s, SlsqpOptions{}, 4);
    struct Ctx {
      SlsqpDriver* d;
      bool bad_iterate;
      int calls = 0;
    } ctx{&d, bad_iterate};
    // The third evaluation: SLSQP's iterate is NaN (bad_iterate), or the model's value is.
    d.opt.set_min_objective(
        [](unsigned n, const double* x, double* grad, void* data) -> double {
          auto* c = static_cast<Ctx*>(data);
          const bool nan_now = ++c->calls == 3;
          if (nan_now && c->bad_iterate) {
            const std::vector<double> nan(n, NAN);
            c->d->guard(nan.data(), n);
          }
          double J = 0.0;
          for (unsigned i = 0; i < n; ++i) {
            J += (x[i] - 0.2) * (x[i] - 0.2);
            if (grad) grad[i] = 2.0 * (x[i] - 0.2);
          }
          if (nan_now) throw nlopt::forced_stop();  // a non-finite value at a finite x
          c->d->record(x, J);
          return J;
        },
        &ctx);
    std::vector<double> x(4, 0.9);
    const std::vector<double> fallback(4, 0.0);
    std::string message;
    const SolveStatus st = d.run(x, fallback, message);
    EXPECT_EQ(st, bad_iterate ? SolveStatus::Failed : SolveStatus::NonFinite);
    EXPECT_NE(message.find(bad_iterate ? "SLSQP's own iterate became non-finite" : "non-finite cost"),
              std::string::npos)
        << message;
    for (double v : x) EXPECT_TRUE(std::isfinite(v));  // the best finite iterate, not NaN
  }
}

}  // namespace
}  // namespace dmpc
