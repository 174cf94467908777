// The one map between (x, y, theta, v, omega) and a kinematics network (model/kinematics_map.hpp):
// periodic heading features and a body-frame model, with exact Jacobians and contracted Hessians
// at headings on both sides of the +-pi wrap, and the raw-theta map of older files unchanged.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

Mlp map_mlp(const std::vector<std::string>& inputs, OutputFrame frame, std::uint64_t seed) {
  Mlp m = test::random_mlp({static_cast<int>(inputs.size()), 16, 3}, Activation::Tanh, 0.2, seed);
  m.input_names = inputs;
  m.output_names = frame == OutputFrame::Body ? body_output_names() : world_output_names();
  return m;
}

Eigen::MatrixXd full_jacobian(Dynamics& d, const Eigen::VectorXd& z) {
  Mat3 Fx;
  Mat32 Fu;
  d.f(z.head<3>(), z.tail<2>(), Fx, Fu);
  Eigen::MatrixXd J(3, 5);
  J << Fx, Fu;
  return J;
}

// Finite differences of c' [Fx Fu]: the reference for f_hessian.
Eigen::MatrixXd hessian_fd(Dynamics& d, const Vec3& c, const Eigen::VectorXd& z) {
  return test::fd_jacobian(
      [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(full_jacobian(d, zz).transpose() * c); }, z);
}

struct Case {
  std::vector<std::string> inputs;
  OutputFrame frame;
};

const std::vector<Case> kPeriodic = {
    {{"sin_theta", "cos_theta", "v", "omega"}, OutputFrame::World},
    {{"x", "y", "sin_theta", "cos_theta", "v", "omega"}, OutputFrame::World},
    {{"v", "omega"}, OutputFrame::Body},
    {{"omega", "cos_theta", "v", "sin_theta"}, OutputFrame::Body},
};

TEST(KinematicsMap, JacobianAndHessianMatchFiniteDifferencesOnBothSidesOfTheWrap) {
  const Vec3 c(0.4, -1.3, 0.8);
  for (std::size_t i = 0; i < kPeriodic.size(); ++i) {
    const Mlp m = map_mlp(kPeriodic[i].inputs, kPeriodic[i].frame, 11 + i);
    NetworkDynamics d(m);
    for (double th : {M_PI - 1e-3, -M_PI + 1e-3, 0.7, -2.4}) {
      Eigen::VectorXd z(5);
      z << 0.3, -0.7, th, 0.6, -1.1;
      auto f = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(d.f(zz.head<3>(), zz.tail<2>())); };
      EXPECT_LT(test::jacobian_error(full_jacobian(d, z), test::fd_jacobian(f, z)), 1e-8) << i << " theta " << th;
      Mat5 H;
      d.f_hessian(z.head<3>(), z.tail<2>(), c, H);
      EXPECT_LT(test::jacobian_error(H, hessian_fd(d, c, z)), 1e-7) << i << " theta " << th;
      EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(KinematicsMap, AWrongDerivativeIsCaught) {
  // Negative controls: the sin/cos chain rule's curvature term and the body rotation's
  // heading term, each dropped, are caught by the same bounds.
  const Vec3 c(0.4, -1.3, 0.8);
  Eigen::VectorXd z(5);
  z << 0.3, -0.7, M_PI - 1e-3, 0.6, -1.1;
  for (const Case& k : {kPeriodic[0], kPeriodic[2]}) {
    const Mlp m = map_mlp(k.inputs, k.frame, 5);
    NetworkDynamics d(m);
    Mat5 H;
    d.f_hessian(z.head<3>(), z.tail<2>(), c, H);
    const Eigen::MatrixXd H_fd = hessian_fd(d, c, z);
    ASSERT_LT(test::jacobian_error(H, H_fd), 1e-7);
    Mat5 wrong = H;
    wrong(2, 2) *= 1.01;
    EXPECT_GT(test::jacobian_error(wrong, H_fd), 1e-5);
    Eigen::MatrixXd J = full_jacobian(d, z);
    auto f = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(d.f(zz.head<3>(), zz.tail<2>())); };
    const Eigen::MatrixXd J_fd = test::fd_jacobian(f, z);
    J(1, 2) *= 1.01;  // a 1 % error in d ydot / d theta
    EXPECT_GT(test::jacobian_error(J, J_fd), 1e-4);
  }
}

TEST(KinematicsMap, PeriodicModelsAreContinuousAcrossTheWrapAndRawThetaIsNot) {
  const Vec2 u(0.6, -1.1);
  for (std::size_t i = 0; i < kPeriodic.size(); ++i) {
    const Mlp m = map_mlp(kPeriodic[i].inputs, kPeriodic[i].frame, 21 + i);
    NetworkDynamics d(m);
    const Vec3 a = d.f(Vec3(0.3, -0.7, M_PI - 1e-9), u), b = d.f(Vec3(0.3, -0.7, -M_PI + 1e-9), u);
    EXPECT_LT((a - b).norm(), 1e-7) << i;
    // 2 pi periodic: the same rates a full turn later.
    const Vec3 e = d.f(Vec3(0.3, -0.7, 0.4 + 2 * M_PI), u), g = d.f(Vec3(0.3, -0.7, 0.4), u);
    EXPECT_LT((e - g).norm(), 1e-12) << i;
  }
  // Negative control: the raw-theta network of older files jumps at the wrap.
  const Mlp raw = map_mlp({"x", "y", "theta", "v", "omega"}, OutputFrame::World, 3);
  NetworkDynamics d(raw);
  EXPECT_GT((d.f(Vec3(0.3, -0.7, M_PI - 1e-9), u) - d.f(Vec3(0.3, -0.7, -M_PI + 1e-9), u)).norm(), 1e-3);
}

TEST(KinematicsMap, ABodyFrameModelWithoutPoseInputsIsRotationEquivariant) {
  const Mlp m = map_mlp({"v", "omega"}, OutputFrame::Body, 9);
  NetworkDynamics d(m);
  const Vec2 u(0.6, -1.1);
  const Vec3 f0 = d.f(Vec3(0, 0, 0), u);
  for (double th : {0.5, 2.0, -3.0, M_PI}) {
    Vec3 x(1.0, -2.0, 0.0), r = f0;
    rotate_example(th, x, r);
    const Vec3 f = d.f(Vec3(5.0, 7.0, th), u);  // any position
    EXPECT_LT((f - r).norm(), 1e-14) << th;
  }
  const KinematicsMap k = KinematicsMap::of(m, "w.json");
  EXPECT_EQ(k.raw_columns(), (std::vector<std::string>{"theta", "v", "omega"}));
  EXPECT_FALSE(k.is_plain());
  // to_network inverts to_world.
  const Vec3 g(0.3, -0.2, 0.9);
  EXPECT_LT((k.to_network(k.to_world(g, 2.1), 2.1) - g).norm(), 1e-15);
}

TEST(KinematicsMap, TheMapOfOlderFilesIsPlainAndNamesAreChecked) {
  EXPECT_TRUE(KinematicsMap::of(map_mlp({"x", "y", "theta", "v", "omega"}, OutputFrame::World, 1), "w").is_plain());
  EXPECT_FALSE(
      KinematicsMap::of(map_mlp({"sin_theta", "cos_theta", "v", "omega"}, OutputFrame::World, 1), "w").is_plain());
  auto message = [](const std::vector<std::string>& in, const std::vector<std::string>& out) {
    Mlp m = test::random_mlp({static_cast<int>(in.size()), 4, 3}, Activation::Tanh, 0.2, 1);
    m.input_names = in;
    m.output_names = out;
    try {
      KinematicsMap::of(m, "w.json");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({"sin_theta", "v"}, world_output_names()),
            "w.json: inputs: the controller needs 'omega' among the inputs, got [sin_theta,v]");
  EXPECT_NE(message({"tan_theta", "v", "omega"}, world_output_names()).find("'tan_theta' is not one of"),
            std::string::npos);
  EXPECT_NE(message({"v", "omega"}, {"xdot_body", "ydot", "thetadot"}).find("w.json: outputs:"), std::string::npos);
}

// The body velocity state (v_b, omega_b) as inputs: read from the given velocity, named by the
// dataset's previous-rate columns for predict; the pose-only input refuses such a map rather than
// give it a zero velocity.
TEST(KinematicsMap, AVelocityStateMapReadsTheVelocityAndThePoseOnlyInputRefusesIt) {
  const KinematicsMap m = KinematicsMap::of({"omega_b", "v", "omega", "v_b"}, OutputFrame::Body, "vel.json");
  EXPECT_TRUE(m.has_velocity());
  EXPECT_FALSE(m.is_plain());
  EXPECT_EQ(m.raw_columns(), (std::vector<std::string>{"theta", "v", "omega", "prev_xdot_body", "prev_thetadot"}));
  Eigen::VectorXd in(4);
  m.input(Eigen::Vector3d(1, 2, 0.3), Eigen::Vector2d(0.5, -0.2), Eigen::Vector2d(0.4, 0.1), in);
  EXPECT_EQ(in, Eigen::Vector4d(0.1, 0.5, -0.2, 0.4));
  EXPECT_THROW(m.input(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero(), in), std::logic_error);
  const KinematicsMap k = KinematicsMap::of({"v", "omega"}, OutputFrame::Body, "k.json");
  EXPECT_FALSE(k.has_velocity());
  Eigen::VectorXd a(2), b(2);
  k.input(Eigen::Vector3d(1, 2, 0.3), Eigen::Vector2d(0.5, -0.2), a);
  k.input(Eigen::Vector3d(1, 2, 0.3), Eigen::Vector2d(0.5, -0.2), Eigen::Vector2d(9, 9), b);
  EXPECT_EQ(a, b);  // a kinematic map ignores the velocity
}

}  // namespace
}  // namespace dmpc
