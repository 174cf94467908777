// The network input is built from the state by name (mpc/dynamics.hpp): any subset and order of
// (x, y, theta, v, omega), with the Jacobians and Hessians scattered back onto the full state.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

// Finite differences of c' [Fx Fu] at z = (x, u): the reference for f_hessian.
Eigen::MatrixXd contracted_hessian_fd(Dynamics& d, const Vec3& c, const Eigen::VectorXd& z) {
  auto g = [&](const Eigen::VectorXd& zz) {
    Mat3 A;
    Mat32 B;
    d.f(zz.head<3>(), zz.tail<2>(), A, B);
    Eigen::VectorXd out(5);
    out << (c.transpose() * A).transpose(), (c.transpose() * B).transpose();
    return out;
  };
  return test::fd_jacobian(g, z);
}

Mlp named_mlp(const std::vector<std::string>& inputs, std::uint64_t seed) {
  Mlp m = test::random_mlp({static_cast<int>(inputs.size()), 16, 3}, Activation::Tanh, 0.2, seed);
  m.input_names = inputs;
  m.output_names = {"xdot", "ydot", "thetadot"};
  return m;
}

TEST(NetworkInput, ASubsetModelHasExactDerivativesAndZeroColumnsForAbsentInputs) {
  const Mlp m = named_mlp({"theta", "v", "omega"}, 3);
  NetworkDynamics d(m);
  const Vec3 x(0.4, -1.2, 2.5);
  const Vec2 u(0.7, -0.3);
  Mat3 Fx;
  Mat32 Fu;
  d.f(x, u, Fx, Fu);
  auto f = [&](const Eigen::VectorXd& z) { return Eigen::VectorXd(d.f(z.head<3>(), z.tail<2>())); };
  Eigen::VectorXd z(5);
  z << x, u;
  const Eigen::MatrixXd J_fd = test::fd_jacobian(f, z);
  Eigen::MatrixXd J(3, 5);
  J << Fx, Fu;
  EXPECT_LT(test::jacobian_error(J, J_fd), 1e-8);
  EXPECT_EQ(Fx.col(0), Vec3::Zero());  // no x input
  EXPECT_EQ(Fx.col(1), Vec3::Zero());  // no y input
  EXPECT_GT(Fx.col(2).norm(), 0.0);
  // The contracted Hessian, against finite differences of c' J, with zero rows/columns for x, y.
  const Vec3 c(0.3, -1.1, 0.6);
  Mat5 H;
  d.f_hessian(x, u, c, H);
  EXPECT_LT(test::jacobian_error(H, contracted_hessian_fd(d, c, z)), 1e-7);
  EXPECT_EQ(H.row(0).norm() + H.row(1).norm(), 0.0);
}

TEST(NetworkInput, OrderOfTheNamedInputsDoesNotMatter) {
  // The same network with its input columns permuted gives the same dynamics.
  const Mlp a = named_mlp({"x", "y", "theta", "v", "omega"}, 5);
  Mlp b = a;
  b.input_names = {"omega", "theta", "x", "v", "y"};
  const int perm[5] = {4, 2, 0, 3, 1};  // b's input k is a's input perm[k]
  for (int k = 0; k < 5; ++k) {
    b.layers[0].W.col(k) = a.layers[0].W.col(perm[k]);
    b.in_mean[k] = a.in_mean[perm[k]];
    b.in_std[k] = a.in_std[perm[k]];
  }
  NetworkDynamics da(a), db(b);
  const Vec3 x(0.2, 0.9, -3.0);
  const Vec2 u(-0.4, 1.1);
  Mat3 Ax, Bx;
  Mat32 Au, Bu;
  EXPECT_LT((da.f(x, u, Ax, Au) - db.f(x, u, Bx, Bu)).norm(), 1e-14);
  EXPECT_LT((Ax - Bx).norm() + (Au - Bu).norm(), 1e-13);
}

TEST(NetworkInput, TheHeadingIsWrappedAndAModelWithoutACommandIsRefused) {
  const Mlp m = named_mlp({"theta", "v", "omega"}, 7);
  NetworkDynamics d(m);
  const Vec2 u(0.5, 0.5);
  EXPECT_EQ(d.f(Vec3(0, 0, 2.0 + 2 * M_PI), u), d.f(Vec3(0, 0, 2.0 + 2 * M_PI - 2 * M_PI), u));
  try {
    check_kinematics_model(named_mlp({"theta", "v"}, 1), "w.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("w.json: inputs: the controller needs 'omega'"), std::string::npos) << e.what();
  }
  try {
    check_kinematics_model(named_mlp({"theta", "v", "omega", "vx"}, 1), "w.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'vx' is not one of the controller's state and command"), std::string::npos)
        << e.what();
  }
}

TEST(UnicycleDynamics, DerivativesMatchFiniteDifferencesAndAWrongOneIsCaught) {
  UnicycleDynamics d(0.95, 0.9);
  const Vec3 x(0.3, -0.7, 2.2);
  const Vec2 u(0.6, -1.1);
  Mat3 Fx;
  Mat32 Fu;
  const Vec3 f = d.f(x, u, Fx, Fu);
  EXPECT_NEAR(f[0], 0.95 * 0.6 * std::cos(2.2), 1e-15);
  EXPECT_NEAR(f[2], 0.9 * -1.1, 1e-15);
  auto F = [&](const Eigen::VectorXd& z) { return Eigen::VectorXd(d.f(z.head<3>(), z.tail<2>())); };
  Eigen::VectorXd z(5);
  z << x, u;
  Eigen::MatrixXd J(3, 5);
  J << Fx, Fu;
  const Eigen::MatrixXd J_fd = test::fd_jacobian(F, z);
  EXPECT_LT(test::jacobian_error(J, J_fd), 1e-9);
  Eigen::MatrixXd wrong = J;
  wrong(1, 2) *= 1.01;  // a 1 % error in d ydot / d theta
  EXPECT_GT(test::jacobian_error(wrong, J_fd), 1e-4);
  const Vec3 c(0.4, -1.3, 0.8);
  Mat5 H;
  d.f_hessian(x, u, c, H);
  EXPECT_LT(test::jacobian_error(H, contracted_hessian_fd(d, c, z)), 1e-8);
  // Euler and RK4 steps through the shared integrator: RK4 is exact for a straight drive.
  const Vec3 xs = d.step(Integrator::RK4, 0.1, Vec3(0, 0, 0.5), Vec2(1.0, 0.0), nullptr, nullptr);
  EXPECT_NEAR(xs[0], 0.095 * std::cos(0.5), 1e-15);
  EXPECT_NEAR(xs[1], 0.095 * std::sin(0.5), 1e-15);
}

}  // namespace
}  // namespace dmpc
