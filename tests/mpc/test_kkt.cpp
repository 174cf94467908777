// The first-order test of box_ddp with rate limits (kkt.hpp): NNLS against known solutions, the
// KKT residual zero at constructed KKT points where the per-knot projected gradient is not, and
// positive where a multiplier would need the wrong sign (a point that is not KKT is caught).
#include <gtest/gtest.h>

#include <Eigen/QR>

#include <cmath>
#include <cstdlib>
#include <vector>

#include "dropout_mpc/mpc/kkt.hpp"

namespace dmpc {
namespace {

TEST(Nnls, MatchesKnownSolutions) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2);
  Eigen::VectorXd b(2);
  b << 1.0, -1.0;
  Eigen::VectorXd x = nnls(A, b);
  EXPECT_NEAR(x[0], 1.0, 1e-14);
  EXPECT_EQ(x[1], 0.0);
  // Dependent columns: [1 1; 0 0] x = (2, 0): any split of 2 over x >= 0, residual 0.
  A << 1.0, 1.0, 0.0, 0.0;
  b << 2.0, 0.0;
  x = nnls(A, b);
  EXPECT_NEAR(x.sum(), 2.0, 1e-12);
  EXPECT_GE(x.minCoeff(), 0.0);
  // A 3 x 3 problem whose unconstrained solution has a negative entry (worked by hand): min over
  // x >= 0 of ||x - (1, -2, 3)|| with A = I is (1, 0, 3).
  A = Eigen::MatrixXd::Identity(3, 3);
  b.resize(3);
  b << 1.0, -2.0, 3.0;
  x = nnls(A, b);
  EXPECT_NEAR((x - Eigen::Vector3d(1.0, 0.0, 3.0)).norm(), 0.0, 1e-14);
}

// A warm start changes the work, not the answer: on random problems (more columns than rows,
// as in the polish's least-distance programs) the residual with any guessed passive set (all
// columns, none, a random half, one that empties) is the cold start's, and x stays >= 0.
TEST(Nnls, AWarmStartReachesTheColdStartsMinimum) {
  std::srand(11);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 6 + trial % 5, m = 4 + 2 * (trial % 7);
    const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, m);
    const Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    const double cold = (A * nnls(A, b) - b).norm();
    std::vector<bool> all(m, true), none(m, false), half(m), negative(m, false);
    for (int j = 0; j < m; ++j) half[j] = std::rand() % 2 == 0;
    const Eigen::VectorXd unconstrained = A.completeOrthogonalDecomposition().solve(-b);
    for (int j = 0; j < m; ++j) negative[j] = unconstrained[j] > 0.0;  // for -b: the wrong guess
    for (const std::vector<bool>* start : {&all, &none, &half, &negative}) {
      const Eigen::VectorXd x = nnls(A, b, 200, start);
      EXPECT_GE(x.minCoeff(), 0.0) << trial;
      EXPECT_NEAR((A * x - b).norm(), cold, 1e-10 * (1.0 + cold)) << trial;
    }
  }
}

// Four knots of v after p = 0 with w = 0.1 per knot: u_v = 0.1, 0.2, 0.3, 0.3 (knots 0-2 each at
// their upper rate bound, knot 3 free). Multipliers nu_0..nu_2 >= 0 on the rate rows explain the
// gradient g = -sum nu_k (e_k - e_{k-1}): g_k = nu_{k+1} - nu_k.
struct Chain {
  double u[8] = {0.1, 0.0, 0.2, 0.0, 0.3, 0.0, 0.3, 0.0};
  double g[8] = {0.0};
  Vec2 lo = Vec2(-1.0, -1.0), hi = Vec2(1.0, 1.0), p = Vec2::Zero(), w = Vec2(0.1, INFINITY);
  explicit Chain(const double nu[3]) {
    for (int k = 0; k < 4; ++k) g[2 * k] = (k + 1 < 3 ? nu[k + 1] : 0.0) - (k < 3 ? nu[k] : 0.0);
  }
  double residual() const { return box_rate_kkt_residual(u, g, 4, lo, hi, p, w); }
};

TEST(KktResidual, ZeroAtAKktPointWhereTheProjectedGradientIsNot) {
  // nu = (0, 1, 0): g_v = (1, -1, 0, 0). Knot 0 would descend by a smaller v, which knot 1's rate
  // row (knot 1 wants a larger v) forbids without moving knot 1 too: a KKT point.
  const double nu[3] = {0.0, 1.0, 0.0};
  const Chain c(nu);
  EXPECT_LT(c.residual(), 1e-14);
  // The per-knot projected gradient reads 1 there: knot 0 sits at the upper bound of its window
  // after p, and its slope points inwards (g_0 > 0), so the per-knot test counts it whole.
  const double per_knot = std::max(0.0, c.g[0]);
  EXPECT_EQ(per_knot, 1.0);
}

TEST(KktResidual, CatchesAPointThatNeedsAMultiplierOfTheWrongSign) {
  // nu = (1, -1, 0) gives g_v = (-2, 1, 0, 0): knot 1 would need nu_1 = -1 < 0, i.e. its upper
  // rate bound pulling it down. With nu >= 0 the residual is (0, 1 + nu_1 - nu_2, nu_2, 0) at
  // best (nu_0 = 2 + nu_1): least squares at nu = (2, 0, 1/2) leaves (0, 1/2, 1/2, 0).
  const double nu[3] = {1.0, -1.0, 0.0};
  const Chain c(nu);
  EXPECT_NEAR(c.residual(), 0.5, 1e-12);
  // A gradient that pushes every knot to a smaller v (inward from the upper rate bounds) cannot
  // be held by those bounds: the residual is the gradient's size.
  const double zero[3] = {0.0, 0.0, 0.0};
  Chain d(zero);
  for (int k = 0; k < 4; ++k) d.g[2 * k] = 0.5;
  EXPECT_NEAR(d.residual(), 0.5, 1e-12);
}

TEST(KktResidual, IsTheProjectedGradientForABoxAlone) {
  const double u[4] = {1.0, 0.0, -1.0, 0.3}, g[4] = {-2.0, 0.25, -0.5, 0.1};
  // Knot 0: v at its upper bound with g < 0 (held there), omega free (0.25). Knot 1: v at its
  // lower bound with g < 0 (descent is upwards, into the box: 0.5), omega free (0.1).
  EXPECT_NEAR(box_rate_kkt_residual(u, g, 2, Vec2(-1, -1), Vec2(1, 1), Vec2::Zero(), Vec2(INFINITY, INFINITY)), 0.5,
              1e-15);
}

}  // namespace
}  // namespace dmpc
