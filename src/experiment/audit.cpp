#include "dropout_mpc/experiment/audit.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>

#include "dropout_mpc/control/thread_pool.hpp"
#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/run_series.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/box_ddp.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include "dropout_mpc/util/sha256.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && v[idx[j + 1]] == v[idx[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = 0.5 * static_cast<double>(i + j);  // average rank
    i = j + 1;
  }
  return r;
}

bool same_cost(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

struct Reference {
  double cost = NAN;
  Vec2 u0 = Vec2::Constant(NAN);
  double obstacle_violation = NAN;
};

/// One worker's reference solvers, over the run's layout (NX = 3, or 5 for a velocity-state model).
template <int NX>
struct Referee {
  std::unique_ptr<SlsqpSolverT<NX>> slsqp;
  std::unique_ptr<BoxDdpSolverT<NX>> ddp;  ///< null where box_ddp cannot solve the run's NLP

  Referee(const OcpT<NX>& run, const SolverOptions& solver, const Mlp& mlp, const VecN<NX>& goal)
      : zero_margins(run.N + 1, 0.0) {
    slsqp = std::make_unique<SlsqpSolverT<NX>>(run, slsqp_reference(solver), mlp);
    slsqp->problem().set_reference(goal);
    BoxDdpOptions o = solver.box_ddp;
    o.max_iter = std::max(1000, o.max_iter);
    if (run.integrator != Integrator::Euler) o.hessian = BoxDdpOptions::Hessian::GaussNewton;
    // box_ddp solves the unblocked NLP: it is a reference only where the run's NLP is unblocked.
    const bool blocked = slsqp_options_for_members(solver).blocking.n_blocks(run.N) != run.N;
    if (!blocked && box_ddp_unsupported(run, o).empty()) {
      ddp = std::make_unique<BoxDdpSolverT<NX>>(run, o, mlp);
      ddp->problem().set_reference(goal);
    }
  }

  /// The lowest cost of both solvers from `guess` (a constrained solve counts only if it meets
  /// the terminal constraint; with obstacles, a solve within obstacle_tol beats one that is not,
  /// and two on the same side of it compare by cost). margins: the cautious controller's (or empty).
  Reference best_from(const VecN<NX>& x, const Vec2& u_prev, const DropoutMask* mask, const std::vector<double>& guess,
                      const std::vector<double>& margins = {}) {
    Reference r;
    using Solver = MemberSolverT<NX>;
    for (Solver* sv : {static_cast<Solver*>(slsqp.get()), static_cast<Solver*>(ddp.get())}) {
      if (!sv) continue;
      sv->problem().set_mask(mask);
      sv->problem().set_initial_state(x);
      sv->problem().set_previous_input(u_prev);
      sv->problem().set_margins(margins.empty() ? zero_margins : margins);
      const SolveResult res = sv->solve(guess, guess);
      if (!status_usable(res.status) || !res.terminal_met || !std::isfinite(res.cost)) continue;
      const double tol = sv->problem().settings().obstacle_tol;
      const bool feasible = res.obstacle_violation <= tol, r_feasible = r.obstacle_violation <= tol;
      const bool better =
          std::isnan(r.cost) || (feasible && !r_feasible) || (feasible == r_feasible && res.cost < r.cost);
      if (better) {
        r.cost = res.cost;
        r.u0 = Vec2(res.u[0], res.u[1]);
        r.obstacle_violation = res.obstacle_violation;
      }
    }
    return r;
  }
  std::vector<double> zero_margins;
};

/// The run's OCP and goal in its layout, with its terminal weight.
template <int NX>
OcpT<NX> audit_ocp(const ExperimentConfig& cfg, const RunTerminalCost& tc);
template <>
OcpT<3> audit_ocp<3>(const ExperimentConfig& cfg, const RunTerminalCost& tc) {
  OcpT<3> o = cfg.mpc;
  o.P = std::get<TerminalCostT<3>>(tc).P;
  return o;
}
template <>
OcpT<5> audit_ocp<5>(const ExperimentConfig& cfg, const RunTerminalCost& tc) {
  return velocity_ocp(cfg.mpc, std::get<TerminalCostT<5>>(tc).P);
}

/// The state a step solved from, as its outcome reports it: the pose (the measured one, or its
/// prediction over a declared delay) and, for a velocity-state controller, its velocity state.
template <int NX>
VecN<NX> solved_state(const StepOutcome& out) {
  if constexpr (NX == 3)
    return out.solved_pose;
  else
    return OcpT<5>::padded(out.solved_pose, out.velocity);
}

/// The audit of one controller's directory: its solves replayed step by step, each checked
/// against the recorded cost, and every `every`-th step's solves compared with their references.
template <int NX>
class ControllerAudit {
 public:
  ControllerAudit(const ExperimentConfig& cfg, const Mlp& mlp, const RunTerminalCost& tc, const std::string& name,
                  const std::string& dir, const AuditOptions& opt)
      : cfg_(cfg),
        name_(name),
        dir_(dir),
        opt_(opt),
        mpc_(audit_ocp<NX>(cfg, tc)),
        pool_(opt.threads),
        csv_({"step", "member", "cost", "local_cost", "multistart_cost", "rel_gap", "rel_gap_multistart", "du0",
              "obstacle_violation", "local_obstacle_violation", "polish_cost", "rel_gap_polish"}) {
    ctrl_ = make_controller(cfg, mlp, tc, name);
    members_ = controller_spec(name).traits.solves_members && cfg.ensemble.M > 0;
    n_solves_ = members_ ? cfg.ensemble.M + 1 : 1;
    const VecN<NX> goal = OcpT<NX>::padded(cfg.goal, cfg.goal_velocity);
    for (int w = 0; w < pool_.size(); ++w)
      referees_.push_back(std::make_unique<Referee<NX>>(mpc_, cfg.mpc.solver, mlp, goal));
  }

  json run() {
    const run_dir::Trajectory traj = run_dir::read_trajectory(dir_ + "/" + run_dir::kTrajectory);
    recorded_ = run_dir::read_solve_costs(dir_ + "/" + run_dir::kSolves);
    long long n_steps = 0;
    for (const auto& [key, cost] : recorded_) n_steps = std::max(n_steps, key.first + 1);
    if (static_cast<long long>(traj.size()) < n_steps)
      throw InputError(dir_ + "/trajectory.csv: " + std::to_string(traj.size()) + " rows for " +
                       std::to_string(n_steps) + " solved steps");
    Vec2 prev_u = Vec2::Zero();  // the controller's applied input of the step before (reset: at rest)
    for (long long s = 0; s < n_steps; ++s) {
      throw_if_interrupted();
      const std::size_t i = static_cast<std::size_t>(s);
      if (traj.step[i] != s) throw InputError(traj.where(i) + ": expected step " + std::to_string(s));
      const StepOutcome out = ctrl_->step(s, traj.x[i], false);
      const VecN<NX> x = solved_state<NX>(out);
      const Vec2 u_prev = prev_u;  // the rate terms' u_{-1} of this step's solves
      prev_u = out.u;
      std::vector<const MemberOutcome*> used(n_solves_);
      used[0] = &out.nn;
      for (int i = 1; i < n_solves_; ++i) used[i] = &out.members[i - 1];
      check_replay(s, used);
      if (s % opt_.every != 0) continue;
      ++audited_steps_;
      std::vector<Reference> local(n_solves_), best(n_solves_), polish(n_solves_);
      references(s, x, u_prev, out, used, local, best, polish);
      record_gaps(s, used, local, best, polish);
      if (members_) vote_changes(x, u_prev, out, local);
    }
    write_file_atomic(dir_ + "/" + run_dir::kAuditCsv, csv_.text());
    const json a = result();
    write_file_atomic(dir_ + "/" + run_dir::kAudit, a.dump(2) + "\n");
    return a;
  }

 private:
  static std::string member_name(int i) { return i == 0 ? std::string("nn") : std::to_string(i - 1); }

  /// The replay must reproduce the run exactly, or it audits something else.
  void check_replay(long long s, const std::vector<const MemberOutcome*>& used) const {
    for (int i = 0; i < n_solves_; ++i) {
      const auto it = recorded_.find({s, member_name(i)});
      if (it == recorded_.end())
        throw InputError(dir_ + "/solves.csv: no row for step " + std::to_string(s) + ", member " + member_name(i));
      if (!same_cost(it->second, used[i]->cost))
        throw InputError(dir_ + "/solves.csv: step " + std::to_string(s) + ", member " + member_name(i) +
                         ": the replay gives cost " + format_double(used[i]->cost) + ", the run recorded " +
                         format_double(it->second) + " (made by another build or settings: cannot audit)");
    }
  }

  /// Each solve's local reference (from the guess the run's solve started from), the best of it
  /// and the seeded constant restarts, and the polish: the same tight solvers started from the
  /// run's own solution (how far the solve was from converged where it stopped).
  void references(long long s, const VecN<NX>& x, const Vec2& u_prev, const StepOutcome& out,
                  const std::vector<const MemberOutcome*>& used, std::vector<Reference>& local,
                  std::vector<Reference>& best, std::vector<Reference>& polish) {
    const SolveTrace& trace = *ctrl_->trace();
    pool_.parallel_for(n_solves_, [&](int i, int worker) {
      Referee<NX>& ref = *referees_[worker];
      const DropoutMask* mask = trace.mask(i);
      // A cautious solve is audited under the margins it ended with (after any backoff).
      std::vector<double> margins = out.margins;
      for (double& m : margins) m *= used[i]->margin_scale;
      local[i] = ref.best_from(x, u_prev, mask, trace.start(i), margins);
      polish[i] = ref.best_from(x, u_prev, mask, trace.solution(i), margins);
      best[i] = local[i];
      Rng rng(cfg_.ensemble.seed, static_cast<std::uint64_t>(Stream::Audit), static_cast<std::uint64_t>(s),
              static_cast<std::uint64_t>(i));
      std::vector<double> guess(2 * mpc_.N);
      for (int r = 0; r < opt_.restarts; ++r) {
        const double v = rng.uniform(mpc_.u_min[0], mpc_.u_max[0]), w = rng.uniform(mpc_.u_min[1], mpc_.u_max[1]);
        for (int k = 0; k < mpc_.N; ++k) {
          guess[2 * k] = v;
          guess[2 * k + 1] = w;
        }
        const Reference c = ref.best_from(x, u_prev, mask, guess, margins);
        if (!(c.cost >= best[i].cost)) best[i] = c;
      }
    });
  }

  void record_gaps(long long s, const std::vector<const MemberOutcome*>& used, const std::vector<Reference>& local,
                   const std::vector<Reference>& best, const std::vector<Reference>& polish) {
    for (int i = 0; i < n_solves_; ++i) {
      const double c = used[i]->cost;
      const double g = (c - local[i].cost) / local[i].cost, gm = (c - best[i].cost) / best[i].cost;
      const double gp = (c - polish[i].cost) / polish[i].cost;
      const double du0 = (used[i]->u0 - local[i].u0).norm();
      csv_.field(s)
          .field(member_name(i))
          .field(c)
          .field(local[i].cost)
          .field(best[i].cost)
          .field(g)
          .field(gm)
          .field(du0)
          .field(used[i]->obstacle_violation)
          .field(local[i].obstacle_violation)
          .field(polish[i].cost)
          .field(gp)
          .end_row();
      gaps_polish_.push_back(gp);
      max_violation_ = std::max(max_violation_, used[i]->obstacle_violation);
      infeasible_ += used[i]->obstacle_violation > mpc_.obstacle_tol;
      gaps_.push_back(g);
      gaps_ms_.push_back(gm);
      ++audited_solves_;
      lower_elsewhere_ += best[i].cost < local[i].cost * (1 - 1e-6);
    }
  }

  /// How the vote changes: rank agreement and weight distance over the members that voted, and
  /// the discordant voter pairs by basin.
  void vote_changes(const VecN<NX>& x, const Vec2& u_prev, const StepOutcome& out,
                    const std::vector<Reference>& local) {
    const SolveTrace& trace = *ctrl_->trace();
    std::vector<double> c_used, c_local, all_used(cfg_.ensemble.M), all_local(cfg_.ensemble.M);
    std::vector<bool> voters(cfg_.ensemble.M);
    for (int i = 0; i < cfg_.ensemble.M; ++i) {
      const MemberOutcome& m = out.members[i];
      voters[i] = is_voter(status_usable(m.status), m.cost, m.u0) && std::isfinite(local[i + 1].cost);
      all_used[i] = m.cost;
      all_local[i] = local[i + 1].cost;
      if (voters[i]) {
        c_used.push_back(m.cost);
        c_local.push_back(local[i + 1].cost);
      }
    }
    const double rho = spearman(c_used, c_local);
    if (std::isfinite(rho)) spearmans_.push_back(rho);
    // Discordant voter pairs: the run's costs order them one way, the local references the
    // other. A member is in the same basin when its reference solvers, started from the run's
    // own solution, end at its local reference's cost (relative 1e-6): the run stopped short in
    // the same valley. A pair is "same basin" when both members are; else "another basin".
    std::vector<char> involved(cfg_.ensemble.M, 0);
    std::vector<std::pair<int, int>> disc;
    for (int i = 0; i < cfg_.ensemble.M; ++i)
      for (int j = i + 1; j < cfg_.ensemble.M; ++j) {
        if (!voters[i] || !voters[j]) continue;
        ++voter_pairs_;
        if ((all_used[i] - all_used[j]) * (all_local[i] - all_local[j]) < 0) {
          disc.emplace_back(i, j);
          involved[i] = involved[j] = 1;
        }
      }
    std::vector<char> same(cfg_.ensemble.M, 1);
    if (!disc.empty())
      pool_.parallel_for(cfg_.ensemble.M, [&](int i, int worker) {
        if (!involved[i]) return;
        std::vector<double> margins = out.margins;
        for (double& m : margins) m *= out.members[i].margin_scale;
        const Reference pol =
            referees_[worker]->best_from(x, u_prev, trace.mask(i + 1), trace.solution(i + 1), margins);
        same[i] = std::abs(pol.cost - all_local[i]) <= 1e-6 * std::abs(all_local[i]);
      });
    discordant_ += static_cast<long long>(disc.size());
    for (const auto& [i, j] : disc) discordant_same_basin_ += same[i] && same[j];
    const auto w_used = vote_weights(all_used, voters, cfg_.ensemble.kappa);
    const auto w_local = vote_weights(all_local, voters, cfg_.ensemble.kappa);
    double l1 = 0.0;
    for (int i = 0; i < cfg_.ensemble.M; ++i) l1 += std::abs(w_used[i] - w_local[i]);
    weight_l1_.push_back(l1);
  }

  json result() const {
    json a;
    a["controller"] = name_;
    a["solver"] = cfg_.resolved["mpc"]["solver"]["method"];
    a["steps_audited"] = audited_steps_;
    a["every"] = opt_.every;
    a["solves_audited"] = audited_solves_;
    a["median_rel_gap"] = finite_or_null(percentile(gaps_, 0.5));
    a["p95_rel_gap"] = finite_or_null(percentile(gaps_, 0.95));
    a["max_rel_gap"] = finite_or_null(percentile(gaps_, 1.0));
    a["median_rel_gap_multistart"] = finite_or_null(percentile(gaps_ms_, 0.5));
    a["p95_rel_gap_multistart"] = finite_or_null(percentile(gaps_ms_, 0.95));
    a["max_rel_gap_multistart"] = finite_or_null(percentile(gaps_ms_, 1.0));
    a["median_rel_gap_polish"] = finite_or_null(percentile(gaps_polish_, 0.5));
    a["p95_rel_gap_polish"] = finite_or_null(percentile(gaps_polish_, 0.95));
    a["max_rel_gap_polish"] = finite_or_null(percentile(gaps_polish_, 1.0));
    a["max_obstacle_violation"] = max_violation_;
    a["solves_beyond_obstacle_tol"] = infeasible_;
    a["share_lower_minimum_elsewhere"] =
        audited_solves_ ? json(static_cast<double>(lower_elsewhere_) / static_cast<double>(audited_solves_))
                        : json(nullptr);
    a["median_spearman"] = members_ ? finite_or_null(percentile(spearmans_, 0.5)) : json(nullptr);
    a["median_weight_l1"] = members_ ? finite_or_null(percentile(weight_l1_, 0.5)) : json(nullptr);
    if (members_) {
      a["voter_pairs"] = voter_pairs_;
      a["discordant_pairs"] = discordant_;
      a["discordant_same_basin"] = discordant_same_basin_;
      a["discordant_another_basin"] = discordant_ - discordant_same_basin_;
    } else {
      for (const char* k : {"voter_pairs", "discordant_pairs", "discordant_same_basin", "discordant_another_basin"})
        a[k] = nullptr;
    }
    a["references"] = {
        {"local",
         "lowest of SLSQP (maxeval 1000, xtol_rel 1e-12, ftol_rel 1e-15) and, where it applies, box_ddp to "
         "its convergence test, from the run's warm start"},
        {"multistart", "lowest of local and the same solvers from " + std::to_string(opt_.restarts) +
                           " constant guesses drawn uniformly in the input box from (ensemble.seed, step, member)"},
        {"polish",
         "the same solvers as local from the run's own solution: rel_gap_polish is how much a tight "
         "solve lowers the cost from where the run's solve stopped (about 0 when it had converged; "
         "rel_gap also counts a local reference that ends in another valley)"},
        {"restarts", opt_.restarts}};
    return a;
  }

  const ExperimentConfig& cfg_;
  std::string name_, dir_;
  const AuditOptions& opt_;
  OcpT<NX> mpc_;
  ThreadPool pool_;
  std::unique_ptr<Controller> ctrl_;
  bool members_ = false;
  int n_solves_ = 1;
  std::vector<std::unique_ptr<Referee<NX>>> referees_;
  std::map<std::pair<long long, std::string>, double> recorded_;
  CsvWriter csv_;
  double max_violation_ = 0.0;
  long long infeasible_ = 0;
  std::vector<double> gaps_, gaps_ms_, gaps_polish_, spearmans_, weight_l1_;
  long long audited_steps_ = 0, audited_solves_ = 0, lower_elsewhere_ = 0;
  long long voter_pairs_ = 0, discordant_ = 0, discordant_same_basin_ = 0;
};

json audit_controller(const ExperimentConfig& cfg, const Mlp& mlp, const RunTerminalCost& tc, const std::string& name,
                      const std::string& dir, const AuditOptions& opt) {
  if (KinematicsMap::velocity_state(mlp, cfg.weights)) return ControllerAudit<5>(cfg, mlp, tc, name, dir, opt).run();
  return ControllerAudit<3>(cfg, mlp, tc, name, dir, opt).run();
}

}  // namespace

SlsqpOptions slsqp_reference(const SolverOptions& run) {
  SlsqpOptions o = slsqp_options_for_members(run);
  o.maxeval = 1000;
  o.maxtime = 0.0;
  o.xtol_rel = 1e-12;
  o.ftol_rel = 1e-15;
  return o;
}

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = a.size();
  if (n < 2 || b.size() != n) return NAN;
  const std::vector<double> ra = ranks(a), rb = ranks(b);
  const double m = 0.5 * static_cast<double>(n - 1);
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    sab += (ra[i] - m) * (rb[i] - m);
    saa += (ra[i] - m) * (ra[i] - m);
    sbb += (rb[i] - m) * (rb[i] - m);
  }
  if (saa == 0.0 || sbb == 0.0) return NAN;
  return sab / std::sqrt(saa * sbb);
}

json run_audit(const AuditOptions& opt) {
  const std::string& dir = opt.run_dir;
  if (opt.every < 1) throw InputError("--every: expected an integer >= 1");
  if (opt.restarts < 0) throw InputError("--restarts: expected an integer >= 0");
  run_dir::require_complete(dir);
  const json summary = read_json_file(run_dir::file(dir, run_dir::kSummary));
  if (!summary.contains("model") || !summary["model"].contains("sha256") || !summary["model"]["sha256"].is_string())
    throw InputError(dir + "/summary.json: model.sha256: missing (the run predates audit: rerun it)");
  // A resolved config.json has the model's defaults already; setup_run checks the layout too.
  RunSetup setup = setup_run(
      experiment_config_from_json(with_added_keys(read_json_file(dir + "/config.json")), dir + "/config.json"));
  const ExperimentConfig& cfg = setup.cfg;
  const Mlp& mlp = setup.mlp;
  // The replay needs the same network; a calibration added since (metadata) does not matter.
  const json& model = summary["model"];
  if (model.contains("network_sha256")) {
    if (network_sha256(mlp) != model["network_sha256"])
      throw InputError(cfg.weights + ": the network changed since the run (its network_sha256 differs from " + dir +
                       "/summary.json's)");
  } else if (sha256_hex(read_file(cfg.weights)) != model["sha256"].get<std::string>()) {
    throw InputError(cfg.weights + ": weights file changed since the run (its sha256 differs from " + dir +
                     "/summary.json's)");
  }
  const RunTerminalCost tc = run_terminal_cost(cfg, mlp);
  if (!summary.contains("controllers") || !summary["controllers"].is_object())
    throw InputError(dir + "/summary.json: controllers: missing");
  // require_complete checked every controller's files before the (long) audit starts. A
  // controller on the plant's own model (oracle_mpc) has nothing to audit against the network;
  // scenario_mpc solves one NLP over all members at once, not a member's NLP: their traits say so.
  auto audited = [](const std::string& name) { return controller_spec(name).traits.audited; };
  json result;
  for (const auto& [name, entry] : summary["controllers"].items())
    if (audited(name)) result[name] = audit_controller(cfg, mlp, tc, name, dir + "/" + name, opt);
  return result;
}

}  // namespace dmpc
