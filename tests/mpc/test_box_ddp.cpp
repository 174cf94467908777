#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <Eigen/Cholesky>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/audit.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

const Mlp& shipped() { return test::shipped_model(); }

Mlp kinematics_mlp(const std::vector<int>& widths, std::uint64_t seed) {
  Mlp m = test::random_mlp(widths, Activation::Sigmoid, 0.2, seed);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  return m;
}

using test::constant_guess;

// The shipped configs' NLP, unblocked, with the terminal weight the scenarios use (P = 50 Q).
MpcSettings shipped_nlp() {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  s.solver.method = SolverMethod::BoxDdp;
  return s;
}

double q2(const Eigen::Matrix2d& H, const Vec2& g, const Vec2& d) { return 0.5 * d.dot(H * d) + g.dot(d); }

TEST(BoxQp2, MatchesABruteForceMinimumOverTheBox) {
  Rng rng(3);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix2d M;
    M << rng.normal(), rng.normal(), rng.normal(), rng.normal();
    Eigen::Matrix2d H = M * M.transpose();
    if (trial % 2) H(1, 1) -= 2.0 * rng.uniform();  // indefinite half of the time
    H(1, 0) = H(0, 1);
    const Vec2 g(3 * rng.normal(), 3 * rng.normal());
    const Vec2 lo(-rng.uniform(0, 2), -rng.uniform(0, 2)), hi(rng.uniform(0, 2), rng.uniform(0, 2));
    const BoxQp2 r = solve_box_qp2(H, g, lo, hi);
    ASSERT_TRUE((r.du.array() >= lo.array()).all() && (r.du.array() <= hi.array()).all());
    double best = INFINITY;
    const int n = 400;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j) {
        const Vec2 d(lo[0] + (hi[0] - lo[0]) * i / n, lo[1] + (hi[1] - lo[1]) * j / n);
        best = std::min(best, q2(H, g, d));
      }
    EXPECT_LE(q2(H, g, r.du), best + 1e-9) << "trial " << trial;
  }
}

// project_psd splits W into the blocks its zero pattern leaves uncoupled and projects each; the
// result must be the projection of the whole matrix (eigenvalues clipped at 0), for dense and for
// block-structured W, as a stage Hessian of a body-frame model is ({x}, {y}, {theta, v, omega}).
//
// P is the projection of a symmetric W onto the PSD cone exactly when P >= 0, P - W >= 0 and
// P (P - W) = 0 (Moreau's decomposition W = W+ - W-, W+ W- = 0, which is unique): checked with
// Cholesky factorizations, independently of the eigensolver that project_psd uses.
TEST(ProjectPsd, IsTheWholeMatrixsProjectionForDenseAndBlockStructuredMatrices) {
  auto psd = [](const Mat5& S, double tol) {
    return Eigen::LLT<Mat5>(S + tol * Mat5::Identity()).info() == Eigen::Success;
  };
  Rng rng(11);
  int changed = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Mat5 W;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j <= i; ++j) W(i, j) = W(j, i) = rng.normal();
    const int pattern = trial % 3;  // 0: dense; 1: {x} {y} {theta, v, omega}; 2: {x, y} {theta} {v, omega}
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) {
        const bool coupled =
            pattern == 0 || i == j || (pattern == 1 ? (i >= 2 && j >= 2) : ((i < 2 && j < 2) || (i >= 3 && j >= 3)));
        if (!coupled) W(i, j) = 0.0;
      }
    if (trial % 4 == 0) W += 6.0 * Mat5::Identity();  // often positive definite: then unchanged
    Mat5 P = W;
    const bool did = project_psd(P);
    changed += did;
    const double tol = 1e-10 * (1.0 + W.norm());
    // Changed exactly when W is not positive semidefinite (random W: definite or indefinite).
    EXPECT_EQ(did, !psd(W, 0.0)) << "trial " << trial;
    EXPECT_TRUE(psd(P, tol)) << "trial " << trial << ", pattern " << pattern;
    EXPECT_TRUE(psd(P - W, tol)) << "trial " << trial << ", pattern " << pattern;
    EXPECT_LT((P * (P - W)).norm(), tol * (1.0 + W.norm())) << "trial " << trial << ", pattern " << pattern;
    EXPECT_LT((P - P.transpose()).norm(), tol) << "trial " << trial;
  }
  EXPECT_GT(changed, 100);  // the indefinite cases were exercised
  // Negative controls: the characterization rejects a PSD matrix that is not the projection.
  // W+ scaled by 1.01 keeps P >= 0 but breaks P (P - W) = 0; clipping each diagonal entry alone
  // ignores a coupling, and is told too, while project_psd's answer passes.
  auto is_projection = [&](const Mat5& P, const Mat5& W) {
    return psd(P, 1e-12) && psd(P - W, 1e-12) && (P * (P - W)).norm() < 1e-10;
  };
  Mat5 W = Mat5::Zero();
  W.diagonal() << 2.0, -1.0, 3.0, -0.5, 1.0;
  Mat5 P = W;
  ASSERT_TRUE(project_psd(P));
  EXPECT_TRUE(is_projection(P, W));
  EXPECT_FALSE(is_projection(1.01 * P, W));
  W = Mat5::Identity();
  W(0, 0) = -1.0;
  W(0, 3) = W(3, 0) = 0.8;
  Mat5 blockwise = W;
  blockwise(0, 0) = 0.0;  // {x} alone, clipped, ignoring its coupling to v
  EXPECT_FALSE(is_projection(blockwise, W));
  P = W;
  ASSERT_TRUE(project_psd(P));
  EXPECT_TRUE(is_projection(P, W));
}

TEST(ContractedHessian, MatchesFiniteDifferencesOfTheJacobianForOneAndTwoHiddenLayers) {
  for (const auto& widths : {std::vector<int>{5, 30, 3}, std::vector<int>{5, 12, 9, 3}}) {
    const Mlp m = kinematics_mlp(widths, 41);
    DropoutMask mask;
    Rng rng(5);
    draw_mask(m, 0.2, rng, mask);
    NetworkDynamics dyn(m);
    dyn.set_mask(&mask);
    const Vec3 x(0.3, -0.2, 0.7), c(1.3, -0.7, 2.0);
    const Vec2 u(0.4, -0.6);
    Mat5 H;
    dyn.f_hessian(x, u, c, H);
    auto grad = [&](const Eigen::VectorXd& z) {
      Mat3 Fx;
      Mat32 Fu;
      dyn.f(Vec3(z.head<3>()), Vec2(z.tail<2>()), Fx, Fu);
      Eigen::VectorXd g(5);
      g << Fx.transpose() * c, Fu.transpose() * c;
      return g;
    };
    Eigen::VectorXd z(5);
    z << x, u;
    const Eigen::MatrixXd H_fd = test::fd_jacobian(grad, z);
    EXPECT_LT(test::jacobian_error(H, H_fd), 1e-7) << widths.size() - 2 << " hidden layers";
    // The same check catches a 0.1 % error in one second derivative.
    Mat5 H_bad = H;
    H_bad(3, 2) += 1e-3 * std::max(1.0, std::abs(H(3, 2)));
    EXPECT_GT(test::jacobian_error(H_bad, H_fd), 1e-7);
  }
}

// A linear network (one layer, no activation) makes the NLP a linear-quadratic problem: one
// Newton step from any start is its exact minimizer, and the slope is the forward pass's.
struct LinearQuadratic {
  Mlp mlp;
  MpcSettings s;
  LinearQuadratic() {
    mlp = kinematics_mlp({5, 3}, 7);
    mlp.dropout_sites.clear();
    s.N = 10;
    s.P = Mat3(Vec3(30, 40, 5).asDiagonal());
    s.u_min = Vec2(-50, -50);  // no input bound binds
    s.u_max = Vec2(50, 50);
  }
};

TEST(BoxDdpModel, OneBackwardPassSolvesALinearQuadraticProblemAndAWrongSecondOrderTermIsCaught) {
  LinearQuadratic lq;
  ShootingProblem p(lq.s, lq.mlp);
  p.set_initial_state(Vec3(0.2, -0.1, 0.3));
  p.set_reference(Vec3(0.5, 1.0, 0.2));
  const int N = lq.s.N;
  std::vector<double> u = constant_guess(N, 0.3, -0.2), g(2 * N), u_new(2 * N);
  const double J = p.cost(u.data(), g.data());
  DdpStateCost lc;
  ddp_state_cost(p, lc);
  const std::vector<Mat3> A = p.A();
  const std::vector<Mat32> B = p.B();
  const std::vector<Vec3> xs = p.states();
  auto step_and_gradient = [&](const std::vector<Mat5>* W, double& J_new, double& predicted) {
    DdpGains gains;
    gains.resize(N);
    EXPECT_TRUE(ddp_backward_pass(lc, u.data(), A, B, lq.s.R, lq.s.u_min, lq.s.u_max, 0.0, gains, W));
    Vec3 x = xs[0];
    for (int k = 0; k < N; ++k) {
      const Vec2 un = Vec2(u[2 * k], u[2 * k + 1]) + gains.k[k] + gains.K[k] * (x - xs[k]);
      u_new[2 * k] = un[0];
      u_new[2 * k + 1] = un[1];
      x = p.dynamics().step(lq.s.integrator, lq.s.dt, x, un, nullptr, nullptr);
    }
    predicted = gains.d1 + gains.d2;
    std::vector<double> g_new(2 * N);
    J_new = p.cost(u_new.data(), g_new.data());
    double gmax = 0.0;
    for (double v : g_new) gmax = std::max(gmax, std::abs(v));
    return gmax;
  };
  // The stage Hessians of this problem: the cost's own, diag(2Q, 2R) (the network is linear).
  std::vector<Mat5> W(N, Mat5::Zero());
  for (auto& Wk : W) {
    Wk.diagonal().head<3>() = 2.0 * lq.s.Q;
    Wk.diagonal().tail<2>() = 2.0 * lq.s.R;
  }
  double J_new, predicted;
  double gmax0 = 0.0;
  for (double v : g) gmax0 = std::max(gmax0, std::abs(v));
  EXPECT_LT(step_and_gradient(nullptr, J_new, predicted), 1e-9 * gmax0);  // Gauss-Newton = Newton here
  EXPECT_NEAR(J_new - J, predicted, 1e-9 * J);
  EXPECT_LT(step_and_gradient(&W, J_new, predicted), 1e-9 * gmax0);
  EXPECT_NEAR(J_new - J, predicted, 1e-9 * J);
  // A wrong second-order term (Q_uu off by 10 % at one knot) no longer lands on the minimum and
  // mispredicts the decrease: both checks catch it.
  W[4](3, 3) *= 1.1;
  const double g_wrong = step_and_gradient(&W, J_new, predicted);
  EXPECT_GT(g_wrong, 1e-6 * gmax0);
  EXPECT_GT(std::abs((J_new - J) - predicted), 1e-6 * J);
}

TEST(BoxDdpModel, SlopeIsTheForwardPassDerivative) {
  const Mlp& m = shipped();
  MpcSettings s = shipped_nlp();
  s.u_min = Vec2(-50, -50);  // nothing clamps in the forward pass
  s.u_max = Vec2(50, 50);
  ShootingProblem p(s, m);
  p.set_initial_state(Vec3(0.1, 0.2, 0.3));
  p.set_reference(Vec3(0, 1, 0));
  const int N = s.N;
  std::vector<double> u = constant_guess(N, 0.3, 0.3), g(2 * N);
  p.cost(u.data(), g.data());
  DdpStateCost lc;
  ddp_state_cost(p, lc);
  const std::vector<Vec3> xs = p.states();
  DdpGains gains;
  gains.resize(N);
  ASSERT_TRUE(ddp_backward_pass(lc, u.data(), p.A(), p.B(), s.R, s.u_min, s.u_max, 0.0, gains));
  const double slope = ddp_slope(gains, g.data(), p.A(), p.B());
  auto J_at = [&](double alpha) {
    Vec3 x = xs[0];
    std::vector<double> un(2 * N);
    for (int k = 0; k < N; ++k) {
      const Vec2 v = Vec2(u[2 * k], u[2 * k + 1]) + alpha * gains.k[k] + gains.K[k] * (x - xs[k]);
      un[2 * k] = v[0];
      un[2 * k + 1] = v[1];
      x = p.dynamics().step(s.integrator, s.dt, x, v, nullptr, nullptr);
    }
    return p.cost(un.data(), nullptr);
  };
  const double h = 1e-6;
  const double fd = (J_at(h) - J_at(-h)) / (2 * h);
  EXPECT_LT(slope, 0.0);
  EXPECT_NEAR(slope, fd, 1e-6 * std::abs(fd));
}

TEST(BoxDdpModel, AcceptanceIsArmijoOnThePredictedReduction) {
  EXPECT_TRUE(ddp_accept(10.0, 9.0, 2.0, 0.1));    // 1 >= 0.2
  EXPECT_TRUE(ddp_accept(10.0, 9.75, 2.0, 0.1));   // 0.25 >= 0.2
  EXPECT_FALSE(ddp_accept(10.0, 9.81, 2.0, 0.1));  // 0.19 < 0.2: too little
  EXPECT_FALSE(ddp_accept(10.0, 10.0, 0.0, 0.1));  // no decrease
  EXPECT_FALSE(ddp_accept(10.0, 11.0, 2.0, 0.1));  // an increase
  EXPECT_FALSE(ddp_accept(10.0, NAN, 2.0, 0.1));
  EXPECT_FALSE(ddp_accept(10.0, -INFINITY, 2.0, 0.1));
}

TEST(BoxDdp, EveryAcceptedStepOfASolveSatisfiesTheAcceptanceTest) {
  const MpcSettings s = shipped_nlp();
  BoxDdpSolver solver(s, s.solver.box_ddp, shipped());
  solver.problem().set_initial_state(Vec3::Zero());
  solver.problem().set_reference(Vec3(0, 1, 0));
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const SolveResult r = solver.solve(guess, guess);
  EXPECT_EQ(r.status, SolveStatus::Ok);
  ASSERT_FALSE(solver.trace().empty());
  double J = solver.trace().front().cost;
  int accepted = 0;
  for (const DdpIteration& it : solver.trace()) {
    EXPECT_EQ(it.cost, J);  // a rejected step leaves the iterate unchanged
    if (it.alpha > 0.0) {
      ++accepted;
      EXPECT_GT(it.actual, 0.0);
      EXPECT_GE(it.actual, s.solver.box_ddp.accept * it.predicted);
      J -= it.actual;
    }
  }
  EXPECT_GT(accepted, 3);
  EXPECT_NEAR(J, r.cost, 1e-9 * r.cost);
}

// The network without its evaluation memo: every call evaluates afresh.
class NoMemo final : public Dynamics {
 public:
  explicit NoMemo(const Mlp& mlp) : d_(mlp) {}
  Vec3 f(const Vec3& x, const Vec2& u) override { return d_.f(x, u); }
  Vec3 f(const Vec3& x, const Vec2& u, Mat3& Fx, Mat32& Fu) override { return d_.f(x, u, Fx, Fu); }
  Vec3 f_hessian(const Vec3& x, const Vec2& u, const Vec3& c, Mat5& H) override { return d_.f_hessian(x, u, c, H); }
  void set_mask(const DropoutMask* mask) override { d_.set_mask(mask); }

 private:
  NetworkDynamics d_;
};

// box_ddp reuses each knot's forward pass for the Jacobian rollout after an accepted line-search
// step and for the stage Hessians, and the stage Hessians reuse the rollout's network Jacobians
// (Dynamics::reserve_memo). That changes no bit of a solve, on cold and feedback starts, masked or
// not, and it is used: every accepted iteration's Jacobian rollout and every backward pass's stage
// Hessians reuse all N knots, and so do the stage Hessians' Jacobians (the shipped model is a
// body-frame one, whose Hessian needs the Jacobian).
TEST(BoxDdp, TheEvaluationMemoChangesNoBitOfASolveAndIsUsed) {
  const MpcSettings s = shipped_nlp();
  BoxDdpSolver with(s, s.solver.box_ddp, shipped());
  BoxDdpSolver without(s, s.solver.box_ddp, std::make_unique<NoMemo>(shipped()));
  auto& net = dynamic_cast<NetworkDynamics&>(with.problem().dynamics());
  Rng rng(77);
  DropoutMask mask;
  init_mask(shipped(), mask);
  for (int c = 0; c < 6; ++c) {
    SCOPED_TRACE(c);
    const Vec3 x0(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const Vec3 goal(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    draw_mask(shipped(), 0.2, rng, mask);
    const auto guess = constant_guess(s.N, rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
    SolveResult r[2];
    std::vector<Mat23> K[2];
    long long hits = 0, jacobian_hits = 0;
    for (int w = 0; w < 2; ++w) {
      BoxDdpSolver& sv = w == 0 ? with : without;
      sv.problem().set_mask(c % 3 == 0 ? nullptr : &mask);
      sv.problem().set_reference(goal);
      sv.problem().set_initial_state(x0);
      std::vector<double> start = guess;
      if (c % 2 == 1) {  // a feedback start from the cold solution's trajectory and gains
        sv.problem().set_mask(nullptr);
        const SolveResult ref = sv.solve(guess, guess);
        const std::vector<Vec3> xs = sv.problem().states();
        const std::vector<Mat23> ref_K = *sv.feedback_gains();
        sv.problem().set_mask(c % 3 == 0 ? nullptr : &mask);
        sv.problem().set_initial_state(x0 + Vec3(0.02, -0.01, 0.03));
        feedback_rollout(sv.problem(), ref.u, xs, ref_K, start);
      }
      const long long h0 = net.memo_hits(), j0 = net.memo_jacobian_hits();
      r[w] = sv.solve(start, guess);
      K[w] = *sv.feedback_gains();
      if (w == 0) hits = net.memo_hits() - h0, jacobian_hits = net.memo_jacobian_hits() - j0;
    }
    ASSERT_TRUE(status_usable(r[0].status));
    EXPECT_EQ(r[0].u, r[1].u);
    EXPECT_EQ(std::memcmp(&r[0].cost, &r[1].cost, sizeof(double)), 0);
    EXPECT_EQ(r[0].iterations, r[1].iterations);
    EXPECT_EQ(r[0].evaluations, r[1].evaluations);
    ASSERT_EQ(K[0].size(), K[1].size());
    for (std::size_t k = 0; k < K[0].size(); ++k) EXPECT_EQ(K[0][k], K[1][k]);
    long long expected = 0;  // a lower bound: N per accepted step, N per backward pass
    for (const DdpIteration& it : with.trace()) expected += s.N * (it.alpha > 0.0 ? 2 : 1);
    EXPECT_GE(hits, expected);
    EXPECT_GT(expected, 0);
    ASSERT_FALSE(net.map().is_plain());
    EXPECT_GE(jacobian_hits, s.N * static_cast<long long>(with.trace().size()));  // N per backward pass
  }
}

// A goal heading of pi sits on the network's heading wrap: the predicted heading crosses +-pi
// inside the horizon, where the network's input jumps from pi to -pi, so the rollout is
// discontinuous and only ever shorter steps are accepted. The solve must stop once mu exceeds
// reg_max (status Roundoff), not crawl on with ever larger mu until max_iter.
TEST(BoxDdp, AtTheHeadingWrapAStalledSolveStopsOnceMuExceedsItsCap) {
  // The raw-heading model of files before issue 22 (data/zoo/raw_theta.json): the shipped
  // body-frame model has no wrap, so nothing stalls there (the next test).
  static const Mlp raw = load_mlp(test::source_dir() + "/data/zoo/raw_theta.json");
  MpcSettings s = shipped_nlp();
  BoxDdpSolver solver(s, s.solver.box_ddp, raw);
  solver.problem().set_reference(Vec3(-1.0, -1.732051, 3.141593));
  int stalled = 0;
  for (double th : {3.10, 3.12, 3.14, -3.14, -3.12}) {
    solver.problem().set_initial_state(Vec3(-1.03, -1.65, th));
    const auto guess = constant_guess(s.N, 0.0, 0.0);
    const SolveResult r = solver.solve(guess, guess);
    for (const DdpIteration& it : solver.trace()) EXPECT_LE(it.mu, s.solver.box_ddp.reg_max);
    EXPECT_LT(r.iterations, s.solver.box_ddp.max_iter);
    if (r.status == SolveStatus::Roundoff)
      ++stalled;
    else
      EXPECT_EQ(r.status, SolveStatus::Ok);
  }
  EXPECT_GE(stalled, 1);
}

// Random states and masks of the shipped model (50; DMPC_RANDOM_PROBLEMS=n for more), both
// solvers from the same guess. The NLP has many local minima of close cost (which knots sit at an
// input bound): box_ddp and SLSQP land in the same one only part of the time, each lower about as
// often (measured: box_ddp at most the reference + 1e-6 in 22 of 50, lower in 17, median relative
// difference +2.7e-4; 181 of 400, with the raw-heading model before issue 22). What must hold is
// that box_ddp never stops short of a minimum: SLSQP started at its solution finds nothing lower.
// Headings over the whole circle: the shipped body-frame model is continuous at +-pi, so the
// exception that the raw-heading model needed at the wrap (1 of 400 stopped short there) is gone.
// Which minimum a solver lands in depends on its start at the scale of rounding, so each solver is
// also run from the guess moved by 1e-6 and compared with itself (printed; measured: at most its
// own cost + 1e-6 in 43 of 50 for both; of 400, SLSQP 353 and box_ddp 335).
TEST(BoxDdp, ReachesTheSlsqpReferenceCostOrALocalMinimumOfItsOwnOnRandomProblems) {
  const MpcSettings s = shipped_nlp();
  BoxDdpSolver ddp(s, s.solver.box_ddp, shipped());
  SlsqpSolver ref(s, slsqp_reference(s.solver), shipped());
  Rng rng(2026);
  DropoutMask mask;
  init_mask(shipped(), mask);
  int at_most = 0, worse_but_local = 0, ref_self = 0, ddp_self = 0;
  std::vector<double> rel;
  const char* n_env = std::getenv("DMPC_RANDOM_PROBLEMS");
  const int cases = n_env ? std::atoi(n_env) : 50;
  ASSERT_GE(cases, 1) << "DMPC_RANDOM_PROBLEMS=" << n_env;
  for (int c = 0; c < cases; ++c) {
    const Vec3 x0(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-M_PI, M_PI));
    const Vec3 ref_state(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-M_PI, M_PI));
    draw_mask(shipped(), 0.2, rng, mask);
    const double v0 = rng.uniform(-0.5, 0.5), w0 = rng.uniform(-0.5, 0.5);  // in this order
    const auto guess = constant_guess(s.N, v0, w0);
    for (MemberSolver* sv : {static_cast<MemberSolver*>(&ddp), static_cast<MemberSolver*>(&ref)}) {
      sv->problem().set_initial_state(x0);
      sv->problem().set_reference(ref_state);
      sv->problem().set_mask(c % 5 == 0 ? nullptr : &mask);  // every fifth: the full network
    }
    const SolveResult a = ddp.solve(guess, guess);
    const SolveResult b = ref.solve(guess, guess);
    const auto nudged = constant_guess(s.N, v0 + 1e-6, w0 + 1e-6);
    ref_self += ref.solve(nudged, nudged).cost <= b.cost * (1 + 1e-6);
    ddp_self += ddp.solve(nudged, nudged).cost <= a.cost * (1 + 1e-6);
    ASSERT_TRUE(status_usable(a.status)) << status_name(a.status);
    for (int k = 0; k < s.N; ++k) {  // the input box holds exactly
      for (int i = 0; i < 2; ++i) {
        EXPECT_GE(a.u[2 * k + i], s.u_min[i]);
        EXPECT_LE(a.u[2 * k + i], s.u_max[i]);
      }
    }
    rel.push_back(a.cost / b.cost - 1.0);
    if (a.cost <= b.cost * (1 + 1e-6)) {
      ++at_most;
      continue;
    }
    // Worse than SLSQP's: then SLSQP started at box_ddp's solution must find nothing lower.
    const SolveResult polish = ref.solve(a.u, a.u);
    EXPECT_GE(polish.cost, a.cost * (1 - 1e-6))
        << "case " << c << ": box_ddp stopped short of a minimum (" << status_name(a.status) << ", " << a.iterations
        << " iterations, reference " << b.cost << ", SLSQP from it " << polish.cost << ")";
    worse_but_local += polish.cost >= a.cost * (1 - 1e-6);
  }
  EXPECT_GE(at_most, 2 * cases / 5);
  std::printf(
      "box_ddp at most the SLSQP reference + 1e-6 in %d of %d, in another local minimum in %d; from the "
      "guess moved by 1e-6, at most its own cost + 1e-6: SLSQP %d, box_ddp %d\n",
      at_most, cases, worse_but_local, ref_self, ddp_self);
  std::nth_element(rel.begin(), rel.begin() + cases / 2, rel.end());
  EXPECT_LT(std::abs(rel[cases / 2]), 1e-3) << "median relative difference to the SLSQP reference";
}

// The feedback warm start is DDP's forward pass at alpha = 0 on the solve's own model: without
// gains it is the clamped reference; on the reference's own trajectory the feedback term vanishes;
// off it, each input is u_ref + K (x - x_ref) with the heading difference wrapped, clamped.
TEST(BoxDdp, FeedbackRolloutIsTheForwardPassAtAlphaZero) {
  const MpcSettings s = shipped_nlp();
  BoxDdpSolver solver(s, s.solver.box_ddp, shipped());
  ShootingProblem& p = solver.problem();
  p.set_reference(Vec3(0, 1, 0));
  p.set_initial_state(Vec3(0.1, -0.2, 0.3));
  const auto guess = constant_guess(s.N, 0.3, 0.3);
  const SolveResult r = solver.solve(guess, guess);
  ASSERT_EQ(r.status, SolveStatus::Ok);
  ASSERT_NE(solver.feedback_gains(), nullptr);
  const std::vector<Mat23> rK = *solver.feedback_gains();
  ASSERT_EQ(static_cast<int>(rK.size()), s.N);
  double gains = 0.0;  // knots whose inputs sit at a bound have no gain; the others do
  for (const auto& K : rK) gains += K.norm();
  EXPECT_GT(gains, 0.0);
  const std::vector<Vec3> xs = p.states();  // the rollout of r.u
  std::vector<double> u, wide = r.u;
  wide[0] = 5.0;  // outside the box: clamped
  feedback_rollout(p, wide, xs, {}, u);
  EXPECT_EQ(u[0], s.u_max[0]);
  for (int i = 1; i < 2 * s.N; ++i) EXPECT_EQ(u[i], r.u[i]);
  feedback_rollout(p, r.u, xs, rK, u);  // on the reference trajectory
  for (int i = 0; i < 2 * s.N; ++i) EXPECT_NEAR(u[i], r.u[i], 1e-12) << i;
  // Off it, under a mask, from a start whose heading is the reference's wrapped by 2 pi.
  DropoutMask mask;
  init_mask(shipped(), mask);
  Rng rng(5);
  draw_mask(shipped(), 0.2, rng, mask);
  p.set_mask(&mask);
  const Vec3 x0 = xs[0] + Vec3(0.4, -0.3, 0.5 - 2 * M_PI);
  p.set_initial_state(x0);
  feedback_rollout(p, r.u, xs, rK, u);
  Vec3 x = x0;
  int clamped = 0;
  for (int k = 0; k < s.N; ++k) {
    Vec3 dx = x - xs[k];
    dx[2] = std::remainder(dx[2], 2 * M_PI);
    const Vec2 raw = Vec2(r.u[2 * k], r.u[2 * k + 1]) + rK[k] * dx;
    const Vec2 uk = raw.cwiseMax(s.u_min).cwiseMin(s.u_max);
    clamped += raw != uk;
    EXPECT_NEAR(u[2 * k], uk[0], 1e-12) << k;
    EXPECT_NEAR(u[2 * k + 1], uk[1], 1e-12) << k;
    x = p.dynamics().step(s.integrator, s.dt, x, uk, nullptr, nullptr);
  }
  EXPECT_GT(clamped, 0);  // the bounds were exercised
  // A solve that runs no backward pass (converged at its start) returns zero gains.
  p.set_mask(nullptr);
  p.set_initial_state(Vec3(0.1, -0.2, 0.3));
  const SolveResult again = solver.solve(r.u, r.u);
  ASSERT_EQ(again.iterations, 0);
  for (const Mat23& K : *solver.feedback_gains()) EXPECT_EQ(K, Mat23::Zero());
}

// The capabilities that the config check and the feedback warm start ask are what each method's
// solver gives: box_ddp's gains after a solve, none from SLSQP.
TEST(MemberSolvers, FeedbackGainsAreWhatTheCapabilitiesSay) {
  for (const SolverMethod m : {SolverMethod::Slsqp, SolverMethod::BoxDdp}) {
    MpcSettings s = shipped_nlp();
    s.solver.method = m;
    const auto solver = make_member_solver(s, shipped());
    solver->problem().set_reference(Vec3(0, 1, 0));
    solver->problem().set_initial_state(Vec3(0.1, -0.2, 0.3));
    const auto guess = constant_guess(s.N, 0.3, 0.3);
    ASSERT_TRUE(status_usable(solver->solve(guess, guess).status));
    const std::vector<Mat23>* K = solver->feedback_gains();
    EXPECT_EQ(K != nullptr, solver_capabilities(m).feedback_gains) << static_cast<int>(m);
    if (K) {
      EXPECT_EQ(static_cast<int>(K->size()), s.N);
    }
  }
}

class EnsembleWarmStart : public ::testing::TestWithParam<WarmStart> {};

// Every warm start gives the same steps on one and two threads (feedback reads the full
// network's previous solution while solve 0 makes the next one).
TEST_P(EnsembleWarmStart, StepIsIdenticalOnOneAndTwoThreads) {
  MpcSettings s = shipped_nlp();
  EnsembleSettings e;
  e.M = 6;
  e.seed = 11;
  e.warm_start = GetParam();
  std::vector<StepOutcome> out[2];
  for (int t = 0; t < 2; ++t) {
    e.threads = t + 1;
    const auto ctrl = controller_spec("dropout_mpc").make({shipped(), s, e, Vec3(0, 1, 0)});
    Vec3 x = Vec3::Zero();
    for (int step = 0; step < 4; ++step) {
      out[t].push_back(ctrl->step(step, x, false));
      x += 0.1 * Vec3(out[t].back().u[0], 0.05, out[t].back().u[1]);
    }
  }
  for (int step = 0; step < 4; ++step) {
    EXPECT_EQ(out[0][step].u, out[1][step].u);
    for (int i = 0; i < e.M; ++i) {
      EXPECT_EQ(out[0][step].members[i].cost, out[1][step].members[i].cost);
      EXPECT_EQ(out[0][step].members[i].u0, out[1][step].members[i].u0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(All, EnsembleWarmStart,
                         ::testing::Values(WarmStart::Own, WarmStart::FullNetwork, WarmStart::Feedback));

TEST(BoxDdp, RefusesWhatItCannotSolve) {
  // Move blocking is SLSQP's option (solver_options.hpp): box_ddp has none to refuse.
  MpcSettings s = shipped_nlp();
  s.terminal = TerminalConstraint::Equality;
  EXPECT_THROW(BoxDdpSolver(s, s.solver.box_ddp, shipped()), std::invalid_argument);
  s = shipped_nlp();
  s.integrator = Integrator::RK4;
  EXPECT_THROW(BoxDdpSolver(s, s.solver.box_ddp, shipped()), std::invalid_argument);
  s.solver.box_ddp.hessian = BoxDdpOptions::Hessian::GaussNewton;
  EXPECT_NO_THROW(BoxDdpSolver(s, s.solver.box_ddp, shipped()));
}

TEST(BoxDdp, OverflowingNetworkGivesTheFallbackAndNonFiniteStatus) {
  Mlp m = shipped();
  m.layers[1].W *= 1e306;
  BoxDdpSolver solver(shipped_nlp(), BoxDdpOptions{}, m);
  solver.problem().set_initial_state(Vec3::Zero());
  solver.problem().set_reference(Vec3(0, 1, 0));
  const auto guess = constant_guess(20, 0.3, 0.3), fallback = constant_guess(20, 0.1, -0.2);
  const SolveResult r = solver.solve(guess, fallback);
  EXPECT_EQ(r.status, SolveStatus::NonFinite);
  EXPECT_FALSE(status_usable(r.status));
  EXPECT_EQ(r.u, fallback);
}

}  // namespace
}  // namespace dmpc
