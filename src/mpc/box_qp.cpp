// box_ddp's two small dense problems (box_ddp.hpp): the exact 2-D box QP of a knot's input
// step, and the projection of a stage Hessian onto the positive semidefinite cone.
#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "dropout_mpc/mpc/box_ddp.hpp"

namespace dmpc {

BoxQp2 solve_box_qp2(const Eigen::Matrix2d& H, const Vec2& g, const Vec2& lo, const Vec2& hi) {
  BoxQp2 r;
  auto q = [&](const Vec2& d) { return 0.5 * d.dot(H * d) + g.dot(d); };
  double best = INFINITY;
  // Interior candidate: the stationary point, a minimum only when H is positive definite.
  const double det = H(0, 0) * H(1, 1) - H(0, 1) * H(1, 0);
  if (H(0, 0) > 0.0 && det > 0.0) {
    const Vec2 du(-(H(1, 1) * g[0] - H(0, 1) * g[1]) / det, -(-H(1, 0) * g[0] + H(0, 0) * g[1]) / det);
    if ((du.array() > lo.array()).all() && (du.array() < hi.array()).all()) {
      r.du = du;
      return r;  // convex and interior: the global minimum
    }
  }
  // Otherwise the minimum lies on an edge: fix one input at a bound and minimize the other over
  // its range (at its stationary point if the edge is convex, else at an end). Corners are ends.
  for (int i = 0; i < 2; ++i) {
    const int j = 1 - i;
    for (const double b : {lo[i], hi[i]}) {
      Vec2 d;
      d[i] = b;
      for (const double c :
           {lo[j], hi[j], H(j, j) > 0.0 ? std::clamp(-(g[j] + H(j, i) * b) / H(j, j), lo[j], hi[j]) : lo[j]}) {
        d[j] = c;
        const double v = q(d);
        if (v < best) {
          best = v;
          r.du = d;
        }
      }
    }
  }
  // An input at a bound is clamped (its gain row is zero); the free one has H_jj > 0 by construction.
  for (int i = 0; i < 2; ++i) r.free[i] = r.du[i] > lo[i] && r.du[i] < hi[i];
  return r;
}

namespace {

// Projects the symmetric block W(idx, idx) of n indices onto the PSD cone in place; whether it changed.
/// One block of W (its indices idx) projected; n = Eigen::Dynamic for the larger blocks of the
/// velocity state's 7x7 (nb entries), which are rare enough not to need a fixed size.
template <int n, class W_t>
bool project_block(W_t& W, const int* idx, int nb = n) {
  using M = Eigen::Matrix<double, n, n>;
  M B(nb, nb);
  for (int i = 0; i < nb; ++i)
    for (int j = 0; j < nb; ++j) B(i, j) = W(idx[i], idx[j]);
  if (Eigen::LLT<M>(B).info() == Eigen::Success) return false;  // already positive definite
  Eigen::SelfAdjointEigenSolver<M> eig;
  if constexpr (n != Eigen::Dynamic && n <= 3)
    eig.computeDirect(B);  // closed form (Eigen's, for 2x2 and 3x3)
  else
    eig.compute(B);
  if (eig.eigenvalues().minCoeff() >= 0.0) return false;
  B = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).asDiagonal() * eig.eigenvectors().transpose();
  for (int i = 0; i < nb; ++i)
    for (int j = 0; j < nb; ++j) W(idx[i], idx[j]) = B(i, j);
  return true;
}

}  // namespace

template <int NZ>
bool project_psd(MatN<NZ, NZ>& W) {
  // The projection of a block-diagonal matrix is the block-diagonal of its blocks' projections
  // (its eigenvectors can be chosen blockwise). A stage Hessian is often block-diagonal: a model
  // that does not read x, y (a body-frame network) couples them with nothing but each other.
  // So split W's indices into the connected components of its nonzero off-diagonal entries and
  // project each component alone: a 5x5 eigensolve becomes a 2x2 and a 3x3 one.
  int comp[NZ];
  for (int i = 0; i < NZ; ++i) comp[i] = i;
  auto root = [&](int i) {
    while (comp[i] != i) i = comp[i];
    return i;
  };
  for (int i = 0; i < NZ; ++i)
    for (int j = i + 1; j < NZ; ++j)
      if (W(i, j) != 0.0 || W(j, i) != 0.0) comp[root(j)] = root(i);
  bool changed = false;
  bool done[NZ] = {};
  for (int i = 0; i < NZ; ++i) {
    if (done[i]) continue;
    int idx[NZ], n = 0;
    for (int j = i; j < NZ; ++j)
      if (root(j) == root(i)) {
        idx[n++] = j;
        done[j] = true;
      }
    switch (n) {
      case 1:
        if (W(i, i) < 0.0) W(i, i) = 0.0, changed = true;
        break;
      case 2:
        changed |= project_block<2>(W, idx);
        break;
      case 3:
        changed |= project_block<3>(W, idx);
        break;
      case 4:
        changed |= project_block<4>(W, idx);
        break;
      case 5:
        changed |= project_block<5>(W, idx);
        break;
      default:
        changed |= project_block<Eigen::Dynamic>(W, idx, n);
        break;
    }
  }
  return changed;
}

template bool project_psd<5>(MatN<5, 5>&);
template bool project_psd<7>(MatN<7, 7>&);

}  // namespace dmpc
