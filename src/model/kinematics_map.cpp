#include "dropout_mpc/model/kinematics_map.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/text.hpp"

namespace dmpc {

namespace {
constexpr int kMaxFeatures = 9;  // the features below, each at most once
const std::vector<std::string> kFeatureNames = {"x",         "y",         "theta", "v",      "omega",
                                                "sin_theta", "cos_theta", "v_b",   "omega_b"};
const std::vector<std::string> kZ = {"x", "y", "theta", "v", "omega"};
// The z index a raw feature copies (X .. Omega), or -1.
int raw_index(Feature f) { return static_cast<int>(f) <= static_cast<int>(Feature::Omega) ? static_cast<int>(f) : -1; }
// The index in z of a feature that copies one of z's components: z = (x, y, theta, v, omega)
// (NZ = 5), or (x, y, theta, v_b, omega_b, v, omega) (NZ = 7).
template <int NZ>
int z_index(Feature f) {
  switch (f) {
    case Feature::X:
      return 0;
    case Feature::Y:
      return 1;
    case Feature::Theta:
      return 2;
    case Feature::V:
      return NZ - 2;
    case Feature::Omega:
      return NZ - 1;
    case Feature::VB:
      return 3;
    case Feature::OmegaB:
      return 4;
    default:
      return 2;  // sin_theta, cos_theta: the heading (their slope is the caller's)
  }
}
}  // namespace

const std::vector<std::string>& world_output_names() {
  static const std::vector<std::string> n = {"xdot", "ydot", "thetadot"};
  return n;
}
const std::vector<std::string>& body_output_names() {
  static const std::vector<std::string> n = {"xdot_body", "ydot_body", "thetadot"};
  return n;
}

const std::vector<std::string>& KinematicsMap::output_names() const {
  return frame_ == OutputFrame::Body ? body_output_names() : world_output_names();
}

KinematicsMap KinematicsMap::of(const std::vector<std::string>& inputs, OutputFrame frame, const std::string& origin) {
  KinematicsMap m;
  m.frame_ = frame;
  m.input_names_ = inputs;
  for (const auto& name : inputs) {
    const auto it = std::find(kFeatureNames.begin(), kFeatureNames.end(), name);
    if (it == kFeatureNames.end())
      throw InputError(origin + ": inputs: '" + name + "' is not one of the controller's features [" +
                       join(kFeatureNames, ",") + "] (got [" + join(inputs, ",") + "])");
    const Feature f = static_cast<Feature>(it - kFeatureNames.begin());
    if (std::find(m.features_.begin(), m.features_.end(), f) != m.features_.end())
      throw InputError(origin + ": inputs: duplicate name '" + name + "'");
    m.features_.push_back(f);
  }
  for (Feature need : {Feature::V, Feature::Omega})
    if (std::find(m.features_.begin(), m.features_.end(), need) == m.features_.end())
      throw InputError(origin + ": inputs: the controller needs '" + kFeatureNames[static_cast<int>(need)] +
                       "' among the inputs, got [" + join(inputs, ",") + "]");
  m.velocity_ = std::any_of(m.features_.begin(), m.features_.end(),
                            [](Feature f) { return f == Feature::VB || f == Feature::OmegaB; });
  m.plain_ = frame == OutputFrame::World &&
             std::all_of(m.features_.begin(), m.features_.end(), [](Feature f) { return raw_index(f) >= 0; });
  return m;
}

KinematicsMap KinematicsMap::of(const Mlp& mlp, const std::string& origin) {
  of(mlp.input_names, OutputFrame::World, origin);  // the inputs' errors first
  OutputFrame frame;
  if (mlp.output_names == world_output_names())
    frame = OutputFrame::World;
  else if (mlp.output_names == body_output_names())
    frame = OutputFrame::Body;
  else
    throw InputError(origin + ": outputs: the controller needs [" + join(world_output_names(), ",") +
                     "] (world frame) or [" + join(body_output_names(), ",") + "] (body frame), got [" +
                     join(mlp.output_names, ",") + "]");
  return of(mlp.input_names, frame, origin);
}

std::optional<KinematicsMap> KinematicsMap::try_of(const Mlp& mlp) {
  try {
    return of(mlp, "");
  } catch (const InputError&) {
    return std::nullopt;
  }
}

std::vector<std::string> KinematicsMap::raw_columns() const {
  std::vector<bool> used(5, false);
  for (Feature f : features_)
    if (f != Feature::VB && f != Feature::OmegaB) used[raw_index(f) >= 0 ? raw_index(f) : 2] = true;
  if (frame_ == OutputFrame::Body) used[2] = true;
  std::vector<std::string> out;
  for (int j = 0; j < 5; ++j)
    if (used[j]) out.push_back(kZ[j]);
  for (Feature f : {Feature::VB, Feature::OmegaB})
    if (std::find(features_.begin(), features_.end(), f) != features_.end())
      out.push_back(f == Feature::VB ? "prev_xdot_body" : "prev_thetadot");
  return out;
}

void KinematicsMap::input(const Eigen::Vector3d& x, const Eigen::Vector2d& u,
                          Eigen::Ref<Eigen::VectorXd, 0, Eigen::InnerStride<>> in) const {
  if (velocity_) throw std::logic_error("KinematicsMap::input: a velocity-state map needs the velocity");
  input(x, u, Eigen::Vector2d::Zero(), in);
}

void KinematicsMap::input(const Eigen::Vector3d& x, const Eigen::Vector2d& u, const Eigen::Vector2d& vel,
                          Eigen::Ref<Eigen::VectorXd, 0, Eigen::InnerStride<>> in) const {
  for (std::size_t k = 0; k < features_.size(); ++k) {
    double& v = in[static_cast<Eigen::Index>(k)];
    switch (features_[k]) {
      case Feature::X:
        v = x[0];
        break;
      case Feature::Y:
        v = x[1];
        break;
      case Feature::Theta:
        v = wrap_angle(x[2]);
        break;  // the wrap has derivative 1 almost everywhere
      case Feature::V:
        v = u[0];
        break;
      case Feature::Omega:
        v = u[1];
        break;
      case Feature::SinTheta:
        v = std::sin(x[2]);
        break;
      case Feature::CosTheta:
        v = std::cos(x[2]);
        break;
      case Feature::VB:
        v = vel[0];
        break;
      case Feature::OmegaB:
        v = vel[1];
        break;
    }
  }
}

Eigen::Vector3d KinematicsMap::to_world(const Eigen::Vector3d& g, double theta) const {
  if (frame_ == OutputFrame::World) return g;
  return rotate_planar(g, theta);
}

Eigen::Vector3d KinematicsMap::to_world(const Eigen::Vector3d& g, const HeadingTrig& t) const {
  if (frame_ == OutputFrame::World) return g;
  return rotate_planar(g, t.c, t.s);
}

Eigen::Vector3d KinematicsMap::to_network(const Eigen::Vector3d& r, double theta) const {
  if (frame_ == OutputFrame::World) return r;
  return unrotate_planar(r, theta);
}

Eigen::Vector3d KinematicsMap::network_costate(const Eigen::Vector3d& c, const HeadingTrig& t) const {
  if (frame_ == OutputFrame::World) return c;
  return unrotate_planar(c, t.c, t.s);  // R' c
}

void KinematicsMap::network_jacobian(const HeadingTrig& t, const Eigen::MatrixXd& J, Eigen::Matrix3d& Gx,
                                     Eigen::Matrix<double, 3, 2>& Gu, Eigen::Matrix<double, 3, 2>* Gv) const {
  Gx.setZero();
  Gu.setZero();
  if (Gv) {
    Gv->setZero();
    for (std::size_t k = 0; k < features_.size(); ++k) {
      if (features_[k] == Feature::VB) Gv->col(0) = J.col(static_cast<Eigen::Index>(k));
      if (features_[k] == Feature::OmegaB) Gv->col(1) = J.col(static_cast<Eigen::Index>(k));
    }
  }
  // Raw features: their column of J is the column of z (assigned, as before the periodic features).
  for (std::size_t k = 0; k < features_.size(); ++k) {
    const int j = raw_index(features_[k]);
    if (j < 0) continue;
    if (j < 3)
      Gx.col(j) = J.col(static_cast<Eigen::Index>(k));
    else
      Gu.col(j - 3) = J.col(static_cast<Eigen::Index>(k));
  }
  if (plain_) return;
  const double c = t.c, s = t.s;
  for (std::size_t k = 0; k < features_.size(); ++k) {
    if (features_[k] == Feature::SinTheta) Gx.col(2) += c * J.col(static_cast<Eigen::Index>(k));
    if (features_[k] == Feature::CosTheta) Gx.col(2) -= s * J.col(static_cast<Eigen::Index>(k));
  }
}

void KinematicsMap::to_world_jacobian(const HeadingTrig& t, const Eigen::Vector3d& g, Eigen::Matrix3d& Fx,
                                      Eigen::Matrix<double, 3, 2>& Fu, Eigen::Matrix<double, 3, 2>* Fv) const {
  if (frame_ != OutputFrame::Body) return;
  // f = R g: rotate the network's derivative rows, then add dR/dtheta g to the heading column.
  const double c = t.c, s = t.s;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 0) = c, R(0, 1) = -s, R(1, 0) = s, R(1, 1) = c;
  Fx = (R * Fx).eval();
  Fu = (R * Fu).eval();
  if (Fv) *Fv = (R * *Fv).eval();
  Fx(0, 2) += -s * g[0] - c * g[1];
  Fx(1, 2) += c * g[0] - s * g[1];
}

void KinematicsMap::jacobian(const HeadingTrig& t, const Eigen::Vector3d& g, const Eigen::MatrixXd& J,
                             Eigen::Matrix3d& Fx, Eigen::Matrix<double, 3, 2>& Fu,
                             Eigen::Matrix<double, 3, 2>* Fv) const {
  network_jacobian(t, J, Fx, Fu, Fv);
  to_world_jacobian(t, g, Fx, Fu, Fv);
}

template <int NZ>
void KinematicsMap::hessian(const HeadingTrig& t, const Eigen::Vector3d& cw, const Eigen::Vector3d& g,
                            const Eigen::MatrixXd& J, const Eigen::MatrixXd& Hg, Eigen::Matrix<double, NZ, NZ>& H,
                            const Eigen::Vector3d* c_net) const {
  static_assert(NZ == 5 || NZ == 7, "z = (x, y, theta, v, omega) or (x, y, theta, v_b, omega_b, v, omega)");
  if ((NZ == 7) != velocity_)
    throw std::logic_error("KinematicsMap::hessian: the velocity state is in z exactly for a velocity-state map");
  H.setZero();
  const std::size_t n = features_.size();
  if (plain_) {
    // Scatter from the network's inputs onto z; absent ones stay 0 (bitwise as before).
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = 0; b < n; ++b) H(z_index<NZ>(features_[a]), z_index<NZ>(features_[b])) = Hg(a, b);
    return;
  }
  const double c = t.c, s = t.s;
  // D = dphi/dz has one nonzero per row: feature k reads z_{col[k]} with slope w[k] (1 for a raw
  // component; cos, -sin for sin_theta, cos_theta at the heading). So D' Hg D is a scatter.
  int col[kMaxFeatures];
  double w[kMaxFeatures];
  for (std::size_t k = 0; k < n; ++k) {
    const bool periodic = features_[k] == Feature::SinTheta || features_[k] == Feature::CosTheta;
    col[k] = periodic ? 2 : z_index<NZ>(features_[k]);
    w[k] = !periodic ? 1.0 : (features_[k] == Feature::SinTheta ? c : -s);
  }
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b)
      H(col[a], col[b]) += w[a] * Hg(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) * w[b];
  // ct = R' c and its heading derivatives (World: ct = c, constant).
  Eigen::Vector3d ct = cw, ct_th = Eigen::Vector3d::Zero(), ct_thth = Eigen::Vector3d::Zero();
  if (frame_ == OutputFrame::Body) {
    ct = network_costate(cw, t);
    ct_th = Eigen::Vector3d(-s * cw[0] + c * cw[1], -c * cw[0] - s * cw[1], 0.0);
    ct_thth = Eigen::Vector3d(-ct[0], -ct[1], 0.0);
  }
  if (c_net) ct += *c_net;  // a weight on g itself: no heading derivative
  // The features' own curvature: d^2 sin = -sin, d^2 cos = -cos, weighted by (ct' J)_k.
  for (std::size_t k = 0; k < n; ++k) {
    const auto kk = static_cast<Eigen::Index>(k);
    if (features_[k] == Feature::SinTheta) H(2, 2) -= s * ct.dot(J.col(kk));
    if (features_[k] == Feature::CosTheta) H(2, 2) -= c * ct.dot(J.col(kk));
  }
  if (frame_ == OutputFrame::Body) {
    Eigen::Matrix<double, 1, NZ> a = Eigen::Matrix<double, 1, NZ>::Zero();  // ct_th' J D
    for (std::size_t k = 0; k < n; ++k) a[col[k]] += ct_th.dot(J.col(static_cast<Eigen::Index>(k))) * w[k];
    H.row(2) += a;
    H.col(2) += a.transpose();
    H(2, 2) += ct_thth.dot(g);
  }
}

template void KinematicsMap::hessian<5>(const HeadingTrig&, const Eigen::Vector3d&, const Eigen::Vector3d&,
                                        const Eigen::MatrixXd&, const Eigen::MatrixXd&, Eigen::Matrix<double, 5, 5>&,
                                        const Eigen::Vector3d*) const;
template void KinematicsMap::hessian<7>(const HeadingTrig&, const Eigen::Vector3d&, const Eigen::Vector3d&,
                                        const Eigen::MatrixXd&, const Eigen::MatrixXd&, Eigen::Matrix<double, 7, 7>&,
                                        const Eigen::Vector3d*) const;

void rotate_example(double phi, Eigen::Vector3d& x, Eigen::Vector3d& rates) {
  const Eigen::Vector3d p = rotate_planar(x, phi);
  x[0] = p[0];
  x[1] = p[1];
  x[2] = wrap_angle(x[2] + phi);
  rates = rotate_planar(rates, phi);
}

}  // namespace dmpc
