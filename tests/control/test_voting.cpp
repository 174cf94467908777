#include <gtest/gtest.h>

#include "dropout_mpc/control/voting.hpp"

namespace dmpc {
namespace {

using V2 = Eigen::Vector2d;

TEST(Voting, HandComputedWeights) {
  // costs 1, 2, 3: mean 2, population std sqrt(2/3); z = -1.2247, 0, 1.2247; kappa = 1.
  const std::vector<double> c = {1.0, 2.0, 3.0};
  const auto w = vote_weights(c, {true, true, true}, 1.0);
  const double z = 1.0 / std::sqrt(2.0 / 3.0);
  const double e0 = std::exp(z), e1 = 1.0, e2 = std::exp(-z);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_NEAR(w[1], (e1 - e2) / (e0 - e2), 1e-15);
  EXPECT_DOUBLE_EQ(w[2], 0.0);
  const Vote v = vote(c, {true, true, true}, {V2(1, 0), V2(0, 1), V2(5, 5)}, 1.0, V2(9, 9));
  EXPECT_EQ(v.voters, 3);
  const double s = 1.0 + w[1];
  EXPECT_NEAR(v.u_ens[0], 1.0 / s, 1e-15);
  EXPECT_NEAR(v.u_ens[1], w[1] / s, 1e-15);
}

TEST(Voting, KappaSharpensTheVote) {
  const std::vector<double> c = {1.0, 2.0, 3.0, 10.0};
  const auto soft = vote_weights(c, {true, true, true, true}, 10.0);
  const auto sharp = vote_weights(c, {true, true, true, true}, 0.1);
  EXPECT_GT(soft[2], sharp[2]);
  EXPECT_DOUBLE_EQ(soft[0], 1.0);
  EXPECT_DOUBLE_EQ(sharp[0], 1.0);
}

TEST(Voting, SingleMemberGetsWeightOne) {
  const Vote v = vote({42.0}, {true}, {V2(0.2, -0.4)}, 1.0, V2(9, 9));
  EXPECT_EQ(v.weights, std::vector<double>{1.0});
  EXPECT_EQ(v.u_ens, V2(0.2, -0.4));
}

TEST(Voting, EqualCostsGiveEqualWeightsAndTheMean) {
  const Vote v = vote({3.0, 3.0, 3.0}, {true, true, true}, {V2(0, 0), V2(1, 0), V2(2, 3)}, 1.0, V2(9, 9));
  EXPECT_EQ(v.weights, (std::vector<double>{1.0, 1.0, 1.0}));
  EXPECT_NEAR(v.u_ens[0], 1.0, 1e-15);
  EXPECT_NEAR(v.u_ens[1], 1.0, 1e-15);
}

TEST(Voting, FailedAndNanMembersTakeNoPart) {
  const std::vector<double> c = {1.0, NAN, 2.0, 0.5, 3.0};
  const std::vector<bool> usable = {true, true, true, false, true};
  const std::vector<V2> u = {V2(1, 1), V2(7, 7), V2(2, 2), V2(8, 8), V2(3, 3)};
  const Vote v = vote(c, usable, u, 1.0, V2(9, 9));
  EXPECT_EQ(v.voters, 3);
  EXPECT_EQ(v.weights[1], 0.0);
  EXPECT_EQ(v.weights[3], 0.0);
  // The same as voting among members 0, 2, 4 alone.
  const Vote ref = vote({1.0, 2.0, 3.0}, {true, true, true}, {V2(1, 1), V2(2, 2), V2(3, 3)}, 1.0, V2(9, 9));
  EXPECT_EQ(v.u_ens, ref.u_ens);
  EXPECT_EQ(v.weights[0], ref.weights[0]);
  EXPECT_EQ(v.weights[4], ref.weights[2]);
  // A non-finite input also excludes the member.
  const Vote w = vote({1.0, 2.0}, {true, true}, {V2(NAN, 0), V2(2, 2)}, 1.0, V2(9, 9));
  EXPECT_EQ(w.voters, 1);
  EXPECT_EQ(w.u_ens, V2(2, 2));
}

TEST(Voting, NobodyVotesFallsBackToTheFullNetwork) {
  const Vote v = vote({NAN, 1.0}, {true, false}, {V2(1, 1), V2(2, 2)}, 1.0, V2(0.3, -0.1));
  EXPECT_EQ(v.voters, 0);
  EXPECT_EQ(v.u_ens, V2(0.3, -0.1));
  EXPECT_EQ(v.weights, (std::vector<double>{0.0, 0.0}));
}

TEST(Blend, WeightsAndSaturation) {
  const V2 lo(-1, -1.5), hi(1, 1.5);
  EXPECT_EQ(blend(V2(0.5, 1.0), V2(0.2, -1.0), 0.7, 0.3, lo, hi), V2(0.7 * 0.5 + 0.3 * 0.2, 0.7 * 1.0 - 0.3));
  EXPECT_EQ(blend(V2(0.9, 1.4), V2(1.0, 1.5), 0.9, 0.5, lo, hi), V2(1.0, 1.5));
  EXPECT_EQ(blend(V2(0.5, 1.0), V2(-1.0, 1.0), 1.0, 0.0, lo, hi), V2(0.5, 1.0));  // lambda = 1: neural MPC
}

TEST(Stats, MeanAndPopulationStd) {
  Eigen::Vector3d m, s;
  mean_and_std({Eigen::Vector3d(1, 0, 2), Eigen::Vector3d(3, 0, 2)}, m, s);
  EXPECT_EQ(m, Eigen::Vector3d(2, 0, 2));
  EXPECT_EQ(s, Eigen::Vector3d(1, 0, 0));
  mean_and_std({}, m, s);
  EXPECT_TRUE(std::isnan(s[0]));
}

}  // namespace
}  // namespace dmpc
