#include "dropout_mpc/mpc/shooting.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"

namespace dmpc {

template <>
Vec3 state_error<3>(const Vec3& x, const Vec3& x_ref) {
  return pose_difference(x, x_ref);
}

template <>
Vec5 state_error<5>(const Vec5& x, const Vec5& x_ref) {
  Vec5 e;
  e << pose_difference(x.head<3>(), x_ref.head<3>()), x.tail<2>() - x_ref.tail<2>();
  return e;
}

template <int NX>
ShootingProblemT<NX>::ShootingProblemT(const OcpX& s, const Mlp& mlp, const MoveBlocking& blocking)
    : ShootingProblemT(s, network_dynamics<NX>(mlp), blocking) {}

template <int NX>
ShootingProblemT<NX>::ShootingProblemT(const OcpX& s, std::unique_ptr<DynamicsX> dynamics, const MoveBlocking& blocking)
    : s_(s),
      blocking_(blocking),
      dyn_(std::move(dynamics)),
      xs_(s.N + 1),
      A_(s.N),
      B_(s.N),
      S_(s.N),
      block_(s.N),
      margins_(s.N + 1, 0.0),
      z_cache_(2 * blocking.n_blocks(s.N), 0.0) {
  const int L = std::max(1, blocking_.length), F = blocking_.free;
  for (int k = 0; k < s_.N; ++k) block_[k] = k < F ? k : F + (k - F) / L;
  for (int i = 0; i < NX; ++i) {
    if (std::isfinite(s_.x_max[i])) box_rows_.emplace_back(i, true);
    if (std::isfinite(s_.x_min[i])) box_rows_.emplace_back(i, false);
  }
}

template <int NX>
void ShootingProblemT<NX>::set_mask(const DropoutMask* mask) {
  dyn_->set_mask(mask);
  invalidate();
}

template <int NX>
void ShootingProblemT<NX>::to_decision(const double* u, double* z) const {
  const int nb = blocking_.n_blocks(s_.N);
  std::vector<int> count(nb, 0);
  std::fill(z, z + 2 * nb, 0.0);
  for (int k = 0; k < s_.N; ++k) {
    z[2 * block_[k]] += u[2 * k];
    z[2 * block_[k] + 1] += u[2 * k + 1];
    ++count[block_[k]];
  }
  for (int b = 0; b < nb; ++b) {
    z[2 * b] /= count[b];
    z[2 * b + 1] /= count[b];
  }
}

template <int NX>
void ShootingProblemT<NX>::to_knots(const double* z, double* u) const {
  for (int k = 0; k < s_.N; ++k) {
    u[2 * k] = z[2 * block_[k]];
    u[2 * k + 1] = z[2 * block_[k] + 1];
  }
}

template <int NX>
int ShootingProblemT<NX>::n_terminal() const {
  switch (s_.terminal) {
    case TerminalConstraint::None:
      return 0;
    case TerminalConstraint::Equality:
      return NX;
    case TerminalConstraint::Ball:
      return 1;
  }
  return 0;
}

template <int NX>
VecN<NX> ShootingProblemT<NX>::error(const VecX& x) const {
  return state_error<NX>(x, x_ref_);
}

template <int NX>
void ShootingProblemT<NX>::rollout(const double* z, bool jacobians) {
  const bool same = cached_ && std::equal(z, z + n(), z_cache_.begin());
  if (same && (have_jac_ || !jacobians)) return;
  std::copy(z, z + n(), z_cache_.begin());
  xs_[0] = x0_;
  for (int k = 0; k < s_.N; ++k) {
    const Vec2 u(z[2 * block_[k]], z[2 * block_[k] + 1]);
    // Line-search points need no derivatives: the forward pass alone is ~3x cheaper.
    // Knot k's memo slots (Dynamics::reserve_memo): a Jacobian rollout after a forward one at
    // the same inputs reuses its network evaluations.
    xs_[k + 1] = jacobians ? dyn_->step(s_.integrator, s_.dt, xs_[k], u, &A_[k], &B_[k], k)
                           : dyn_->step(s_.integrator, s_.dt, xs_[k], u, nullptr, nullptr, k);
  }
  cached_ = true;
  have_jac_ = jacobians;
  ++rollouts_;
}

template <int NX>
double ShootingProblemT<NX>::state_cost(int k, const VecX& x, VecX* grad, MatX* hess) const {
  const VecX e = error(x);
  double c;
  if (k < s_.N) {
    c = e.dot(s_.Q.cwiseProduct(e));
    if (grad) *grad = 2.0 * s_.Q.cwiseProduct(e);
    if (hess) *hess = (2.0 * s_.Q).asDiagonal();
  } else {
    c = e.dot(s_.P * e);
    if (grad) *grad = (s_.P + s_.P.transpose()) * e;
    if (hess) *hess = s_.P + s_.P.transpose();
  }
  if (penalty_ && penalty_->rho > 0.0 && k >= 1) {
    const double rho = penalty_->rho;
    const std::size_t nob = s_.obstacles.size();
    for (std::size_t j = 0; j < nob; ++j) {
      const Obstacle& o = s_.obstacles[j];
      const Vec2 d = x.template head<2>() - o.center;
      const double dist = d.norm();
      const double g = o.radius + s_.robot_radius + s_.obstacle_margin + margins_[k] - dist;
      const double mu = penalty_->mu[k * nob + j];
      const double a = mu + rho * g;
      c += (std::max(0.0, a) * std::max(0.0, a) - mu * mu) / (2.0 * rho);
      if (a <= 0.0) continue;
      const Vec2 n = dist > 1e-12 ? Vec2(d / dist) : Vec2(1.0, 0.0);  // dg/dp = -n
      if (grad) grad->template head<2>() -= a * n;
      if (hess) hess->template topLeftCorner<2, 2>() += rho * n * n.transpose();
    }
  }
  return c;
}

template <int NX>
double ShootingProblemT<NX>::rate_cost(const Vec2& u, const Vec2& p, Vec2* grad_u) const {
  const Vec2 d = u - p;
  if (grad_u) *grad_u = 2.0 * s_.R_delta.cwiseProduct(d);
  return d.dot(s_.R_delta.cwiseProduct(d));
}

template <int NX>
void ShootingProblemT<NX>::rate_window(const Vec2& p, Vec2& lo, Vec2& hi) const {
  const Vec2 w = rate_width();
  lo = s_.u_min.cwiseMax(p - w);
  hi = s_.u_max.cwiseMin(p + w);
}

template <int NX>
int ShootingProblemT<NX>::n_rate_rows() const {
  return 2 * static_cast<int>(s_.du_max.array().isFinite().count()) * blocking_.n_blocks(s_.N);
}

template <int NX>
void ShootingProblemT<NX>::rate_constraints(const double* z, double* c, double* jac) const {
  const int nb = blocking_.n_blocks(s_.N), nz = n();
  const Vec2 w = rate_width();
  if (jac) std::fill(jac, jac + static_cast<std::size_t>(n_rate_rows()) * nz, 0.0);
  int row = 0;
  for (int b = 0; b < nb; ++b)
    for (int i = 0; i < 2; ++i) {
      if (!std::isfinite(w[i])) continue;  // no limit on this input
      const double before = b == 0 ? u_prev_[i] : z[2 * (b - 1) + i];
      const double d = z[2 * b + i] - before;
      for (const double sign : {1.0, -1.0}) {
        c[row] = sign * d - w[i];
        if (jac) {
          jac[row * nz + 2 * b + i] = sign;
          if (b > 0) jac[row * nz + 2 * (b - 1) + i] = -sign;
        }
        ++row;
      }
    }
}

template <int NX>
double ShootingProblemT<NX>::cost(const double* z, double* grad) {
  rollout(z, grad != nullptr);
  double J = 0.0;
  for (int k = 0; k < s_.N; ++k) {
    const Vec2 u(z[2 * block_[k]], z[2 * block_[k] + 1]);
    J += state_cost(k, xs_[k], nullptr, nullptr) + u.dot(s_.R.cwiseProduct(u));
  }
  const bool rate = (s_.R_delta.array() != 0.0).any();  // off: the sums above, unchanged
  if (rate)
    for (int k = 0; k < s_.N; ++k) {
      const Vec2 u(z[2 * block_[k]], z[2 * block_[k] + 1]);
      const Vec2 p = k == 0 ? u_prev_ : Vec2(z[2 * block_[k - 1]], z[2 * block_[k - 1] + 1]);
      J += rate_cost(u, p, nullptr);
    }
  VecX lambda;  // dJ/dx_N, then the costate
  J += state_cost(s_.N, xs_[s_.N], grad ? &lambda : nullptr, nullptr);
  if (grad) {
    std::fill(grad, grad + n(), 0.0);
    for (int k = s_.N - 1; k >= 0; --k) {
      const int b = block_[k];
      const Vec2 u(z[2 * b], z[2 * b + 1]);
      const Vec2 g = 2.0 * s_.R.cwiseProduct(u) + B_[k].transpose() * lambda;
      grad[2 * b] += g[0];
      grad[2 * b + 1] += g[1];
      VecX lx;
      state_cost(k, xs_[k], &lx, nullptr);
      lambda = lx + A_[k].transpose() * lambda;
    }
    if (rate)
      for (int k = 0; k < s_.N; ++k) {
        // d/du_k of (u_k - u_{k-1})' D (u_k - u_{k-1}), and minus it for u_{k-1}.
        const Vec2 u(z[2 * block_[k]], z[2 * block_[k] + 1]);
        const Vec2 p = k == 0 ? u_prev_ : Vec2(z[2 * block_[k - 1]], z[2 * block_[k - 1] + 1]);
        Vec2 g;
        rate_cost(u, p, &g);
        grad[2 * block_[k]] += g[0];
        grad[2 * block_[k] + 1] += g[1];
        if (k > 0) {
          grad[2 * block_[k - 1]] -= g[0];
          grad[2 * block_[k - 1] + 1] -= g[1];
        }
      }
  }
  return J;
}

template <int NX>
void ShootingProblemT<NX>::set_margins(const std::vector<double>& margins) {
  std::copy(margins.begin(), margins.end(), margins_.begin());
  invalidate();
}

template <int NX>
void ShootingProblemT<NX>::set_penalty(const ObstaclePenalty* penalty) {
  penalty_ = penalty;
  invalidate();
}

template <int NX>
void ShootingProblemT<NX>::obstacle_constraints(const double* z, double* c, double* jac) {
  rollout(z, jac != nullptr);
  const int nz = n();
  const int nob = static_cast<int>(s_.obstacles.size());
  if (jac) std::fill(jac, jac + static_cast<std::size_t>(n_obstacle_rows()) * nz, 0.0);
  for (int k = 1; k <= s_.N; ++k) {
    for (int j = 0; j < nob; ++j) {
      const Obstacle& o = s_.obstacles[j];
      const Vec2 d = xs_[k].template head<2>() - o.center;
      const double dist = d.norm();
      const int row = (k - 1) * nob + j;
      c[row] = o.radius + s_.robot_radius + s_.obstacle_margin + margins_[k] - dist;
      if (!jac) continue;
      // dg/du_i = -n' dp_k/du_i, dp_k/du_i = rows 0-1 of A_{k-1} ... A_{i+1} B_i (i < k).
      const Vec2 nrm = dist > 1e-12 ? Vec2(d / dist) : Vec2(1.0, 0.0);
      Eigen::Matrix<double, 1, NX> w = Eigen::Matrix<double, 1, NX>::Zero();
      w[0] = -nrm[0];
      w[1] = -nrm[1];  // dg/dx_k, then propagated back: dg/dx_{i+1}
      for (int i = k - 1; i >= 0; --i) {
        const Eigen::RowVector2d gu = w * B_[i];
        jac[row * nz + 2 * block_[i]] += gu[0];
        jac[row * nz + 2 * block_[i] + 1] += gu[1];
        w = w * A_[i];
      }
    }
  }
}

template <int NX>
double ShootingProblemT<NX>::obstacle_violation(const double* z) {
  const int m = n_obstacle_rows();
  if (m == 0) return 0.0;
  std::vector<double> g(m);
  obstacle_constraints(z, g.data(), nullptr);
  return std::max(0.0, *std::max_element(g.begin(), g.end()));
}

template <int NX>
void ShootingProblemT<NX>::terminal_sensitivities() {
  MatX Phi = MatX::Identity();  // dx_N / dx_{k+1}
  for (int k = s_.N - 1; k >= 0; --k) {
    S_[k] = Phi * B_[k];
    Phi = Phi * A_[k];
  }
}

template <int NX>
void ShootingProblemT<NX>::terminal(const double* z, double* c, double* jac) {
  rollout(z, jac != nullptr);
  const VecX eN = error(xs_[s_.N]);
  const int nz = n();
  if (s_.terminal == TerminalConstraint::Equality) {
    for (int i = 0; i < NX; ++i) c[i] = eN[i];
    if (jac) {
      terminal_sensitivities();
      std::fill(jac, jac + NX * nz, 0.0);
      for (int i = 0; i < NX; ++i)
        for (int k = 0; k < s_.N; ++k) {
          jac[i * nz + 2 * block_[k]] += S_[k](i, 0);
          jac[i * nz + 2 * block_[k] + 1] += S_[k](i, 1);
        }
    }
  } else if (s_.terminal == TerminalConstraint::Ball) {
    c[0] = eN.squaredNorm() - s_.ball_radius * s_.ball_radius;
    if (jac) {
      terminal_sensitivities();
      std::fill(jac, jac + nz, 0.0);
      for (int k = 0; k < s_.N; ++k) {
        const Vec2 g = 2.0 * S_[k].transpose() * eN;
        jac[2 * block_[k]] += g[0];
        jac[2 * block_[k] + 1] += g[1];
      }
    }
  }
}

template <int NX>
double ShootingProblemT<NX>::terminal_violation(const double* z) {
  if (s_.terminal == TerminalConstraint::None) return 0.0;
  double c[NX] = {};
  terminal(z, c, nullptr);
  if (s_.terminal == TerminalConstraint::Equality) {
    double m = std::abs(c[0]);  // std::max's rule: the first of the largest
    for (int i = 1; i < NX; ++i)
      if (m < std::abs(c[i])) m = std::abs(c[i]);
    return m;
  }
  // Ball: report the distance beyond the radius, in the state's units.
  const double r2 = c[0] + s_.ball_radius * s_.ball_radius;
  return std::max(0.0, std::sqrt(std::max(0.0, r2)) - s_.ball_radius);
}

template <int NX>
void ShootingProblemT<NX>::state_box(const double* z, double* c, double* jac) {
  rollout(z, jac != nullptr);
  const int nz = n();
  const int R = static_cast<int>(box_rows_.size());
  if (jac) std::fill(jac, jac + static_cast<std::size_t>(n_state_box()) * nz, 0.0);
  for (int k = 1; k <= s_.N; ++k) {
    for (int r = 0; r < R; ++r) {
      const auto [i, upper] = box_rows_[r];
      const int row = (k - 1) * R + r;
      c[row] = upper ? xs_[k][i] - s_.x_max[i] : s_.x_min[i] - xs_[k][i];
    }
    if (jac) {
      // dx_k/du_j = A_{k-1} ... A_{j+1} B_j for j < k.
      MatX Phi = MatX::Identity();
      for (int j = k - 1; j >= 0; --j) {
        const MatXU S = Phi * B_[j];
        for (int r = 0; r < R; ++r) {
          const auto [i, upper] = box_rows_[r];
          const double sign = upper ? 1.0 : -1.0;
          const int row = (k - 1) * R + r;
          jac[row * nz + 2 * block_[j]] += sign * S(i, 0);
          jac[row * nz + 2 * block_[j] + 1] += sign * S(i, 1);
        }
        Phi = Phi * A_[j];
      }
    }
  }
}

template class ShootingProblemT<3>;
template class ShootingProblemT<5>;

}  // namespace dmpc
