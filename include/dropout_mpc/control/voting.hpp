#pragma once
/// @file voting.hpp
/// The pure mathematics of Dropout MPC's decision (design.md §1 steps 3-5; paper eqs. 10-12).
#include <Eigen/Core>
#include <vector>

namespace dmpc {

/// A member votes when its solve is usable and its cost and first input are finite.
bool is_voter(bool usable, double cost, const Eigen::Vector2d& u0);

/// Voting weights over the members (eqs. 10-11):
///   z_i = (c_i - mean c) / std c   (population std over the voters; z = 0 if std = 0 or one voter)
///   w_i = exp(-z_i / kappa),  w_i <- (w_i - min w) / (max w - min w)   (all 1 if max = min)
/// Non-voters get weight 0 and take no part in the mean, std, min or max. kappa > 0.
std::vector<double> vote_weights(const std::vector<double>& costs, const std::vector<bool>& voters, double kappa);

struct Vote {
  std::vector<double> weights;  ///< per member, 0 for non-voters
  Eigen::Vector2d u_ens;        ///< sum w_i u_i / sum w_i, or u_nn when nobody votes
  int voters = 0;
};

/// Weighted ensemble input over the members' first inputs u0[i].
Vote vote(const std::vector<double>& costs, const std::vector<bool>& usable, const std::vector<Eigen::Vector2d>& u0,
          double kappa, const Eigen::Vector2d& u_nn);

/// u_final = sat(lambda u_nn + xi u_ens) into [u_min, u_max] (eq. 12).
Eigen::Vector2d blend(const Eigen::Vector2d& u_nn, const Eigen::Vector2d& u_ens, double lambda, double xi,
                      const Eigen::Vector2d& u_min, const Eigen::Vector2d& u_max);

/// Mean and population std per component of a set of states (NaN for an empty set); V is a
/// fixed-size vector (the pose, Eigen::Vector3d; the velocity state, Eigen::Vector2d).
template <class V>
void mean_and_std(const std::vector<V>& xs, V& mean, V& std);

/// The largest standard deviation of the positions ps along any direction: sqrt of the largest
/// eigenvalue of their population covariance (0 for fewer than two). The cautious controller's
/// margin is k times this at each knot: for a Gaussian reading of the spread, the distance to an
/// obstacle along any normal has at most this std.
double position_spread(const std::vector<Eigen::Vector2d>& ps);

}  // namespace dmpc
