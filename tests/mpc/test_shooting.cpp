#include <gtest/gtest.h>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/shooting.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

Mlp kinematics_mlp(std::uint64_t seed) {
  Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, seed);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  return m;
}

struct Case {
  const char* name;
  Integrator integ;
  bool masked;
  TerminalConstraint terminal;
  int block_free = 0, block_length = 1;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class ShootingGradients : public ::testing::TestWithParam<Case> {};

// wrap_angle maps to (-pi, pi]: its fast path (already wrapped) and std::remainder agree.
TEST(Angles, WrapAngleIsIntoMinusPiToPiInclusive) {
  EXPECT_EQ(wrap_angle(M_PI), M_PI);
  EXPECT_EQ(wrap_angle(-M_PI), M_PI);
  EXPECT_EQ(wrap_angle(0.3), 0.3);
  EXPECT_EQ(wrap_angle(-0.3), -0.3);
  EXPECT_EQ(wrap_angle(3 * M_PI), M_PI);
  EXPECT_NEAR(wrap_angle(0.3 + 2 * M_PI), 0.3, 1e-15);
  EXPECT_NEAR(wrap_angle(-0.3 - 6 * M_PI), -0.3, 1e-14);
  for (double a = -10.0; a <= 10.0; a += 0.0137) {
    double ref = std::remainder(a, 2.0 * M_PI);
    if (ref <= -M_PI) ref += 2.0 * M_PI;
    EXPECT_EQ(wrap_angle(a), ref) << a;
  }
}

TEST_P(ShootingGradients, CostAndConstraintsMatchCentralDifferences) {
  const Case& c = GetParam();
  const Mlp mlp = kinematics_mlp(31);
  MpcSettings s;
  s.N = 12;
  s.integrator = c.integ;
  s.terminal = c.terminal;
  const MoveBlocking blocking{c.block_free, c.block_length};
  s.P << 30, 2, 1, 2, 40, -3, 1, -3, 5;  // a full symmetric P exercises the P + P' term
  s.x_min = Vec3(-0.5, -INFINITY, -1.0);
  s.x_max = Vec3(2.0, 1.5, INFINITY);
  ShootingProblem prob(s, mlp, blocking);
  DropoutMask mask;
  Rng rng(8);
  draw_mask(mlp, 0.2, rng, mask);
  if (c.masked) prob.set_mask(&mask);
  prob.set_initial_state(Vec3(0.1, -0.2, 0.4));
  prob.set_reference(Vec3(0.5, 1.0, 3.0));  // near +-pi: exercises the wrapped heading error
  const int n = prob.n();
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd z(n);
    for (int i = 0; i < n; ++i) z[i] = rng.uniform(-1, 1);
    // Cost.
    Eigen::VectorXd g(n);
    prob.cost(z.data(), g.data());
    auto J = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd::Constant(1, prob.cost(zz.data(), nullptr)); };
    const Eigen::MatrixXd g_fd = test::fd_jacobian(J, z);
    EXPECT_LT(test::jacobian_error(g.transpose(), g_fd), 1e-6) << "cost, trial " << trial;
    // Constraint rows (values, row-major Jacobian) against central differences of their values.
    using Rows = void (ShootingProblem::*)(const double*, double*, double*);
    auto check_rows = [&](const char* what, int m, Rows rows) {
      Eigen::VectorXd cval(m);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> jac(m, n);
      (prob.*rows)(z.data(), cval.data(), jac.data());
      auto C = [&](const Eigen::VectorXd& zz) {
        Eigen::VectorXd out(m);
        (prob.*rows)(zz.data(), out.data(), nullptr);
        return out;
      };
      EXPECT_LT(test::jacobian_error(jac, test::fd_jacobian(C, z)), 1e-6) << what << ", trial " << trial;
    };
    if (prob.n_terminal() > 0) check_rows("terminal", prob.n_terminal(), &ShootingProblem::terminal);
    ASSERT_EQ(prob.n_state_box(), 4 * s.N);  // x_min for x and theta, x_max for x and y
    check_rows("box", prob.n_state_box(), &ShootingProblem::state_box);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Variants, ShootingGradients,
    ::testing::Values(Case{"EulerFull", Integrator::Euler, false, TerminalConstraint::None},
                      Case{"EulerMaskedEquality", Integrator::Euler, true, TerminalConstraint::Equality},
                      Case{"Rk4Full", Integrator::RK4, false, TerminalConstraint::Ball},
                      Case{"Rk4MaskedEquality", Integrator::RK4, true, TerminalConstraint::Equality},
                      Case{"EulerBlockedEquality", Integrator::Euler, true, TerminalConstraint::Equality, 4, 3},
                      Case{"Rk4BlockedBall", Integrator::RK4, false, TerminalConstraint::Ball, 0, 2}),
    [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(ShootingGradients, CheckCatchesAWrongGradient) {
  const Mlp mlp = kinematics_mlp(32);
  MpcSettings s;
  s.N = 10;
  ShootingProblem prob(s, mlp);
  prob.set_initial_state(Vec3::Zero());
  prob.set_reference(Vec3(0, 1, 0));
  Eigen::VectorXd z = Eigen::VectorXd::Constant(prob.n(), 0.3), g(prob.n());
  prob.cost(z.data(), g.data());
  auto J = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd::Constant(1, prob.cost(zz.data(), nullptr)); };
  const Eigen::MatrixXd g_fd = test::fd_jacobian(J, z);
  ASSERT_LT(test::jacobian_error(g.transpose(), g_fd), 1e-6);
  // A 0.1 % error in one component of the gradient is caught.
  Eigen::VectorXd g_bad = g;
  g_bad[3] += 1e-3 * std::max(1.0, std::abs(g[3]));
  EXPECT_GT(test::jacobian_error(g_bad.transpose(), g_fd), 1e-6);
}

TEST(MoveBlocking, FreeKnotsThenBlocksAndTheRolloutHoldsEachBlocksInput) {
  const Mlp mlp = kinematics_mlp(35);
  MpcSettings s;
  s.N = 20;
  const MoveBlocking blocking{8, 5};  // knots 0..7 free, then 8-12, 13-17, 18-19
  ShootingProblem p(s, mlp, blocking);
  ASSERT_EQ(p.n(), 2 * 11);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(p.block(k), k);
  for (int k = 8; k < 13; ++k) EXPECT_EQ(p.block(k), 8) << k;
  for (int k = 13; k < 18; ++k) EXPECT_EQ(p.block(k), 9) << k;
  EXPECT_EQ(p.block(18), 10);
  EXPECT_EQ(p.block(19), 10);
  const int n = p.n();
  std::vector<double> z(n), u(40), back(n);
  for (int i = 0; i < n; ++i) z[i] = 0.1 * i - 0.5;
  p.to_knots(z.data(), u.data());
  EXPECT_EQ(u[2 * 12], z[2 * 8]);
  EXPECT_EQ(u[2 * 19 + 1], z[2 * 10 + 1]);
  p.to_decision(u.data(), back.data());
  for (int i = 0; i < n; ++i) EXPECT_NEAR(back[i], z[i], 1e-15);
  // The blocked cost equals the unblocked cost at the expanded inputs.
  ShootingProblem q(s, mlp, MoveBlocking{8, 1});
  ASSERT_EQ(q.n(), 40);
  for (auto* pr : {&p, &q}) {
    pr->set_initial_state(Vec3(0.1, 0.2, 0.3));
    pr->set_reference(Vec3(0, 1, 0));
  }
  EXPECT_DOUBLE_EQ(p.cost(z.data(), nullptr), q.cost(u.data(), nullptr));
  // Free knots beyond the horizon, or blocks of one knot, are the unblocked NLP.
  EXPECT_EQ(ShootingProblem(s, mlp, MoveBlocking{25, 5}).n(), 40);
  EXPECT_EQ(ShootingProblem(s, mlp).n(), 40);  // no blocking: the default
}

TEST(Dynamics, Rk4StepJacobianMatchesFiniteDifferences) {
  const Mlp mlp = kinematics_mlp(33);
  NetworkDynamics dyn(mlp);
  const Vec3 x(0.3, -0.1, 2.9);
  const Vec2 u(0.4, -0.7);
  Mat3 A;
  Mat32 B;
  for (Integrator integ : {Integrator::Euler, Integrator::RK4}) {
    dyn.step(integ, 0.1, x, u, &A, &B);
    auto fx = [&](const Eigen::VectorXd& xx) {
      return Eigen::VectorXd(dyn.step(integ, 0.1, Vec3(xx), u, nullptr, nullptr));
    };
    auto fu = [&](const Eigen::VectorXd& uu) {
      return Eigen::VectorXd(dyn.step(integ, 0.1, x, Vec2(uu), nullptr, nullptr));
    };
    EXPECT_LT(test::jacobian_error(A, test::fd_jacobian(fx, x)), 1e-8);
    EXPECT_LT(test::jacobian_error(B, test::fd_jacobian(fu, u)), 1e-8);
  }
}

TEST(Dynamics, RejectsAModelThatIsNotTheKinematics) {
  Mlp m = kinematics_mlp(34);
  m.output_names = {"vx", "vy", "w"};
  EXPECT_THROW(KinematicsMap::of(m, "w.json"), std::exception);
}

}  // namespace
}  // namespace dmpc
