// The network input is built from the state by name (mpc/dynamics.hpp): any subset and order of
// (x, y, theta, v, omega), with the Jacobians and Hessians scattered back onto the full state.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/rng.hpp"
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

// Softplus, the smooth relu (issue 47): the body-frame network's step Jacobians and contracted
// Hessian (box_ddp's exact model) against central differences, and relu's kink gone: the Hessian
// is not zero where relu's is.
TEST(NetworkInput, SoftplusHasExactFirstAndSecondDerivatives) {
  for (const Activation act : {Activation::Softplus, Activation::Relu}) {
    Mlp m = test::random_mlp({2, 16, 3}, act, 0.2, 17);
    m.input_names = {"v", "omega"};
    m.output_names = body_output_names();
    NetworkDynamics d(m);
    const Vec3 x(0.4, -1.2, 2.5), c(0.3, -1.1, 0.6);
    const Vec2 u(0.7, -0.3);
    Eigen::VectorXd z(5);
    z << x, u;
    Mat3 Fx;
    Mat32 Fu;
    d.f(x, u, Fx, Fu);
    Eigen::MatrixXd J(3, 5);
    J << Fx, Fu;
    auto f = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(d.f(zz.head<3>(), zz.tail<2>())); };
    EXPECT_LT(test::jacobian_error(J, test::fd_jacobian(f, z)), 1e-8) << activation_name(act);
    Mat5 H;
    d.f_hessian(x, u, c, H);
    EXPECT_LT(test::jacobian_error(H, contracted_hessian_fd(d, c, z)), 1e-7) << activation_name(act);
    // The input block: softplus curves; relu is linear in u between its kinks.
    const double Huu = H.bottomRightCorner(2, 2).norm();
    if (act == Activation::Softplus)
      EXPECT_GT(Huu, 1e-3);
    else
      EXPECT_EQ(Huu, 0.0);
  }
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
    KinematicsMap::of(named_mlp({"theta", "v"}, 1), "w.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("w.json: inputs: the controller needs 'omega'"), std::string::npos)
        << e.what();
  }
  try {
    KinematicsMap::of(named_mlp({"theta", "v", "omega", "vx"}, 1), "w.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'vx' is not one of the controller's features"), std::string::npos)
        << e.what();
  }
}

// Bitwise equality of two evaluations (value, Jacobians, contracted Hessian).
template <typename A, typename B>
bool same_bits(const A& a, const B& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

// The evaluation memo (Dynamics::reserve_memo): a slot's forward pass is reused only at bitwise
// the same point under the same mask, and then every result is bitwise what a fresh evaluation
// gives; another point, another slot, a reset mask or no slot recompute. A map whose Hessian needs
// the network Jacobian (periodic heading features, body frame) reuses the Jacobian too.
TEST(NetworkDynamicsMemo, ReusesAForwardPassOnlyAtBitwiseTheSamePointAndMask) {
  struct Case {
    std::vector<int> widths;
    std::vector<std::string> inputs;
    OutputFrame frame;
  };
  const std::vector<Case> cases = {
      {{5, 12, 3}, {"x", "y", "theta", "v", "omega"}, OutputFrame::World},
      {{5, 8, 7, 3}, {"x", "y", "theta", "v", "omega"}, OutputFrame::World},
      {{2, 12, 3}, {"v", "omega"}, OutputFrame::Body},
      {{6, 8, 7, 3}, {"x", "y", "sin_theta", "cos_theta", "v", "omega"}, OutputFrame::World}};
  for (const Case& cs : cases) {
    SCOPED_TRACE(::testing::PrintToString(cs.inputs) + " " + std::to_string(cs.widths.size() - 2));
    Mlp net = test::random_mlp(cs.widths, Activation::Sigmoid, 0.3, 5 + cs.widths.size());
    net.input_names = cs.inputs;
    net.output_names = cs.frame == OutputFrame::Body ? body_output_names() : world_output_names();
    NetworkDynamics d(net), fresh(net);
    const bool plain = d.map().is_plain();
    EXPECT_EQ(plain, cs.inputs.size() == 5);
    d.reserve_memo(4);
    DropoutMask mask;
    Rng rng(9);
    draw_mask(net, 0.3, rng, mask);
    d.set_mask(&mask);
    fresh.set_mask(&mask);
    const Vec3 x(0.4, -0.2, 2.9), c(0.7, -1.1, 0.3);
    Vec2 u(0.5, -0.8);
    Mat3 Fx, Fx0;
    Mat32 Fu, Fu0;
    Mat5 H, H0;
    // A Jacobian then a Hessian at xx in the current slot; `hit`: the Jacobian reuses the slot;
    // `kept`: the slot is a reserved one, so the Hessian reuses the Jacobian (when it needs it).
    auto expect_fresh = [&](const Vec3& xx, bool hit, bool kept = true) {
      const Vec3 f0 = fresh.f(xx, u, Fx0, Fu0);
      fresh.f_hessian(xx, u, c, H0);
      const long long h0 = d.memo_hits(), j0 = d.memo_jacobian_hits();
      const Vec3 f = d.f(xx, u, Fx, Fu);
      EXPECT_EQ(d.memo_hits(), h0 + (hit ? 1 : 0));
      d.f_hessian(xx, u, c, H);
      EXPECT_EQ(d.memo_jacobian_hits(), j0 + (kept && !plain ? 1 : 0));
      EXPECT_TRUE(same_bits(f, f0) && same_bits(Fx, Fx0) && same_bits(Fu, Fu0) && same_bits(H, H0));
    };
    d.memo_slot(2);
    EXPECT_TRUE(same_bits(d.f(x, u), fresh.f(x, u)));
    EXPECT_EQ(d.memo_hits(), 0);
    expect_fresh(x, true);  // the Jacobian and the Hessian reuse the forward pass
    EXPECT_EQ(d.memo_hits(), 2);
    // One ulp away in x and in v (a body-frame network reads no x): recomputed (a stale memo would
    // give the former point's values), then kept in the slot.
    const Vec3 x1(std::nextafter(x[0], 1.0), x[1], x[2]);
    u[0] = std::nextafter(u[0], 1.0);
    expect_fresh(x1, false);
    EXPECT_EQ(d.memo_hits(), 3);  // its Hessian reused its Jacobian's forward pass
    // Another slot holds nothing yet.
    d.memo_slot(3);
    expect_fresh(x1, false);
    // New mask contents, set again: the memo is cleared, so slot 3 recomputes under the new mask.
    draw_mask(net, 0.3, rng, mask);
    d.set_mask(&mask);
    fresh.set_mask(&mask);
    expect_fresh(x1, false);
    // No slot, or one beyond the reserved ones: nothing kept, nothing reused.
    for (const int slot : {-1, 4}) {
      d.memo_slot(slot);
      const long long h = d.memo_hits();
      d.f(x1, u);
      expect_fresh(x1, false, false);
      EXPECT_EQ(d.memo_hits(), h);
    }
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
  // With a yaw-rate bias (the plant's omega_bias): the heading rate gains it, the derivatives
  // are unchanged, and it is the plant's own vector field.
  UnicycleDynamics b(0.95, 0.9, -0.07);
  Mat3 Bx;
  Mat32 Bu;
  const Vec3 fb = b.f(x, u, Bx, Bu);
  EXPECT_NEAR(fb[2], 0.9 * -1.1 - 0.07, 1e-15);
  EXPECT_EQ(Bx, Fx);
  EXPECT_EQ(Bu, Fu);
  PlantParams p = test::ideal_plant();
  p.slip_v = 0.95;
  p.slip_omega = 0.9;
  p.omega_bias = -0.07;
  EXPECT_LT((jackal_derivative(p, x, u, Vec3::Zero()) - fb).norm(), 1e-15);
}

}  // namespace
}  // namespace dmpc
