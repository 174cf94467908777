// The velocity-state layout (mpc/dynamics.hpp, VelocityNetworkDynamics): the state (x, y, theta,
// v_b, omega_b), exact Jacobians and contracted Hessians against finite differences (with a
// wrong derivative caught), one Euler step of the sample period being the network's own map,
// the OCP's gradient, and both solvers driving the 5-state model to a goal.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/mpc/dare.hpp"
#include "dropout_mpc/mpc/solver.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using Mat55 = MatN<5, 5>;
using Mat52 = MatN<5, 2>;
using Mat77 = MatN<7, 7>;

Mlp velocity_mlp(const std::vector<std::string>& inputs, std::uint64_t seed, Activation act = Activation::Tanh) {
  Mlp m = test::random_mlp({static_cast<int>(inputs.size()), 12, 3}, act, 0.2, seed);
  m.input_names = inputs;
  m.output_names = {"xdot_body", "ydot_body", "thetadot"};
  m.training = {{"sample_period", 0.15}};
  return m;
}

Eigen::VectorXd z_of(const Vec5& x, const Vec2& u) {
  Eigen::VectorXd z(7);
  z << x, u;
  return z;
}

// [Fx Fu] (5x7) of f at z, and its finite differences.
Eigen::MatrixXd jacobian(DynamicsT<5>& d, const Eigen::VectorXd& z) {
  Mat55 Fx;
  Mat52 Fu;
  d.f(Vec5(z.head<5>()), Vec2(z.tail<2>()), Fx, Fu);
  Eigen::MatrixXd J(5, 7);
  J << Fx, Fu;
  return J;
}
Eigen::MatrixXd jacobian_fd(DynamicsT<5>& d, const Eigen::VectorXd& z) {
  return test::fd_jacobian(
      [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(d.f(Vec5(zz.head<5>()), Vec2(zz.tail<2>()))); }, z);
}
// Finite differences of c' [Fx Fu]: the reference for f_hessian.
Eigen::MatrixXd hessian_fd(DynamicsT<5>& d, const Vec5& c, const Eigen::VectorXd& z) {
  return test::fd_jacobian([&](const Eigen::VectorXd& zz) { return Eigen::VectorXd(jacobian(d, zz).transpose() * c); },
                           z);
}

const std::vector<std::vector<std::string>> kInputSets = {
    {"v", "omega", "v_b", "omega_b"},
    {"sin_theta", "cos_theta", "v", "omega", "v_b", "omega_b"},
    {"omega_b", "x", "v", "y", "theta", "omega", "v_b"},
};

TEST(VelocityState, JacobianAndContractedHessianMatchFiniteDifferencesForEveryInputSet) {
  for (std::size_t s = 0; s < kInputSets.size(); ++s) {
    const Mlp m = velocity_mlp(kInputSets[s], 11 + s);
    VelocityNetworkDynamics d(m);
    const Vec5 x = (Vec5() << 0.4, -1.2, 2.5, 0.6, -0.3).finished();
    const Vec2 u(0.7, -0.4);
    const Eigen::VectorXd z = z_of(x, u);
    const Eigen::MatrixXd J = jacobian(d, z), J_fd = jacobian_fd(d, z);
    EXPECT_LT(test::jacobian_error(J, J_fd), 1e-8) << s;
    const Vec5 c = (Vec5() << 0.3, -1.1, 0.6, 0.8, -0.5).finished();
    Mat77 H;
    const Vec5 f = d.f_hessian(x, u, c, H);
    EXPECT_LT((f - d.f(x, u)).norm(), 1e-14) << s;
    EXPECT_LT(test::jacobian_error(H, hessian_fd(d, c, z)), 1e-6) << s;
    EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-12) << s;
    // Negative control: the velocity rows' relaxation term with the wrong sign is caught by the
    // same check, and so is a Hessian that drops the velocity weights c_4, c_5.
    Eigen::MatrixXd wrong = J;
    wrong(3, 3) += 2.0 / 0.15;
    EXPECT_GT(test::jacobian_error(wrong, J_fd), 1e-2) << s;
    Vec5 c_pose = c;
    c_pose.tail<2>().setZero();
    Mat77 H_pose;
    d.f_hessian(x, u, c_pose, H_pose);
    EXPECT_GT(test::jacobian_error(H_pose, hessian_fd(d, c, z)), 1e-3) << s;
  }
}

TEST(VelocityState, OneEulerStepOfTheSamplePeriodIsTheNetworksOwnMap) {
  const Mlp m = velocity_mlp(kInputSets[1], 5);
  VelocityNetworkDynamics d(m);
  NetworkDynamics rates(m);  // predict's evaluation: world-frame rates at (pose, u, vel)
  const Vec5 x = (Vec5() << 1.0, 2.0, 0.7, 0.5, 0.2).finished();
  const Vec2 u(0.8, 0.3);
  const double T = d.period();
  EXPECT_EQ(T, 0.15);
  const Vec5 next = d.step(Integrator::Euler, T, x, u, nullptr, nullptr);
  const Vec3 w = rates.rates(x.head<3>(), u, x.tail<2>());
  EXPECT_LT((next.head<3>() - (x.head<3>() + T * w)).norm(), 1e-14);
  // The velocity state becomes the body forward rate and the heading rate just predicted.
  const double c = std::cos(x[2]), s = std::sin(x[2]);
  EXPECT_NEAR(next[3], c * w[0] + s * w[1], 1e-14);
  EXPECT_NEAR(next[4], w[2], 1e-14);
}

TEST(VelocityState, StepJacobiansMatchFiniteDifferencesWithBothIntegrators) {
  const Mlp m = velocity_mlp(kInputSets[1], 9);
  VelocityNetworkDynamics d(m);
  const Vec5 x = (Vec5() << -0.3, 0.4, -2.9, 0.9, 0.6).finished();
  const Vec2 u(-0.5, 1.1);
  for (const Integrator integ : {Integrator::Euler, Integrator::RK4}) {
    Mat55 A;
    Mat52 B;
    d.step(integ, 0.1, x, u, &A, &B);
    Eigen::MatrixXd J(5, 7);
    J << A, B;
    const Eigen::MatrixXd J_fd = test::fd_jacobian(
        [&](const Eigen::VectorXd& z) {
          return Eigen::VectorXd(d.step(integ, 0.1, Vec5(z.head<5>()), Vec2(z.tail<2>()), nullptr, nullptr));
        },
        z_of(x, u));
    EXPECT_LT(test::jacobian_error(J, J_fd), 1e-8);
  }
}

TEST(VelocityState, ModelsThatCannotCarryTheVelocityStateAreRefusedInOneLine) {
  Mlp kinematic = velocity_mlp({"theta", "v", "omega"}, 1);
  EXPECT_NE(test::error_of([&] {
              VelocityNetworkDynamics d(kinematic, "k.json");
            }).find("k.json: inputs: not a velocity-state model"),
            std::string::npos);
  Mlp world = velocity_mlp(kInputSets[0], 1);
  world.output_names = {"xdot", "ydot", "thetadot"};
  EXPECT_NE(test::error_of([&] {
              VelocityNetworkDynamics d(world, "w.json");
            }).find("w.json: outputs: a velocity-state model needs body-frame outputs"),
            std::string::npos);
  Mlp no_period = velocity_mlp(kInputSets[0], 1);
  no_period.training = nlohmann::json::object();
  EXPECT_NE(
      test::error_of([&] { VelocityNetworkDynamics d(no_period, "p.json"); }).find("p.json: training.sample_period"),
      std::string::npos);
  no_period.training = {{"sample_period", -0.1}};
  EXPECT_NE(
      test::error_of([&] { VelocityNetworkDynamics d(no_period, "p.json"); }).find("p.json: training.sample_period"),
      std::string::npos);
}

OcpT<5> velocity_ocp_for_test() {
  Ocp pose;
  pose.N = 15;
  pose.dt = 0.1;
  pose.Q = Vec3(10.0, 10.0, 1.0);
  pose.Q_velocity = Vec2(0.5, 0.2);
  Mat55 P = Mat55::Identity() * 20.0;
  P(0, 3) = P(3, 0) = 1.5;  // a full symmetric P exercises the P + P' term
  return velocity_ocp(pose, P);
}

TEST(VelocityState, TheOcpsCostGradientMatchesCentralDifferences) {
  const Mlp m = velocity_mlp(kInputSets[1], 21);
  for (const Integrator integ : {Integrator::Euler, Integrator::RK4}) {
    OcpT<5> s = velocity_ocp_for_test();
    s.integrator = integ;
    ShootingProblemT<5> p(s, m);
    p.set_initial_state((Vec5() << 0.1, -0.2, 0.3, 0.4, -0.1).finished());
    p.set_reference((Vec5() << 1.0, 1.0, 0.0, 0.0, 0.0).finished());
    std::vector<double> z = test::constant_guess(s.N, 0.3, 0.2);
    for (std::size_t i = 0; i < z.size(); ++i) z[i] += 0.05 * std::sin(1.0 + i);
    std::vector<double> grad(z.size());
    p.cost(z.data(), grad.data());
    Eigen::VectorXd zv = Eigen::Map<Eigen::VectorXd>(z.data(), z.size());
    const Eigen::MatrixXd g_fd = test::fd_jacobian(
        [&](const Eigen::VectorXd& zz) {
          Eigen::VectorXd out(1);
          out[0] = p.cost(zz.data(), nullptr);
          return out;
        },
        zv);
    const Eigen::Map<Eigen::RowVectorXd> g(grad.data(), grad.size());
    EXPECT_LT(test::jacobian_error(g, g_fd), 1e-6);
    // The velocity state's error enters the cost: a different goal velocity changes J.
    const double J = p.cost(z.data(), nullptr);
    p.set_reference((Vec5() << 1.0, 1.0, 0.0, 0.5, 0.0).finished());
    EXPECT_NE(p.cost(z.data(), nullptr), J);
  }
}

// A receding-horizon loop on the 5-state model itself (the plant is the model: the solvers'
// view), from rest to the point (1, 1, 0) at rest.
struct LoopResult {
  bool reached = false;
  double time = 0.0;
  Vec5 x;
};
LoopResult receding_horizon(MemberSolverT<5>& solver, const Mlp& m, double T) {
  VelocityNetworkDynamics plant(m);
  const Vec5 goal = (Vec5() << 1.0, 1.0, 0.0, 0.0, 0.0).finished();
  Vec5 x = Vec5::Zero();
  const int N = solver.problem().settings().N;
  std::vector<double> warm = test::constant_guess(N, 0.3, 0.3), fallback(2 * N, 0.0);
  solver.problem().set_reference(goal);
  LoopResult r;
  for (int k = 0; k < 120; ++k) {
    if ((x.head<3>() - goal.head<3>()).norm() <= 0.05) {
      r.reached = true;
      r.time = k * T;
      break;
    }
    solver.problem().set_initial_state(x);
    const SolveResult res = solver.solve(warm, fallback);
    EXPECT_TRUE(status_usable(res.status)) << status_name(res.status) << " at step " << k;
    x = plant.step(Integrator::Euler, T, x, Vec2(res.u[0], res.u[1]), nullptr, nullptr);
    std::copy(res.u.begin() + 2, res.u.end(), warm.begin());  // shifted warm start
    warm[2 * N - 2] = res.u[2 * N - 2];
    warm[2 * N - 1] = res.u[2 * N - 1];
  }
  r.x = x;
  return r;
}

TEST(VelocityState, BothSolversDriveTheLaggedModelToTheGoalWithTheDareTerminalCost) {
  // The lag line of a 0.3 s time constant at T = 0.1 s: a = exp(-T / tau), b = 1 - a.
  const double T = 0.1, a = std::exp(-T / 0.3);
  const Mlp m = test::lag_line_mlp(a, 1.0 - a, a, 1.0 - a, T);
  OcpT<5> s = velocity_ocp_for_test();
  s.dt = T;
  VelocityNetworkDynamics full(m);
  const Vec5 goal = (Vec5() << 1.0, 1.0, 0.0, 0.0, 0.0).finished();
  const TerminalCostT<5> tc = terminal_cost<5>(full, s.integrator, s.dt, goal, s.Q, s.R, TerminalCostSettings{});
  // The unicycle's linearization at rest is not stabilizable (design.md: y cannot be moved to first
  // order at theta = 0, v_b = 0); the lag does not change that, and the fallback is recorded.
  EXPECT_EQ(tc.source, "fallback_scaled_Q");
  s.P = tc.P;
  for (const SolverMethod method : {SolverMethod::BoxDdp, SolverMethod::Slsqp}) {
    SolverOptions o;
    o.method = method;
    auto solver = make_member_solver<5>(s, o, std::make_unique<VelocityNetworkDynamics>(m));
    const LoopResult r = receding_horizon(*solver, m, T);
    EXPECT_TRUE(r.reached) << (method == SolverMethod::BoxDdp ? "box_ddp" : "slsqp") << " ended at " << r.x.transpose();
    EXPECT_LT(r.time, 6.0);
    std::printf("[ velocity state ] %s reaches the goal in %.1f s\n",
                method == SolverMethod::BoxDdp ? "box_ddp" : "slsqp", r.time);
  }
}

TEST(VelocityState, TheDareConvergesOnAStabilizableVelocityModel) {
  // Linearized at a moving reference (v_b = 0.5 along x), the lagged unicycle is stabilizable: x
  // through v_b, theta through omega_b, y through theta. The DARE converges there, with the
  // velocity rows of A and B the lag line's own (Euler of the relaxation at dt = T).
  const double T = 0.1, a = std::exp(-T / 0.3);
  const Mlp m = test::lag_line_mlp(a, 1.0 - a, a, 1.0 - a, T);
  VelocityNetworkDynamics full(m);
  const Vec5 ref = (Vec5() << 0.0, 0.0, 0.0, 0.5, 0.0).finished();
  const TerminalCostT<5> tc =
      terminal_cost<5>(full, Integrator::Euler, T, ref, Vec5::Constant(1.0), Vec2(0.1, 0.1), TerminalCostSettings{});
  EXPECT_TRUE(tc.dare.converged);
  EXPECT_EQ(tc.source, "dare") << tc.reason;
  EXPECT_LT(tc.dare.residual, 1e-8);
  EXPECT_NEAR(tc.Ad(3, 3), a, 1e-12);
  EXPECT_NEAR(tc.Bd(3, 0), 1.0 - a, 1e-12);
  EXPECT_NEAR(tc.Ad(4, 4), a, 1e-12);
  EXPECT_NEAR(tc.Bd(4, 1), 1.0 - a, 1e-12);
  // y through the heading: ydot = g_1 sin(theta), g_1 = a v_b + b v = 0.5 a at rest.
  EXPECT_NEAR(tc.Ad(1, 2), T * a * 0.5, 1e-12);
}

}  // namespace
}  // namespace dmpc

namespace dmpc {
namespace {

TEST(VelocityState, TheLaggedPlantModelHasExactDerivativesWithAndWithoutALag) {
  const Vec5 x = (Vec5() << 0.3, -0.7, 1.9, 0.4, -0.6).finished();
  const Vec2 u(0.8, 0.5);
  const Vec5 c = (Vec5() << 0.3, -1.1, 0.6, 0.8, -0.5).finished();
  for (const Vec2& tau : {Vec2(0.3, 0.5), Vec2(0.0, 0.4), Vec2(0.2, 0.0), Vec2(0.0, 0.0)}) {
    LagUnicycleDynamics d(0.9, 0.8, tau, 0.1);
    const Eigen::VectorXd z = z_of(x, u);
    EXPECT_LT(test::jacobian_error(jacobian(d, z), jacobian_fd(d, z)), 1e-8) << tau.transpose();
    Mat77 H;
    d.f_hessian(x, u, c, H);
    EXPECT_LT(test::jacobian_error(H, hessian_fd(d, c, z)), 1e-6) << tau.transpose();
    // A channel without a lag moves the pose with the command itself, as the plant does.
    const Vec5 f = d.f(x, u);
    const double vb = tau[0] > 0.0 ? x[3] : 0.9 * u[0];
    EXPECT_NEAR(f[0], vb * std::cos(x[2]), 1e-15);
    EXPECT_NEAR(f[2], tau[1] > 0.0 ? x[4] : 0.8 * u[1], 1e-15);
    // A yaw-rate bias enters the heading rate's target (omega_b is the heading rate with it), not
    // the derivatives.
    LagUnicycleDynamics b(0.9, 0.8, tau, 0.1, -0.05);
    const Vec5 fb = b.f(x, u);
    EXPECT_NEAR(fb[2], tau[1] > 0.0 ? x[4] : 0.8 * u[1] - 0.05, 1e-15);
    EXPECT_NEAR(fb[4], (0.8 * u[1] - 0.05 - x[4]) / (tau[1] > 0.0 ? tau[1] : 0.1), 1e-15);
    EXPECT_LT(test::jacobian_error(jacobian(b, z), jacobian(d, z)), 1e-15);
  }
}

}  // namespace
}  // namespace dmpc

#include "dropout_mpc/model/mlp_io.hpp"

namespace dmpc {
namespace {

// The 5-state layout end to end: `run` on a plant with a 0.3 s lag per channel, with the exact lag
// line as the network; the network controllers estimate the velocity state from the poses, the
// oracle predicts with the plant's lag, and the members' next velocity state has a spread.
TEST(VelocityState, RunReachesThePointGoalOnTheLaggedPlant) {
  const std::string dir = test::temp_dir("velocity_run");
  const double T = 0.1, a = std::exp(-T / 0.3);
  save_mlp(test::lag_line_mlp(a, 0.95 * (1.0 - a), a, 0.9 * (1.0 - a), T), dir + "/lag.json");
  const auto r = test::run_dmpc("run --config configs/point_goal.json --weights " + dir +
                                "/lag.json --set 'plant.time_constant=[0.3,0.3]' --set "
                                "'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]' --out " +
                                dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json s = nlohmann::json::parse(test::slurp(dir + "/run/summary.json"));
  for (const char* c : {"neural_mpc", "dropout_mpc", "oracle_mpc"}) {
    EXPECT_TRUE(s["controllers"][c]["reached_goal"].get<bool>()) << c;
    EXPECT_LT(s["controllers"][c]["time_to_goal"].get<double>(), 6.0) << c;
  }
  const auto unc = test::read_text_csv(dir + "/run/dropout_mpc/uncertainty.csv");
  const auto traj = test::read_text_csv(dir + "/run/dropout_mpc/trajectory.csv");
  // The members' mean next forward rate against the one the poses then show (the estimate's rule),
  // and against the period before (a prediction of the wrong step, the negative control).
  std::vector<double> rate;
  for (std::size_t k = 0; k + 1 < traj.rows.size(); ++k) {
    const double th = std::stod(traj.rows[k][traj.col("theta")]);
    const double dx = std::stod(traj.rows[k + 1][traj.col("x")]) - std::stod(traj.rows[k][traj.col("x")]);
    const double dy = std::stod(traj.rows[k + 1][traj.col("y")]) - std::stod(traj.rows[k][traj.col("y")]);
    rate.push_back((std::cos(th) * dx + std::sin(th) * dy) / T);
  }
  double right = 0.0, shifted = 0.0;
  const std::size_t n = std::min(rate.size(), unc.rows.size());
  for (std::size_t k = 1; k < n; ++k) {
    const double mean = std::stod(unc.rows[k][unc.col("mean_v_b")]);
    right += (mean - rate[k]) * (mean - rate[k]);
    shifted += (mean - rate[k - 1]) * (mean - rate[k - 1]);
  }
  EXPECT_LT(std::sqrt(right / (n - 1)), 0.15);  // the members' input dropout (p = 0.1 of 4 inputs) and the noise
  EXPECT_LT(right, 0.8 * shifted);
  EXPECT_GT(std::stod(unc.rows[3][unc.col("epistemic_std_v_b")]), 0.0);
  // audit replays the run over the 5-state layout (every recorded cost reproduced) and re-solves
  // each solve from the velocity state its controller estimated: the references meet the run's
  // converged solves (re-solved from a zero velocity state instead, the median gap is -0.26).
  const auto ra = test::run_dmpc("audit " + dir + "/run --every 5 --restarts 1");
  ASSERT_EQ(ra.exit_code, 0) << ra.output;
  for (const char* c : {"neural_mpc", "dropout_mpc"}) {
    const nlohmann::json a = nlohmann::json::parse(test::slurp(dir + "/run/" + c + "/audit.json"));
    EXPECT_GT(a["steps_audited"].get<int>(), 3) << c;
    EXPECT_LT(std::abs(a["median_rel_gap"].get<double>()), 1e-3) << c;
  }
}

// A declared delay over (x, y, theta, v_b, omega_b): the same lagged plant with a 0.3 s pure delay
// before its lag, 6 s to reach the goal. Uncompensated, the controllers oscillate and fail (they
// arrive after 8-10 s, or never); compensated, each predicts its velocity state forward over the
// delay with its own model and arrives within 4 s, and its next-state prediction is scored
// against the state it is of.
TEST(VelocityState, ACompensatedDelayReachesTheGoalWhereTheUncompensatedControllersFail) {
  const std::string dir = test::temp_dir("velocity_delay");
  const double T = 0.1, a = std::exp(-T / 0.3);
  save_mlp(test::lag_line_mlp(a, 0.95 * (1.0 - a), a, 0.9 * (1.0 - a), T), dir + "/lag.json");
  const std::string run =
      "run --config configs/point_goal.json --weights " + dir +
      "/lag.json --set 'plant.time_constant=[0.3,0.3]' --set plant.delay=0.3 --set scenario.max_time=6 --set "
      "'controllers=[\"neural_mpc\",\"dropout_mpc\",\"oracle_mpc\"]' ";
  auto r = test::run_dmpc(run + "--out " + dir + "/plain");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc(run + "--set control.delay=0.3 --out " + dir + "/compensated");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json plain = nlohmann::json::parse(test::slurp(dir + "/plain/summary.json"));
  const nlohmann::json comp = nlohmann::json::parse(test::slurp(dir + "/compensated/summary.json"));
  for (const char* c : {"neural_mpc", "dropout_mpc", "oracle_mpc"}) {
    EXPECT_FALSE(plain["controllers"][c]["reached_goal"].get<bool>()) << c;
    EXPECT_TRUE(comp["controllers"][c]["reached_goal"].get<bool>()) << c;
    EXPECT_LT(comp["controllers"][c]["time_to_goal"].get<double>(), 4.5) << c;
    const auto traj = test::read_text_csv(dir + "/compensated/" + std::string(c) + "/trajectory.csv");
    const auto unc = test::read_text_csv(dir + "/compensated/" + std::string(c) + "/uncertainty.csv");
    EXPECT_EQ(unc.rows.size() + 3, traj.rows.size() - 1) << c;
    EXPECT_EQ(unc.rows.front()[unc.col("step")], "3") << c;
    const nlohmann::json m = nlohmann::json::parse(test::slurp(dir + "/compensated/" + c + "/metrics.json"));
    for (int j = 0; j < 2; ++j) EXPECT_LT(m["calibration"]["rmse"][j].get<double>(), 0.02) << c << " " << j;
  }
}

}  // namespace
}  // namespace dmpc
