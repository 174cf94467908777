#pragma once
/// @file audit.hpp
/// `dropout_mpc audit RUN_DIR`: how close to optimal the member solves of a finished run were.
/// The run is replayed (same config, weights, masks from (seed, step, member) and warm starts,
/// checked against the recorded costs), and at every K-th step each solve is redone against two
/// references:
///   local      = the lowest cost of SLSQP at 1000 evaluations with tight tolerances and, where it
///                applies (unblocked, no terminal or state constraint), box_ddp run to its
///                convergence test, both from the warm start the run used;
///   multistart = the lowest of local and of the same solvers from R seeded constant guesses.
///   rel_gap = (cost - local) / local,  rel_gap_multistart = (cost - multistart) / multistart.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/mpc/shooting.hpp"

namespace dmpc {

struct AuditOptions {
  std::string run_dir;
  int every = 1;     ///< audit steps 0, K, 2K, ...
  int restarts = 4;  ///< seeded constant guesses of the multistart reference
  int threads = 0;   ///< 0: all cores
};

/// The local reference's SLSQP options for a run's NLP (blocked as its member solves are):
/// maxeval 1000, xtol_rel 1e-12, ftol_rel 1e-15, no time limit.
SlsqpOptions slsqp_reference(const SolverOptions& run);

/// Audits both controllers of a run directory; writes <controller>/audit.csv and audit.json and
/// returns {controller: audit.json content}. Throws InputError for a directory it cannot audit.
nlohmann::json run_audit(const AuditOptions& opt);

/// A one-screen table of run_audit's result.
std::string format_audit(const nlohmann::json& audit);

/// Spearman's rank correlation (average ranks for ties); NaN for fewer than 2 pairs or a
/// constant series.
double spearman(const std::vector<double>& a, const std::vector<double>& b);

}  // namespace dmpc
