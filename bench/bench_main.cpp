// Google Benchmark suite: network, rollout + adjoint, one SLSQP solve, one box_ddp solve, one ensemble step.
// Built with the project (target dropout_mpc_bench), not part of the tests. Run via scripts/bench.sh.
#include <benchmark/benchmark.h>

#include <string>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/plant/plant.hpp"

namespace {

using namespace dmpc;

const Mlp& model() {
  static const Mlp m = load_mlp(std::string(DMPC_SOURCE_DIR) + "/data/jackal_mlp.json");
  return m;
}

// The shipped configs' MPC (run defaults: Q, R) with SLSQP's own defaults (budget of 15
// evaluations, move blocking free 8 length 3; the run default before issue 23) and P = 50 Q (the
// fallback the scenarios use). The box_ddp benchmarks switch the method (blocking is SLSQP's alone).
MpcSettings settings(int N, TerminalConstraint t) {
  nlohmann::json d = run_defaults();
  d["mpc"]["solver"]["method"] = "slsqp";
  MpcSettings s = experiment_config_from_json(d, "(defaults)").mpc;
  s.N = N;
  s.terminal = t;
  s.P = Mat3(Vec3(500, 500, 50).asDiagonal());
  return s;
}

void BM_NetworkForwardJacobian(benchmark::State& st) {
  const Mlp& m = model();
  MlpWorkspace ws(m);
  Eigen::VectorXd in = Eigen::VectorXd::LinSpaced(m.n_in(), 0.1, 0.5), out(m.n_out());
  Eigen::MatrixXd J(m.n_out(), m.n_in());
  for (auto _ : st) {
    mlp_jacobian(m, nullptr, in, ws, out, J);
    benchmark::DoNotOptimize(J.data());
    in[0] += 1e-9;
  }
}
BENCHMARK(BM_NetworkForwardJacobian);

// One member's model as the solvers call it (a dropout realization, p = 0.2): f with its
// Jacobians (every rollout with a gradient), and f with the costate-contracted Hessian (box_ddp's
// exact stage Hessians), at a new point each time.
void BM_MemberDynamics(benchmark::State& st) {
  const Mlp& m = model();
  DropoutMask mask;
  Rng rng(1);
  draw_mask(m, 0.2, rng, mask);
  NetworkDynamics d(m);
  d.set_mask(&mask);
  Vec3 x(0.1, 0.2, 0.3), c(1.0, -2.0, 0.5);
  const Vec2 u(0.5, -0.4);
  Mat3 Fx;
  Mat32 Fu;
  Mat5 H;
  for (auto _ : st) {
    if (st.range(0) == 0)
      benchmark::DoNotOptimize(d.f(x, u, Fx, Fu));
    else
      benchmark::DoNotOptimize(d.f_hessian(x, u, c, H));
    benchmark::ClobberMemory();
    x[2] += 1e-9;
  }
}
BENCHMARK(BM_MemberDynamics)->Arg(0)->Arg(1);

void BM_RolloutAdjoint(benchmark::State& st) {
  ShootingProblem p(settings(static_cast<int>(st.range(0)), TerminalConstraint::None), model());
  p.set_initial_state(Vec3::Zero());
  p.set_reference(Vec3(0, 1, 0));
  std::vector<double> z(p.n(), 0.3), g(p.n());
  for (auto _ : st) {
    z[0] += 1e-12;  // a new point each time: no cache hit
    benchmark::DoNotOptimize(p.cost(z.data(), g.data()));
  }
}
BENCHMARK(BM_RolloutAdjoint)->Arg(20);

void BM_Solve(benchmark::State& st) {
  const int N = static_cast<int>(st.range(0));
  const auto t = st.range(1) ? TerminalConstraint::Equality : TerminalConstraint::None;
  // design.md's NLP (every knot free) solved from a cold start to convergence, not the closed
  // loop's warm-started per-step budget.
  MpcSettings s = settings(N, t);
  s.solver.slsqp.maxeval = 200;
  s.solver.slsqp.blocking.length = 1;
  SlsqpSolver solver(s, s.solver.slsqp, model());
  solver.problem().set_reference(Vec3(0, 1, 0));
  solver.problem().set_initial_state(Vec3(0.0, 0.2, 0.0));
  std::vector<double> guess(2 * N);
  for (int k = 0; k < N; ++k) {
    guess[2 * k] = 0.3;
    guess[2 * k + 1] = 0.3;
  }
  long long evals = 0, iters = 0;
  for (auto _ : st) {
    const SolveResult r = solver.solve(guess, guess);
    evals += r.evaluations;
    ++iters;
    benchmark::DoNotOptimize(r.cost);
  }
  st.counters["evals"] = static_cast<double>(evals) / static_cast<double>(iters);
}
BENCHMARK(BM_Solve)->ArgsProduct({{10, 20, 30, 50}, {0, 1}})->Unit(benchmark::kMillisecond);

// box_ddp on design.md's NLP (unblocked) to its convergence test. Cold: from the constant guess
// (0.3, 0.3). Warm: the closed loop's case, from the solution of one control period earlier
// shifted by one knot, with the state advanced under its first input.
void BM_BoxDdpSolve(benchmark::State& st) {
  const int N = static_cast<int>(st.range(0));
  const bool warm = st.range(1) != 0;
  MpcSettings s = settings(N, TerminalConstraint::None);
  s.solver.method = SolverMethod::BoxDdp;
  BoxDdpSolver solver(s, s.solver.box_ddp, model());
  solver.problem().set_reference(Vec3(0, 1, 0));
  Vec3 x0(0.0, 0.2, 0.0);
  std::vector<double> guess(2 * N);
  for (int k = 0; k < N; ++k) {
    guess[2 * k] = 0.3;
    guess[2 * k + 1] = 0.3;
  }
  if (warm) {
    solver.problem().set_initial_state(x0);
    const SolveResult prev = solver.solve(guess, guess);
    NetworkDynamics dyn(model());
    x0 = dyn.step(Integrator::Euler, s.dt, x0, Vec2(prev.u[0], prev.u[1]), nullptr, nullptr);
    for (int j = 0; j + 2 < 2 * N; ++j) guess[j] = prev.u[j + 2];
  }
  solver.problem().set_initial_state(x0);
  long long evals = 0, iters = 0, runs = 0;
  for (auto _ : st) {
    const SolveResult r = solver.solve(guess, guess);
    evals += r.evaluations;
    iters += r.iterations;
    ++runs;
    benchmark::DoNotOptimize(r.cost);
  }
  st.counters["evals"] = static_cast<double>(evals) / static_cast<double>(runs);
  st.counters["iters"] = static_cast<double>(iters) / static_cast<double>(runs);
}
BENCHMARK(BM_BoxDdpSolve)->ArgsProduct({{10, 20, 30, 50}, {0, 1}})->Unit(benchmark::kMillisecond);

// One Dropout MPC step inside a parking closed loop (warm starts as in a run); the loop restarts
// from the start state every 40 steps, so the average covers the whole manoeuvre.
// Arguments: M, threads, N, method (0: the run defaults' SLSQP, budget 15 and tail blocking;
// 1: box_ddp, unblocked, every member to its convergence test).
void BM_EnsembleStep(benchmark::State& st) {
  const int M = static_cast<int>(st.range(0));
  const int N = static_cast<int>(st.range(2));
  MpcSettings s = settings(N, TerminalConstraint::None);
  EnsembleSettings e;
  if (st.range(3) >= 1) {  // 1: box_ddp, every member converged; 2: the same with the feedback warm start
    s.solver.method = SolverMethod::BoxDdp;
    if (st.range(3) == 2) e.warm_start = WarmStart::Feedback;
  }
  e.M = M;
  e.threads = static_cast<int>(st.range(1));
  e.xi = 0.3;
  PlantParams plant;
  plant.noise_std = Vec3(0.01, 0.01, 0.02);
  plant.slip_v = 0.95;
  plant.slip_omega = 0.9;
  const Vec3 goal(0, 1, 0);
  const auto ctrl = controller_spec("dropout_mpc").make({model(), s, e, goal});
  Vec3 x = Vec3::Zero();
  long long step = 0;
  for (auto _ : st) {
    const StepOutcome o = ctrl->step(step, x, false);
    st.PauseTiming();
    x = plant_advance(plant, x, o.u, static_cast<std::uint64_t>(step) * 10, 10);
    if (++step % 40 == 0) {
      x = Vec3::Zero();
      ctrl->reset();
    }
    st.ResumeTiming();
  }
}
BENCHMARK(BM_EnsembleStep)
    ->ArgsProduct({{1, 5, 10, 20, 40}, {1, 2}, {20}, {0}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_EnsembleStep)->ArgsProduct({{10}, {2}, {10, 30, 50}, {0}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_EnsembleStep)->ArgsProduct({{10}, {1, 2}, {20}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
