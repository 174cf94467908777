#include "dropout_mpc/mpc/shooting.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/angles.hpp"

namespace dmpc {

ShootingProblem::ShootingProblem(const MpcSettings& s, const Mlp& mlp)
    : ShootingProblem(s, std::make_unique<NetworkDynamics>(mlp)) {}

ShootingProblem::ShootingProblem(const MpcSettings& s, std::unique_ptr<Dynamics> dynamics)
    : s_(s), dyn_(std::move(dynamics)), xs_(s.N + 1), A_(s.N), B_(s.N), S_(s.N), block_(s.N), z_cache_(2 * s.n_blocks(), 0.0) {
  const int L = std::max(1, s_.block_length);
  for (int k = 0; k < s_.N; ++k) block_[k] = k < s_.block_free ? k : s_.block_free + (k - s_.block_free) / L;
  for (int i = 0; i < 3; ++i) {
    if (std::isfinite(s_.x_max[i])) box_rows_.emplace_back(i, true);
    if (std::isfinite(s_.x_min[i])) box_rows_.emplace_back(i, false);
  }
}

void ShootingProblem::set_mask(const DropoutMask* mask) {
  dyn_->set_mask(mask);
  invalidate();
}

void ShootingProblem::to_decision(const double* u, double* z) const {
  const int nb = s_.n_blocks();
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

void ShootingProblem::to_knots(const double* z, double* u) const {
  for (int k = 0; k < s_.N; ++k) {
    u[2 * k] = z[2 * block_[k]];
    u[2 * k + 1] = z[2 * block_[k] + 1];
  }
}

int ShootingProblem::n_terminal() const {
  switch (s_.terminal) {
    case TerminalConstraint::None: return 0;
    case TerminalConstraint::Equality: return 3;
    case TerminalConstraint::Ball: return 1;
  }
  return 0;
}

Vec3 ShootingProblem::error(const Vec3& x) const { return pose_difference(x, x_ref_); }

void ShootingProblem::rollout(const double* z, bool jacobians) {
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

double ShootingProblem::cost(const double* z, double* grad) {
  rollout(z, grad != nullptr);
  double J = 0.0;
  for (int k = 0; k < s_.N; ++k) {
    const Vec3 e = error(xs_[k]);
    const Vec2 u(z[2 * block_[k]], z[2 * block_[k] + 1]);
    J += e.dot(s_.Q.cwiseProduct(e)) + u.dot(s_.R.cwiseProduct(u));
  }
  const Vec3 eN = error(xs_[s_.N]);
  J += eN.dot(s_.P * eN);
  if (grad) {
    std::fill(grad, grad + n(), 0.0);
    Vec3 lambda = (s_.P + s_.P.transpose()) * eN;  // dJ/dx_N
    for (int k = s_.N - 1; k >= 0; --k) {
      const int b = block_[k];
      const Vec2 u(z[2 * b], z[2 * b + 1]);
      const Vec2 g = 2.0 * s_.R.cwiseProduct(u) + B_[k].transpose() * lambda;
      grad[2 * b] += g[0];
      grad[2 * b + 1] += g[1];
      lambda = 2.0 * s_.Q.cwiseProduct(error(xs_[k])) + A_[k].transpose() * lambda;
    }
  }
  return J;
}

void ShootingProblem::terminal_sensitivities() {
  Mat3 Phi = Mat3::Identity();  // dx_N / dx_{k+1}
  for (int k = s_.N - 1; k >= 0; --k) {
    S_[k] = Phi * B_[k];
    Phi = Phi * A_[k];
  }
}

void ShootingProblem::terminal(const double* z, double* c, double* jac) {
  rollout(z, jac != nullptr);
  const Vec3 eN = error(xs_[s_.N]);
  const int nz = n();
  if (s_.terminal == TerminalConstraint::Equality) {
    for (int i = 0; i < 3; ++i) c[i] = eN[i];
    if (jac) {
      terminal_sensitivities();
      std::fill(jac, jac + 3 * nz, 0.0);
      for (int i = 0; i < 3; ++i)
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

double ShootingProblem::terminal_violation(const double* z) {
  if (s_.terminal == TerminalConstraint::None) return 0.0;
  double c[3] = {0.0, 0.0, 0.0};
  terminal(z, c, nullptr);
  if (s_.terminal == TerminalConstraint::Equality) return std::max({std::abs(c[0]), std::abs(c[1]), std::abs(c[2])});
  // Ball: report the distance beyond the radius, in the state's units.
  const double r2 = c[0] + s_.ball_radius * s_.ball_radius;
  return std::max(0.0, std::sqrt(std::max(0.0, r2)) - s_.ball_radius);
}

void ShootingProblem::state_box(const double* z, double* c, double* jac) {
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
      Mat3 Phi = Mat3::Identity();
      for (int j = k - 1; j >= 0; --j) {
        const Mat32 S = Phi * B_[j];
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

}  // namespace dmpc
