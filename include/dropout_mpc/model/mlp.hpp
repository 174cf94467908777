#pragma once
/// @file mlp.hpp
/// A multilayer perceptron with input/output scaling and Monte-Carlo dropout.
///
/// For layers l = 0..L-1 with weights W_l (PyTorch nn.Linear shape [out][in]) and biases b_l:
///   z_0 = (raw - mu_in) / sigma_in
///   a_l = m_l .* z_l            (m_l = mask of site l: 0 or 1/(1-p); all ones without dropout)
///   h_l = W_l a_l + b_l
///   z_{l+1} = act(h_l) for l < L-1, z_L = h_{L-1}
///   out = mu_out + sigma_out .* z_L
/// The model is immutable and shared read-only; every evaluation uses a caller-owned workspace
/// that is preallocated, so evaluation allocates nothing.
#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dropout_mpc/util/enum_names.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

/// Softplus, log(1 + e^h), is relu made smooth: the MPC's solvers need a model whose optimum is
/// not on a kink (docs/solvers.md, issue 47).
enum class Activation { Sigmoid, Tanh, Relu, Softplus };

/// The activations' config names, one table (the train key and the weights file).
const EnumNames<Activation>& activation_names();
/// Parses "sigmoid" | "tanh" | "relu" | "softplus"; returns false for anything else.
bool parse_activation(const std::string& s, Activation& out);
std::string activation_name(Activation a);

/// Derivative of the activation expressed through its output y = act(h): y(1-y), 1-y^2, [y>0],
/// softplus 1 - e^-y (its slope is the logistic of h).
double activation_slope(Activation act, double y);
/// Second derivative through the output: y(1-y)(1-2y), -2y(1-y^2), 0, softplus s(1-s) with s its slope.
double activation_curvature(Activation act, double y);

struct Layer {
  Eigen::MatrixXd W;  ///< [out][in]
  Eigen::VectorXd b;  ///< [out]
};

/// The optional uncertainty calibration stored with a network (docs/uncertainty.md),
/// fitted by `dropout_mpc calibrate` for exactly this network (network_sha256, see mlp_io.hpp).
/// The residual is a variance of the kinematics model's rates in the robot's body frame
/// (j = along-track, cross-track, heading rate), growing with the command u = (v, omega):
///   r_j(u) = a_j + b_j v^2 + c_j omega^2          [(m/s)^2, (m/s)^2, (rad/s)^2]
/// control/calibration.hpp turns it into the predictive std of the next state over one period.
/// scale (per state component x, y, theta) is the post-hoc recalibration, fitted at scale_period.
/// The residual rate variance r(u) = a + b v^2 + c omega^2 in the body frame (above).
struct ResidualModel {
  Eigen::Vector3d a = Eigen::Vector3d::Zero(), b = a, c = a;
  Eigen::Vector3d variance(double v, double omega) const { return a + b * (v * v) + c * (omega * omega); }
};

struct UncertaintyCalibration {
  std::string network_sha256;
  ResidualModel residual;       ///< residual variance model, body frame
  nlohmann::json residual_fit;  ///< what the residual was fitted on, and how
  Eigen::VectorXd scale;        ///< per state component; empty: no post-hoc recalibration
  double scale_period = 0.0;    ///< control period [s] of the runs the scale was fitted on
  nlohmann::json scale_fit;     ///< what the scale was fitted on
  /// Split-conformal intervals (docs/uncertainty.md), fitted with the scale on the
  /// same runs: at level interval_levels[l], component j's interval is mean +- interval_q[l][j] s,
  /// s the calibrated std. Empty: no intervals (files before issue 22).
  std::vector<double> interval_levels;
  std::vector<Eigen::Vector3d> interval_q;
  bool has_scale() const { return scale.size() > 0; }
  bool has_intervals() const { return !interval_levels.empty(); }
};

/// An optional physics prior, linear in the network's raw inputs and added to its outputs:
/// out = f(raw) + W raw + b, so the network f learns what the prior misses. `train` with
/// "prior": "lag_line" fits the first-order lag line on the training split (kinematic_fit.hpp)
/// and trains f on its residual. Deterministic: MC dropout masks f only. Empty W: no prior.
struct LinearPrior {
  std::string type;    ///< "lag_line"
  Eigen::MatrixXd W;   ///< [out][in]
  Eigen::VectorXd b;   ///< [out]
  nlohmann::json fit;  ///< what it was fitted on
  bool empty() const { return W.size() == 0; }
};

/// The network: architecture, weights and scaling. Plain data; see mlp_io.hpp for the file.
struct Mlp {
  std::vector<std::string> input_names;
  std::vector<std::string> output_names;
  Activation activation = Activation::Sigmoid;
  double dropout_p = 0.0;
  std::vector<int> dropout_sites;  ///< layers whose input is dropped out (0 = network input)
  Eigen::VectorXd in_mean, in_std, out_mean, out_std;
  std::vector<Layer> layers;
  nlohmann::json training = nlohmann::json::object();  ///< optional metadata
  std::optional<UncertaintyCalibration> calibration;   ///< optional; older files have none
  LinearPrior prior;                                   ///< optional; empty in files without one

  int n_in() const { return static_cast<int>(layers.front().W.cols()); }
  int n_out() const { return static_cast<int>(layers.back().W.rows()); }
  int n_layers() const { return static_cast<int>(layers.size()); }
  bool is_site(int l) const;
};

/// One Monte-Carlo-dropout realization: for each layer, the per-element input multiplier
/// (0 or 1/(1-p)); an empty vector for a layer means "no dropout there". A default-constructed
/// mask (no vectors) is the full network.
struct DropoutMask {
  std::vector<Eigen::VectorXd> scale;
  bool empty() const { return scale.empty(); }
};

/// Preallocates `mask` for `mlp`'s sites (all ones); call once, then draw_mask reuses storage.
void init_mask(const Mlp& mlp, DropoutMask& mask);

/// Draws a Bernoulli mask: each input element of each site is zeroed with probability p, the kept
/// ones are scaled by 1/(1-p) (PyTorch's inverted dropout). p = 0 gives all ones.
void draw_mask(const Mlp& mlp, double p, Rng& rng, DropoutMask& mask);

/// Preallocated buffers for forward and Jacobian evaluation. A workspace serves one network, which
/// must not change while the workspace is in use: it keeps that network's constant first-layer
/// scaling (V below).
struct MlpWorkspace {
  std::vector<Eigen::VectorXd> a;  ///< layer inputs after masking
  std::vector<Eigen::VectorXd> z;  ///< z_0 .. z_L
  std::vector<Eigen::MatrixXd> G;  ///< backprop rows: G[l] = d out / d z_l, n_out x in_l
  Eigen::VectorXd out;
  // Second-order (forward-over-reverse) buffers, used by mlp_contracted_hessian only.
  std::vector<Eigen::VectorXd> gz;     ///< adjoint of z_l
  std::vector<Eigen::VectorXd> hdot;   ///< tangent of the pre-activation h_l
  std::vector<Eigen::VectorXd> zdot;   ///< tangent of z_l (masked in place)
  std::vector<Eigen::VectorXd> gh;     ///< adjoint of h_l
  std::vector<Eigen::VectorXd> ghdot;  ///< tangent of gh_l
  std::vector<Eigen::VectorXd> gzdot;  ///< tangent of gz_l
  Eigen::MatrixXd V, DV;               ///< one hidden layer: the scaled first-layer rows and their weighted copy
  Eigen::VectorXd
      d;  ///< one hidden layer, scratch: the Jacobian's m_1 .* act'(z_1), the Hessian's d_h of H = V' diag(d) V
  const Mlp* V_of = nullptr;    ///< the network whose unmasked V is in V (nullptr: none)
  Eigen::MatrixXd W1t;          ///< one hidden layer: the last layer's transpose
  const Mlp* W1t_of = nullptr;  ///< the network whose W_1' is in W1t (nullptr: none)
  // V and W1t are kept by the network's address: a workspace assumes that the weights of the
  // network it serves do not change (build a new workspace after changing them).
  explicit MlpWorkspace(const Mlp& mlp);
};

/// out = f(raw) for the masked network (mask may be nullptr or empty for the full network); every
/// function below includes the network's prior (LinearPrior) in out and in its Jacobian.
void mlp_forward(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                 MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out);

/// out = f(raw) and J = d out / d raw (n_out x n_in), by reverse accumulation over the layers.
void mlp_jacobian(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                  MlpWorkspace& ws, Eigen::Ref<Eigen::VectorXd> out, Eigen::Ref<Eigen::MatrixXd> J);

/// J at the point of the last mlp_forward on ws (its hidden layer outputs z_1 .. z_{L-1}, which
/// is all the backward pass reads): mlp_jacobian without its forward pass.
void mlp_jacobian_backward(const Mlp& mlp, const DropoutMask* mask, MlpWorkspace& ws, Eigen::Ref<Eigen::MatrixXd> J);

/// out = f(raw) and H = d^2 (c' out) / d raw^2 (n_in x n_in, symmetric) for a weight vector c
/// (n_out): the output-weighted Hessian that second-order DDP needs (c = the costate). Computed
/// by forward-over-reverse differentiation, one tangent per input direction; for one hidden layer
/// in closed form, H = V' diag(d) V with one term d_h per hidden unit.
void mlp_contracted_hessian(const Mlp& mlp, const DropoutMask* mask, const Eigen::Ref<const Eigen::VectorXd>& raw,
                            const Eigen::Ref<const Eigen::VectorXd>& c, MlpWorkspace& ws,
                            Eigen::Ref<Eigen::VectorXd> out, Eigen::Ref<Eigen::MatrixXd> H);

/// H at the point of the last mlp_forward on ws (again only z_1 .. z_{L-1} are read):
/// mlp_contracted_hessian without its forward pass.
void mlp_contracted_hessian_backward(const Mlp& mlp, const DropoutMask* mask,
                                     const Eigen::Ref<const Eigen::VectorXd>& c, MlpWorkspace& ws,
                                     Eigen::Ref<Eigen::MatrixXd> H);

}  // namespace dmpc
