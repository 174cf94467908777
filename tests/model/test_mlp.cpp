#include <gtest/gtest.h>

#include "dropout_mpc/model/mlp.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

// A 2-2-1 sigmoid network small enough to evaluate by hand.
Mlp tiny() {
  Mlp m;
  m.input_names = {"a", "b"};
  m.output_names = {"y"};
  m.activation = Activation::Sigmoid;
  m.dropout_p = 0.5;
  m.dropout_sites = {0, 1};
  m.in_mean = Eigen::Vector2d(1.0, -1.0);
  m.in_std = Eigen::Vector2d(2.0, 0.5);
  m.out_mean = Eigen::VectorXd::Constant(1, 0.25);
  m.out_std = Eigen::VectorXd::Constant(1, 3.0);
  Layer l0;
  l0.W.resize(2, 2);
  l0.W << 1.0, -2.0, 0.5, 1.5;
  l0.b = Eigen::Vector2d(0.1, -0.2);
  Layer l1;
  l1.W.resize(1, 2);
  l1.W << 2.0, -1.0;
  l1.b = Eigen::VectorXd::Constant(1, 0.3);
  m.layers = {l0, l1};
  return m;
}

double sig(double h) { return 1.0 / (1.0 + std::exp(-h)); }

TEST(Mlp, HandComputedForwardFullNetwork) {
  const Mlp m = tiny();
  MlpWorkspace ws(m);
  Eigen::VectorXd y(1);
  mlp_forward(m, nullptr, Eigen::Vector2d(3.0, 0.0), ws, y);
  // z0 = ((3-1)/2, (0+1)/0.5) = (1, 2); h = (1-4+0.1, 0.5+3-0.2) = (-2.9, 3.3)
  const double z1a = sig(-2.9), z1b = sig(3.3);
  const double expected = 0.25 + 3.0 * (2.0 * z1a - 1.0 * z1b + 0.3);
  EXPECT_NEAR(y[0], expected, 1e-15);
}

TEST(Mlp, HandComputedForwardWithMaskScalesKeptUnitsByInverseKeepProbability) {
  const Mlp m = tiny();
  MlpWorkspace ws(m);
  DropoutMask mask;
  init_mask(m, mask);
  // p = 0.5: kept elements are multiplied by 1/(1-p) = 2. Drop input b and hidden unit 0.
  mask.scale[0] << 2.0, 0.0;
  mask.scale[1] << 0.0, 2.0;
  Eigen::VectorXd y(1);
  mlp_forward(m, &mask, Eigen::Vector2d(3.0, 0.0), ws, y);
  // a0 = (2*1, 0) = (2, 0); h = (2+0.1, 1-0.2) = (2.1, 0.8); a1 = (0, 2*sig(0.8))
  const double expected = 0.25 + 3.0 * (-1.0 * 2.0 * sig(0.8) + 0.3);
  EXPECT_NEAR(y[0], expected, 1e-15);
}

TEST(Mlp, MaskDrawsFollowInvertedDropout) {
  const Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, 1);
  DropoutMask mask;
  init_mask(m, mask);
  int zeros = 0, total = 0;
  for (std::uint64_t s = 0; s < 200; ++s) {
    Rng rng(7, s);
    draw_mask(m, 0.2, rng, mask);
    for (const auto& v : mask.scale)
      for (Eigen::Index i = 0; i < v.size(); ++i) {
        ASSERT_TRUE(v[i] == 0.0 || v[i] == 1.0 / 0.8) << v[i];
        zeros += v[i] == 0.0;
        ++total;
      }
  }
  EXPECT_NEAR(static_cast<double>(zeros) / total, 0.2, 0.01);  // 7000 draws: std 0.005
  // The same key gives the same mask.
  DropoutMask a, b;
  Rng r1(3, 4, 5), r2(3, 4, 5);
  draw_mask(m, 0.2, r1, a);
  draw_mask(m, 0.2, r2, b);
  for (std::size_t l = 0; l < a.scale.size(); ++l) EXPECT_EQ(a.scale[l], b.scale[l]);
}

TEST(Mlp, ZeroDropoutMaskEqualsFullNetwork) {
  const Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.0, 2);
  MlpWorkspace ws(m);
  DropoutMask mask;
  Rng rng(1);
  draw_mask(m, 0.0, rng, mask);
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, -1, 1), y1(3), y2(3);
  mlp_forward(m, nullptr, x, ws, y1);
  mlp_forward(m, &mask, x, ws, y2);
  EXPECT_EQ(y1, y2);
}

struct JacCase {
  std::vector<int> widths;
  Activation act;
};

void PrintTo(const JacCase& c, std::ostream* os) {
  for (int w : c.widths) *os << w << "-";
  *os << activation_name(c.act);
}

class MlpJacobian : public ::testing::TestWithParam<JacCase> {};

TEST_P(MlpJacobian, MatchesCentralDifferencesAtRandomPointsAndMasks) {
  const auto& c = GetParam();
  const Mlp m = test::random_mlp(c.widths, c.act, 0.2, 11);
  MlpWorkspace ws(m);
  DropoutMask mask;
  Rng rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const bool masked = trial % 2 == 1;
    draw_mask(m, 0.2, rng, mask);
    Eigen::VectorXd x(m.n_in());
    for (int i = 0; i < m.n_in(); ++i) x[i] = rng.uniform(-3, 3);
    Eigen::VectorXd y(m.n_out());
    Eigen::MatrixXd J(m.n_out(), m.n_in());
    mlp_jacobian(m, masked ? &mask : nullptr, x, ws, y, J);
    auto f = [&](const Eigen::VectorXd& xi) {
      MlpWorkspace w2(m);
      Eigen::VectorXd o(m.n_out());
      mlp_forward(m, masked ? &mask : nullptr, xi, w2, o);
      return o;
    };
    const Eigen::MatrixXd J_fd = test::fd_jacobian(f, x);
    EXPECT_LT(test::jacobian_error(J, J_fd), 1e-7) << "trial " << trial << "\nJ=\n" << J << "\nfd=\n" << J_fd;
    // The forward value returned with the Jacobian is the forward pass.
    EXPECT_EQ(y, f(x));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Architectures, MlpJacobian,
    ::testing::Values(JacCase{{5, 30, 3}, Activation::Sigmoid}, JacCase{{5, 16, 12, 3}, Activation::Tanh},
                      JacCase{{5, 20, 20, 20, 3}, Activation::Sigmoid}, JacCase{{5, 25, 3}, Activation::Relu},
                      JacCase{{5, 25, 3}, Activation::Softplus}, JacCase{{5, 16, 12, 3}, Activation::Softplus},
                      JacCase{{5, 3}, Activation::Sigmoid}),
    [](const ::testing::TestParamInfo<JacCase>& i) {
      std::string n;
      for (int w : i.param.widths) n += std::to_string(w) + "_";
      return n + activation_name(i.param.act);
    });

// A workspace keeps its network's unmasked first-layer scaling for the one-hidden-layer Hessian;
// alternating input-dropout masks, the full network and the backward-only entry point must give
// bitwise what a fresh workspace gives every time.
TEST(MlpContractedHessian, AReusedWorkspaceGivesWhatAFreshOneGives) {
  const Mlp m = test::random_mlp({5, 9, 3}, Activation::Sigmoid, 0.3, 21);  // dropout at sites 0 and 1
  MlpWorkspace ws(m);
  DropoutMask mask;
  Rng rng(3);
  Eigen::VectorXd x(5), c(3), out(3), out0(3);
  Eigen::MatrixXd H(5, 5), H0(5, 5);
  c << 0.7, -1.2, 0.4;
  for (int t = 0; t < 6; ++t) {
    for (int i = 0; i < 5; ++i) x[i] = rng.uniform(-1, 1);
    draw_mask(m, 0.3, rng, mask);
    const DropoutMask* mk = t % 2 == 0 ? nullptr : &mask;
    MlpWorkspace fresh(m);
    mlp_contracted_hessian(m, mk, x, c, fresh, out0, H0);
    mlp_contracted_hessian(m, mk, x, c, ws, out, H);
    EXPECT_EQ(H, H0) << t;
    EXPECT_EQ(out, out0) << t;
    mlp_forward(m, mk, x, ws, out);
    mlp_contracted_hessian_backward(m, mk, c, ws, H);
    EXPECT_EQ(H, H0) << t;
  }
}

// The one-hidden-layer paths keep network constants (the last layer's transpose, the scaled first
// layer) in the workspace: one workspace alternating between two networks of the same shape must
// give bitwise what a fresh workspace gives for each.
TEST(MlpWorkspace, AlternatingBetweenTwoNetworksGivesWhatFreshWorkspacesGive) {
  const Mlp a = test::random_mlp({2, 30, 3}, Activation::Sigmoid, 0.2, 31);
  const Mlp b = test::random_mlp({2, 30, 3}, Activation::Sigmoid, 0.2, 32);
  MlpWorkspace ws(a);
  Eigen::VectorXd x(2), c(3), out(3), out0(3);
  Eigen::MatrixXd J(3, 2), J0(3, 2), H(2, 2), H0(2, 2);
  x << 0.4, -0.7;
  c << 1.0, -0.5, 2.0;
  for (int t = 0; t < 4; ++t) {
    const Mlp& m = t % 2 == 0 ? a : b;
    MlpWorkspace fresh(m);
    mlp_jacobian(m, nullptr, x, fresh, out0, J0);
    mlp_contracted_hessian_backward(m, nullptr, c, fresh, H0);
    mlp_jacobian(m, nullptr, x, ws, out, J);
    mlp_contracted_hessian_backward(m, nullptr, c, ws, H);
    EXPECT_EQ(out, out0) << t;
    EXPECT_EQ(J, J0) << t;
    EXPECT_EQ(H, H0) << t;
  }
}

// A linear prior (LinearPrior, the lag line of a residual model) adds W raw + b to the outputs
// of every path: the forward value is the network's plus the prior's, exactly; the Jacobian of
// both layer counts matches central differences, and the one without the prior's W is caught;
// the contracted Hessian is the network's (the prior is linear); MC-dropout masks move only the
// network's part.
TEST(MlpPrior, AddsItsLinearTermToEveryPathAndItsWeightToTheJacobian) {
  for (const std::vector<int>& widths : {std::vector<int>{4, 12, 3}, std::vector<int>{4, 8, 6, 3}}) {
    Mlp m = test::random_mlp(widths, Activation::Tanh, 0.2, 41);
    const Mlp plain = m;
    m.prior.type = "lag_line";
    m.prior.W = Eigen::MatrixXd::Zero(3, 4);
    m.prior.W(0, 0) = 0.6;
    m.prior.W(0, 2) = 0.35;
    m.prior.W(2, 1) = 0.4;
    m.prior.W(2, 3) = 0.55;
    m.prior.b = Eigen::Vector3d(0.01, 0.0, -0.02);
    MlpWorkspace ws(m), wp(plain);
    DropoutMask mask;
    init_mask(m, mask);
    Rng rng(9);
    const Eigen::Vector4d x(0.3, -0.8, 0.5, 0.2);
    const Eigen::Vector3d c(0.7, -1.1, 0.4);
    Eigen::VectorXd y(3), y0(3);
    Eigen::MatrixXd J(3, 4), J0(3, 4), H(4, 4), H0(4, 4);
    for (int t = 0; t < 2; ++t) {
      draw_mask(m, 0.2, rng, mask);
      const DropoutMask* mk = t == 0 ? nullptr : &mask;
      mlp_jacobian(m, mk, x, ws, y, J);
      mlp_jacobian(plain, mk, x, wp, y0, J0);
      const Eigen::Vector3d want = y0 + m.prior.W * x + m.prior.b;
      EXPECT_LT((y - want).cwiseAbs().maxCoeff(), 1e-15) << t;
      auto f = [&](const Eigen::VectorXd& xi) {
        MlpWorkspace w2(m);
        Eigen::VectorXd o(3);
        mlp_forward(m, mk, xi, w2, o);
        return o;
      };
      const Eigen::MatrixXd J_fd = test::fd_jacobian(f, x);
      EXPECT_LT(test::jacobian_error(J, J_fd), 1e-7) << t;
      EXPECT_GT(test::jacobian_error(J0, J_fd), 1e-2) << t;  // the network's alone: the prior's W missing
      mlp_contracted_hessian(m, mk, x, c, ws, y, H);
      mlp_contracted_hessian(plain, mk, x, c, wp, y0, H0);
      EXPECT_LT((H - H0).cwiseAbs().maxCoeff(), 1e-14) << t;
      EXPECT_LT((y - want).cwiseAbs().maxCoeff(), 1e-15) << t;
    }
  }
}

TEST(MlpJacobian, CheckCatchesAPerturbedJacobian) {
  const Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, 3);
  MlpWorkspace ws(m);
  Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, -0.5, 0.7), y(3);
  Eigen::MatrixXd J(3, 5);
  mlp_jacobian(m, nullptr, x, ws, y, J);
  auto f = [&](const Eigen::VectorXd& xi) {
    Eigen::VectorXd o(3);
    mlp_forward(m, nullptr, xi, ws, o);
    return o;
  };
  const Eigen::MatrixXd J_fd = test::fd_jacobian(f, x);
  ASSERT_LT(test::jacobian_error(J, J_fd), 1e-7);
  Eigen::MatrixXd J_bad = J;
  J_bad(1, 3) *= 1.001;  // a 0.1% error in one entry
  if (J(1, 3) == 0.0) J_bad(1, 3) = 1e-4;
  EXPECT_GT(test::jacobian_error(J_bad, J_fd), 1e-7);
  // A Jacobian off by the keep factor 1-p (forgetting the 1/(1-p) scaling) is caught too.
  Eigen::MatrixXd J_noscale = J * 0.8;
  EXPECT_GT(test::jacobian_error(J_noscale, J_fd), 1e-3);
}

}  // namespace
}  // namespace dmpc
