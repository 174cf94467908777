#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "dropout_mpc/mpc/dare.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(Dare, ScalarClosedForm) {
  // p = a^2 p - a^2 b^2 p^2 / (r + b^2 p) + q  <=>  b^2 p^2 + (r (1 - a^2) - q b^2) p - q r = 0.
  const double a = 1.2, b = 0.5, q = 2.0, r = 0.3;
  const double B2 = b * b, C = r * (1 - a * a) - q * B2;
  const double p = (-C + std::sqrt(C * C + 4 * B2 * q * r)) / (2 * B2);
  const DareResult res = solve_dare(Eigen::MatrixXd::Constant(1, 1, a), Eigen::MatrixXd::Constant(1, 1, b),
                                    Eigen::MatrixXd::Constant(1, 1, q), Eigen::MatrixXd::Constant(1, 1, r));
  ASSERT_TRUE(res.converged);
  EXPECT_NEAR(res.P(0, 0), p, 1e-10 * p);
  EXPECT_LT(res.iterations, 15);  // doubling converges quadratically
}

TEST(Dare, DoubleIntegratorResidualAndStabilizingGain) {
  const double dt = 0.1;
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 1, dt, 0, 1;
  B << 0.5 * dt * dt, dt;
  const Eigen::MatrixXd Q = Eigen::Vector2d(1.0, 0.1).asDiagonal();
  const Eigen::MatrixXd R = Eigen::MatrixXd::Constant(1, 1, 0.01);
  const DareResult res = solve_dare(A, B, Q, R);
  ASSERT_TRUE(res.converged);
  EXPECT_LT(dare_residual(A, B, Q, R, res.P).cwiseAbs().maxCoeff(), 1e-9 * res.P.cwiseAbs().maxCoeff());
  // The LQR gain K = (R + B'PB)^{-1} B'PA makes M = A - BK Schur stable. x'Px is its Lyapunov
  // function: the DARE is M'PM - P = -(Q + K'RK), so with P > 0 and Q + K'RK > 0 it decreases
  // strictly along x+ = M x, hence every eigenvalue of M lies inside the unit circle.
  const Eigen::MatrixXd K = (R + B.transpose() * res.P * B).inverse() * B.transpose() * res.P * A;
  const Eigen::MatrixXd M = A - B * K, D = Q + K.transpose() * R * K;
  EXPECT_LT((M.transpose() * res.P * M - res.P + D).cwiseAbs().maxCoeff(), 1e-9 * res.P.cwiseAbs().maxCoeff());
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(res.P).info(), Eigen::Success);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(D).info(), Eigen::Success);
  // The negative control: the open loop (K = 0) is a double integrator, not Schur stable, and the
  // same identity fails for it.
  EXPECT_GT((A.transpose() * res.P * A - res.P + Q).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((res.P - res.P.transpose()).norm(), 1e-12 * res.P.norm());
}

TEST(Dare, RandomStabilizableSystemsHaveSmallResidual) {
  Rng rng(12);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::MatrixXd A(3, 3), B(3, 2);
    for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = rng.uniform(-1, 1);
    for (Eigen::Index i = 0; i < B.size(); ++i) B.data()[i] = rng.uniform(-1, 1);
    const Eigen::MatrixXd Q = Eigen::Vector3d(10, 10, 1).asDiagonal();
    const Eigen::MatrixXd R = Eigen::Vector2d(0.1, 0.1).asDiagonal();
    const DareResult res = solve_dare(A, B, Q, R);
    ASSERT_TRUE(res.converged) << trial;
    EXPECT_LT(res.residual, 1e-10) << trial;
  }
}

TEST(Dare, UnicycleAtRestIsNotStabilizableAndFallsBack) {
  // Exact unicycle at (x_ref, u = 0): A = I, B = dt [[1, 0], [0, 0], [0, 1]]: y is unreachable.
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(3, 3), B = Eigen::MatrixXd::Zero(3, 2);
  B(0, 0) = 0.1;
  B(2, 1) = 0.1;
  const DareResult res =
      solve_dare(A, B, Eigen::Vector3d(10, 10, 1).asDiagonal(), Eigen::Vector2d(0.1, 0.1).asDiagonal());
  EXPECT_FALSE(res.converged);
}

TEST(TerminalCost, FallbackIsScaledQWithItsReasonRecorded) {
  // A network that is the exact unicycle's linearization at theta = 0: f = (v, 0, omega).
  Mlp m;
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  m.in_mean = Eigen::VectorXd::Zero(5);
  m.in_std = Eigen::VectorXd::Ones(5);
  m.out_mean = Eigen::VectorXd::Zero(3);
  m.out_std = Eigen::VectorXd::Ones(3);
  Layer L;
  L.W = Eigen::MatrixXd::Zero(3, 5);
  L.W(0, 3) = 1.0;
  L.W(2, 4) = 1.0;
  L.b = Eigen::VectorXd::Zero(3);
  m.layers = {L};
  NetworkDynamics dyn(m);
  const TerminalCostSettings st;
  const TerminalCost tc =
      terminal_cost(dyn, Integrator::Euler, 0.1, Vec3(0, 1, 0), Vec3(10, 10, 1), Vec2(0.1, 0.1), st);
  EXPECT_EQ(tc.source, "fallback_scaled_Q");
  EXPECT_FALSE(tc.reason.empty());
  EXPECT_EQ(tc.P, Mat3(Vec3(500, 500, 50).asDiagonal()));  // the default fallback P = 50 Q
  EXPECT_NEAR(tc.Bd(0, 0), 0.1, 1e-15);
  EXPECT_NEAR(tc.Ad(1, 1), 1.0, 1e-15);
  // Made stabilizable (ydot depends on theta, as when driving), the DARE is used.
  m.layers[0].W(1, 2) = 0.5;
  NetworkDynamics dyn2(m);
  const TerminalCost tc2 =
      terminal_cost(dyn2, Integrator::Euler, 0.1, Vec3(0, 1, 0), Vec3(10, 10, 1), Vec2(0.1, 0.1), st);
  EXPECT_EQ(tc2.source, "dare");
  EXPECT_LT(tc2.dare.residual, 1e-10);
}

}  // namespace
}  // namespace dmpc
