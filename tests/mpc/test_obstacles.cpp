// Obstacles (docs/obstacles.md): the constraint rows and the augmented-Lagrangian penalty against
// central differences (with a negative control), both member solvers' feasibility, scenario MPC's
// stacked problem, the cautious margin's spread and the plant's contact.
#include <gtest/gtest.h>

#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/mpc/scenario.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using RowJac = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Mlp kinematics_mlp(std::uint64_t seed) {
  Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, seed);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  return m;
}

/// Two obstacles beside and on the straight path from the origin along x.
MpcSettings obstacle_nlp(int N = 12) {
  MpcSettings s = test::unblocked_slsqp_nlp();
  s.N = N;
  s.obstacles = {Obstacle{Vec2(0.8, 0.05), 0.2}, Obstacle{Vec2(0.4, -0.6), 0.15}};
  s.robot_radius = 0.2;
  s.obstacle_margin = 0.03;
  return s;
}

struct Variant {
  const char* name;
  Integrator integ;
  int block_free, block_length;
};

class ObstacleRows : public ::testing::TestWithParam<Variant> {};

TEST_P(ObstacleRows, ValuesAndJacobianMatchCentralDifferences) {
  const Variant& v = GetParam();
  const Mlp mlp = kinematics_mlp(41);
  MpcSettings s = obstacle_nlp();
  s.integrator = v.integ;
  ShootingProblem p(s, mlp, MoveBlocking{v.block_free, v.block_length});
  p.set_initial_state(Vec3(0.0, 0.1, 0.2));
  p.set_reference(Vec3(1.5, 0.0, 0.0));
  std::vector<double> margins(s.N + 1);
  for (int k = 0; k <= s.N; ++k) margins[k] = 0.01 * k;  // a cautious controller's growing margins
  p.set_margins(margins);
  const int n = p.n(), m = p.n_obstacle_rows();
  ASSERT_EQ(m, 2 * s.N);
  Rng rng(3);
  for (int trial = 0; trial < 4; ++trial) {
    Eigen::VectorXd z(n);
    for (int i = 0; i < n; ++i) z[i] = rng.uniform(-1, 1);
    Eigen::VectorXd c(m);
    RowJac jac(m, n);
    p.obstacle_constraints(z.data(), c.data(), jac.data());
    // The values: r + r_robot + m_0 + margin_k - |p_k - c| at the rollout's positions.
    p.rollout(z.data(), false);
    const Vec2 pk = p.states()[5].head<2>();
    EXPECT_NEAR(c[(5 - 1) * 2 + 1], 0.15 + 0.2 + 0.03 + 0.05 - (pk - Vec2(0.4, -0.6)).norm(), 1e-14);
    auto C = [&](const Eigen::VectorXd& zz) {
      Eigen::VectorXd out(m);
      p.obstacle_constraints(zz.data(), out.data(), nullptr);
      return out;
    };
    const Eigen::MatrixXd fd = test::fd_jacobian(C, z);
    EXPECT_LT(test::jacobian_error(jac, fd), 1e-6) << "trial " << trial;
    // Negative control: a 1 % error in one entry (the last knot's row, the first input) is caught.
    if (trial == 0) {
      RowJac wrong = jac;
      wrong(2 * (s.N - 1), 0) *= 1.01;
      EXPECT_GT(test::jacobian_error(wrong, fd), 1e-6);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Variants, ObstacleRows,
                         ::testing::Values(Variant{"Euler", Integrator::Euler, 0, 1},
                                           Variant{"Rk4", Integrator::RK4, 0, 1},
                                           Variant{"EulerBlocked", Integrator::Euler, 4, 3}),
                         [](const ::testing::TestParamInfo<Variant>& i) { return std::string(i.param.name); });

TEST(ObstaclePenalty, AugmentedCostGradientMatchesCentralDifferencesAndPenaltyOffIsThePlainCost) {
  const Mlp mlp = kinematics_mlp(42);
  MpcSettings s = obstacle_nlp();
  const int N = s.N;
  Eigen::VectorXd z = Eigen::VectorXd::Constant(2 * N, 0.0);
  for (int k = 0; k < N; ++k) z[2 * k] = 0.8;
  // Obstacles on this network's own rollout (at knots 4 and 9), so that the path enters them.
  std::vector<Vec3> path;
  {
    ShootingProblem probe(s, mlp);
    probe.set_initial_state(Vec3::Zero());
    probe.rollout(z.data(), false);
    path = probe.states();
  }
  s.obstacles = {Obstacle{path[4].head<2>() + Vec2(0.02, 0.03), 0.1},
                 Obstacle{path[9].head<2>() - Vec2(0.05, 0.0), 0.05}};
  ShootingProblem p(s, mlp);
  p.set_initial_state(Vec3::Zero());
  p.set_reference(Vec3(1.5, 0.0, 0.0));
  const int n = p.n();
  ASSERT_GT(p.obstacle_violation(z.data()), 0.1);
  const double J = p.cost(z.data(), nullptr);
  ObstaclePenalty al{50.0, std::vector<double>(static_cast<std::size_t>(s.N + 1) * 2, 0.5)};
  p.set_penalty(&al);
  Eigen::VectorXd g(n);
  const double JA = p.cost(z.data(), g.data());
  EXPECT_GT(JA, J);  // the path enters the obstacle: the penalty is positive
  auto F = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd::Constant(1, p.cost(zz.data(), nullptr)); };
  const Eigen::MatrixXd fd = test::fd_jacobian(F, z);
  EXPECT_LT(test::jacobian_error(g.transpose(), fd), 1e-6);
  Eigen::VectorXd bad = g;
  bad[1] += 1e-3 * std::max(1.0, std::abs(g[1]));
  EXPECT_GT(test::jacobian_error(bad.transpose(), fd), 1e-6);
  // The multiplier update: mu <- max(0, mu + rho g) row by row.
  std::vector<double> c(p.n_obstacle_rows());
  p.obstacle_constraints(z.data(), c.data(), nullptr);
  update_multipliers(p, al, z.data());
  for (int k = 1; k <= s.N; ++k)
    for (int j = 0; j < 2; ++j) EXPECT_DOUBLE_EQ(al.mu[k * 2 + j], std::max(0.0, 0.5 + 50.0 * c[(k - 1) * 2 + j]));
  p.set_penalty(nullptr);
  EXPECT_EQ(p.cost(z.data(), nullptr), J);
}

// Both solvers end feasible where the unconstrained optimum is not, and near the same cost.
TEST(ObstacleSolvers, BoxDdpAndSlsqpEndFeasibleWhereTheUnconstrainedOptimumIsNot) {
  const Mlp& mlp = test::shipped_model();
  MpcSettings s = obstacle_nlp(20);
  s.obstacles = {Obstacle{Vec2(0.9, 0.02), 0.25}};
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  const Vec3 x0(0, 0, 0), goal(1.8, 0, 0);
  std::vector<double> warm(2 * s.N);
  for (int k = 0; k < s.N; ++k) {
    warm[2 * k] = 0.3;
    warm[2 * k + 1] = 0.3;
  }
  MpcSettings free = s;
  free.obstacles.clear();
  free.solver.method = SolverMethod::BoxDdp;
  auto unconstrained = make_member_solver(free, mlp);
  unconstrained->problem().set_initial_state(x0);
  unconstrained->problem().set_reference(goal);
  const SolveResult u0 = unconstrained->solve(warm, warm);
  ShootingProblem check(s, mlp);
  check.set_initial_state(x0);
  check.set_reference(goal);
  ASSERT_GT(check.obstacle_violation(u0.u.data()), 0.05);  // the constraint matters here

  for (SolverMethod method : {SolverMethod::BoxDdp, SolverMethod::Slsqp}) {
    MpcSettings sm = s;
    sm.solver.method = method;
    sm.solver.slsqp.maxeval = 1000;  // converged SLSQP
    auto solver = make_member_solver(sm, mlp);
    solver->problem().set_initial_state(x0);
    solver->problem().set_reference(goal);
    const SolveResult r = solver->solve(warm, warm);
    EXPECT_EQ(r.status, SolveStatus::Ok) << status_name(r.status);
    EXPECT_LE(r.obstacle_violation, s.obstacle_tol);
    EXPECT_NEAR(r.obstacle_violation, check.obstacle_violation(r.u.data()), 1e-15);
    if (method == SolverMethod::BoxDdp) {
      EXPECT_GE(r.outer_iterations, 2);  // the multipliers were updated
    }
  }
  // Converged SLSQP started at box_ddp's solution finds nothing lower by more than 1e-3 (relative;
  // box_ddp's augmented Lagrangian stops within obstacle_tol of the boundary).
  MpcSettings sm = s;
  sm.solver.method = SolverMethod::BoxDdp;
  auto ddp = make_member_solver(sm, mlp);
  ddp->problem().set_initial_state(x0);
  ddp->problem().set_reference(goal);
  const SolveResult rd = ddp->solve(warm, warm);
  sm.solver.method = SolverMethod::Slsqp;
  sm.solver.slsqp.maxeval = 1000;
  auto polish = make_member_solver(sm, mlp);
  polish->problem().set_initial_state(x0);
  polish->problem().set_reference(goal);
  const SolveResult rp = polish->solve(rd.u, rd.u);
  EXPECT_LE(rp.obstacle_violation, s.obstacle_tol);
  EXPECT_GE(rp.cost, rd.cost * (1.0 - 1e-3));
}

// A start so deep inside an obstacle's margin that no input clears it by knot 1 (0.18 m inside,
// and a step of dt moves at most 0.1 m): box_ddp's augmented Lagrangian and its restarts from the
// input box's corners find no feasible plan, and say so (status infeasible, not roundoff); the
// plan returned votes, is finite, and backs out: it violates less than the warm start.
TEST(ObstacleSolvers, BoxDdpSaysInfeasibleWhereNoInputClearsTheMarginAtKnotOne) {
  const Mlp& mlp = test::shipped_model();
  MpcSettings s = obstacle_nlp(15);
  s.obstacles = {Obstacle{Vec2(0.3, 0.0), 0.25}};  // clearance at the origin: 0.3 - 0.25 - 0.2 - 0.03
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  s.solver.method = SolverMethod::BoxDdp;
  auto solver = make_member_solver(s, mlp);
  solver->problem().set_initial_state(Vec3::Zero());
  solver->problem().set_reference(Vec3(1.8, 0, 0));
  const std::vector<double> warm = test::constant_guess(s.N, 0.3, 0.0);
  const double v_warm = solver->problem().obstacle_violation(warm.data());
  const SolveResult r = solver->solve(warm, warm);
  EXPECT_EQ(r.status, SolveStatus::Infeasible) << status_name(r.status);
  EXPECT_TRUE(status_usable(r.status));
  EXPECT_GT(r.obstacle_violation, 0.05);
  EXPECT_LT(r.obstacle_violation, v_warm);
  EXPECT_TRUE(std::isfinite(r.cost));
  EXPECT_LT(r.u[0], 0.0);  // backing away from the obstacle ahead
}

TEST(ScenarioSolver, MeanCostGradientAndStackedRowsMatchCentralDifferencesAndEveryMemberEndsFeasible) {
  const Mlp& mlp = test::shipped_model();
  MpcSettings s = obstacle_nlp(15);
  s.obstacles = {Obstacle{Vec2(0.9, 0.02), 0.25}};
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  s.solver.slsqp.maxeval = 1000;
  const int M = 4;
  ScenarioSolver sc(s, s.solver.slsqp, mlp, M);
  std::vector<DropoutMask> masks(M);
  Rng rng(5);
  for (int i = 0; i < M; ++i) {
    init_mask(mlp, masks[i]);
    draw_mask(mlp, 0.2, rng, masks[i]);
    sc.problem(i).set_mask(&masks[i]);
    sc.problem(i).set_reference(Vec3(1.8, 0, 0));
  }
  sc.set_initial_state(Vec3::Zero());
  const int n = sc.n();
  Eigen::VectorXd z(n);
  for (int i = 0; i < n; ++i) z[i] = rng.uniform(-0.5, 1.0);
  Eigen::VectorXd g(n);
  const double J = sc.cost(z.data(), g.data());
  double mean = 0.0;
  for (int i = 0; i < M; ++i) mean += sc.problem(i).cost(z.data(), nullptr) / M;
  EXPECT_NEAR(J, mean, 1e-12 * mean);
  auto F = [&](const Eigen::VectorXd& zz) { return Eigen::VectorXd::Constant(1, sc.cost(zz.data(), nullptr)); };
  EXPECT_LT(test::jacobian_error(g.transpose(), test::fd_jacobian(F, z)), 1e-6);
  const int m = sc.n_constraints();
  ASSERT_EQ(m, M * s.N);
  Eigen::VectorXd c(m);
  RowJac jac(m, n);
  sc.constraints(z.data(), c.data(), jac.data());
  auto C = [&](const Eigen::VectorXd& zz) {
    Eigen::VectorXd out(m);
    sc.constraints(zz.data(), out.data(), nullptr);
    return out;
  };
  EXPECT_LT(test::jacobian_error(jac, test::fd_jacobian(C, z)), 1e-6);

  std::vector<double> warm(2 * s.N, 0.3);
  const SolveResult r = sc.solve(warm, warm);
  EXPECT_TRUE(status_usable(r.status)) << status_name(r.status);
  EXPECT_LE(r.obstacle_violation, s.obstacle_tol);
  for (int i = 0; i < M; ++i) EXPECT_LE(sc.problem(i).obstacle_violation(r.u.data()), s.obstacle_tol) << i;
}

TEST(PositionSpread, IsTheLargestStdAlongAnyDirection) {
  EXPECT_EQ(position_spread({}), 0.0);
  EXPECT_EQ(position_spread({Vec2(1, 2)}), 0.0);
  // Along x only: population std 1.
  EXPECT_NEAR(position_spread({Vec2(1, 0), Vec2(-1, 0)}), 1.0, 1e-15);
  // The same cloud rotated by 0.7 rad, plus a smaller spread across: the largest std stays 2.
  std::vector<Vec2> ps;
  const double c = std::cos(0.7), s = std::sin(0.7);
  for (const Vec2& q : {Vec2(2, 0.5), Vec2(-2, 0.5), Vec2(2, -0.5), Vec2(-2, -0.5)})
    ps.push_back(Vec2(c * q[0] - s * q[1], s * q[0] + c * q[1]) + Vec2(3, -1));
  EXPECT_NEAR(position_spread(ps), 2.0, 1e-12);
}

TEST(PlantContact, StopsAtTheFirstPlantStepInContactAndChangesNothingWithoutObstacles) {
  PlantParams p = test::ideal_plant();
  p.noise_std = Vec3(0.01, 0.01, 0.02);
  const Vec3 x0(0, 0, 0);
  const Vec2 u(1.0, 0.0);
  PlantContact none;
  EXPECT_EQ(plant_advance(p, x0, u, 0, 50, 0.3, {}, none), plant_advance(p, x0, u, 0, 50));
  EXPECT_EQ(none.contact_substep, 0);
  EXPECT_EQ(none.min_clearance, INFINITY);
  const std::vector<Obstacle> wall = {Obstacle{Vec2(0.6, 0.0), 0.1}};  // contact once x > 0.2
  PlantContact hit;
  const Vec3 x = plant_advance(p, x0, u, 0, 50, 0.3, wall, hit);
  ASSERT_GT(hit.contact_substep, 0);
  EXPECT_LT(clearance(x.head<2>(), 0.3, wall), 0.0);
  EXPECT_EQ(hit.min_clearance, clearance(x.head<2>(), 0.3, wall));
  // The state one plant step earlier was clear, and it is the unobstructed advance's.
  const Vec3 before = plant_advance(p, x0, u, 0, hit.contact_substep - 1);
  EXPECT_GE(clearance(before.head<2>(), 0.3, wall), 0.0);
  EXPECT_EQ(x, plant_advance(p, x0, u, 0, hit.contact_substep));
}

}  // namespace
}  // namespace dmpc
