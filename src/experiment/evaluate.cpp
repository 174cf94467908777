/// @file evaluate.cpp
/// `evaluate`: a network scored on any dataset, or a subset of its rows, against the baselines
/// (data_commands.hpp).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/experiment/data_commands.hpp"
#include "dropout_mpc/experiment/sweep.hpp"  // parse_seeds: the "0,2" / "1-3" lists
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "dropout_mpc/util/sha256.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {

using nlohmann::json;

namespace {

template <class Index>
std::vector<Example> pick(const std::vector<Example>& data, const std::vector<Index>& rows) {
  std::vector<Example> out;
  for (Index i : rows) out.push_back(data[static_cast<std::size_t>(i)]);
  return out;
}

/// The rows of `data` that --rows and --sessions name (both: rows in the range and in a session).
std::vector<Eigen::Index> named_rows(const EvaluateOptions& opt, const std::vector<Example>& data) {
  std::size_t first = 0, last = data.size();
  if (!opt.rows.empty()) {
    const auto colon = opt.rows.find(':');
    try {
      if (colon == std::string::npos) throw std::invalid_argument("");
      std::size_t used = 0;
      first = std::stoul(opt.rows.substr(0, colon), &used);
      if (used != colon) throw std::invalid_argument("");
      last = std::stoul(opt.rows.substr(colon + 1), &used);
      if (used != opt.rows.size() - colon - 1) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InputError("--rows " + opt.rows + ": expected FIRST:LAST, 0-based row numbers with LAST excluded");
    }
    if (!(first < last) || last > data.size())
      throw InputError("--rows " + opt.rows + ": expected 0 <= FIRST < LAST <= " + std::to_string(data.size()) +
                       " (the rows of " + opt.data + ")");
  }
  std::vector<long long> sessions;
  if (!opt.sessions.empty()) {
    sessions = parse_seeds(opt.sessions, "--sessions");
    if (!data.empty() && data.front().session < 0)
      throw InputError("--sessions: " + opt.data +
                       " has no session column (`dataset --session-gap`, or several --log)");
  }
  std::vector<Eigen::Index> rows;
  for (std::size_t i = first; i < last; ++i)
    if (sessions.empty() || std::find(sessions.begin(), sessions.end(), data[i].session) != sessions.end())
      rows.push_back(static_cast<Eigen::Index>(i));
  if (rows.empty()) throw InputError("--sessions/--rows: no row of " + opt.data + " is named");
  return rows;
}

struct Scoring {
  std::vector<Example> scored, fit;
  std::string scored_what, fit_what;
};

Scoring choose_rows(const EvaluateOptions& opt, const Mlp& mlp, const std::vector<Example>& data,
                    const std::string& sha) {
  Scoring s;
  const bool own = mlp.training.contains("data_sha256") && mlp.training["data_sha256"] == sha;
  const bool subset = !opt.rows.empty() || !opt.sessions.empty();
  OwnSplit split;
  std::string split_name;
  if (own) {
    split = own_split(mlp, opt.weights, data);
    split_name = enum_name(split_names(), split.options.split);
  }
  if (own && !subset) {
    s.scored = pick(data, split.test);
    s.scored_what = "the " + split_name + " test split of " + opt.data + " (the network's own training data)";
  } else {
    s.scored = pick(data, named_rows(opt, data));
    s.scored_what = (subset ? "the named rows of " : "every row of ") + opt.data +
                    (own ? " (the network's own training data: rows it trained on are scored too)" : "");
  }
  if (!opt.fit_data.empty()) {
    s.fit = read_dataset(opt.fit_data);
    s.fit_what = "every row of " + opt.fit_data;
  } else if (own) {
    s.fit = pick(data, split.train);
    s.fit_what = "the " + split_name + " training split of " + opt.data;
  } else {
    s.fit = s.scored;
    s.fit_what =
        "the scored rows themselves (in-sample: the baselines' best case; name a training set with --fit-data)";
  }
  return s;
}

/// With previous rates (a velocity-state dataset), every model is scored on the rows that know
/// theirs, beside the first-order lag line: drops the others and returns how many; else keeps all
/// and returns 0.
std::size_t keep_known_previous(std::vector<Example>& scored) {
  const auto unknown = [](const Example& e) { return !e.prev.known; };
  if (std::all_of(scored.begin(), scored.end(), unknown)) return 0;
  const auto end = std::remove_if(scored.begin(), scored.end(), unknown);
  const auto dropped = static_cast<std::size_t>(scored.end() - end);
  scored.erase(end, scored.end());
  return dropped;
}

constexpr std::size_t kBlockRows = 50;  // about 5 s at 10 Hz
constexpr int kDraws = 200;

/// The bootstrap's blocks: at most kBlockRows consecutive scored rows, cut where the session changes.
std::vector<std::vector<std::size_t>> row_blocks(const std::vector<Example>& rows) {
  std::vector<std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (out.empty() || out.back().size() >= kBlockRows || rows[i].session != rows[i - 1].session) out.emplace_back();
    out.back().push_back(i);
  }
  return out;
}

/// Per output, the network's MSE over a baseline's with its block-bootstrap interval and verdict.
json against(const std::vector<Example>& rows, const std::vector<Eigen::Vector3d>& net,
             const std::vector<Eigen::Vector3d>& base, const std::vector<std::vector<std::size_t>>& blocks,
             std::uint64_t which, std::string& line) {
  json j = {{"mse_ratio", json::array()}, {"lo", json::array()}, {"hi", json::array()}, {"verdict", json::array()}};
  std::ostringstream o;
  o << std::setprecision(3);
  for (int c = 0; c < 3; ++c) {
    std::vector<double> a(rows.size()), b(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Eigen::Vector3d y(rows[i].xdot, rows[i].ydot, rows[i].thetadot);
      a[i] = (y[c] - net[i][c]) * (y[c] - net[i][c]);
      b[i] = (y[c] - base[i][c]) * (y[c] - base[i][c]);
    }
    const RatioInterval r = block_ratio_interval(a, b, blocks, kDraws, 0,
                                                 static_cast<std::uint64_t>(Stream::Evaluate) * 16 + which * 4 + c);
    j["mse_ratio"].push_back(r.estimate);
    j["lo"].push_back(r.lo);
    j["hi"].push_back(r.hi);
    j["verdict"].push_back(ratio_verdict(r));
    o << (c ? "; " : "") << r.estimate << " [" << r.lo << ", " << r.hi << "] " << ratio_verdict(r);
  }
  line = o.str();
  return j;
}

/// The lag line's implied time constants -T / ln a per channel (T the fit rows' median step; 0 where
/// a <= 0: no lag at this step; inf where a >= 1), with 5-95 % intervals over 200 draws of blocks
/// of its fit rows, refitted.
json lag_line_time_constants(const std::vector<Example>& fit, const LagLine& line, const std::string& origin,
                             std::string& text) {
  std::vector<double> dt;
  for (const auto& e : fit)
    if (e.prev.known) dt.push_back(e.dt);
  const double T = percentile(dt, 0.5);
  auto tau = [T](double a) { return a <= 0.0 ? 0.0 : a >= 1.0 ? INFINITY : -T / std::log(a); };
  const auto blocks = row_blocks(fit);
  std::vector<double> draws[2];
  for (int d = 0; d < kDraws; ++d) {
    Rng rng(0, static_cast<std::uint64_t>(Stream::Evaluate) * 16 + 15, static_cast<std::uint64_t>(d));
    std::vector<Example> rows;
    for (std::size_t k = 0; k < blocks.size(); ++k)
      for (std::size_t i : blocks[static_cast<std::size_t>(rng.below(blocks.size()))]) rows.push_back(fit[i]);
    bool known = false;
    for (const auto& e : rows) known = known || e.prev.known;
    if (!known) continue;
    const LagLine l = fit_lag_line(rows, origin);
    for (int c = 0; c < 2; ++c) draws[c].push_back(tau(l.pole[c]));
  }
  json j = {{"sample_period", T}, {"estimate", json::array()}, {"lo", json::array()}, {"hi", json::array()}};
  std::ostringstream o;
  o << std::setprecision(3) << "time constant -T / ln(pole), T = " << T << " s: ";
  for (int c = 0; c < 2; ++c) {
    const double lo = percentile(draws[c], 0.05), hi = percentile(draws[c], 0.95);
    j["estimate"].push_back(tau(line.pole[c]));
    j["lo"].push_back(lo);
    j["hi"].push_back(hi);
    o << (c ? ", " : "") << tau(line.pole[c]) << " s [" << lo << ", " << hi << "] (" << (c ? "omega" : "v") << ")";
  }
  o << " (one step, no delay: not fit-plant's delayed lag)";
  text = o.str();
  return j;
}

/// What a reader must know before trusting the scores: R^2 below 0, rows outside the model's
/// training range, few distinct commands.
std::vector<std::string> score_warnings(const Mlp& mlp, const std::string& weights, const std::vector<Example>& rows,
                                        const FitQuality& qn) {
  std::vector<std::string> w;
  const char* out[3] = {"xdot", "ydot", "thetadot"};
  for (int c = 0; c < 3; ++c)
    if (qn.r2[c] < 0.0)
      w.push_back("the network's R^2 on " + std::string(out[c]) + " is " + format_double(qn.r2[c]) +
                  " < 0: worse than the scored rows' mean");
  if (const auto range = trained_command_range(mlp, weights)) {
    std::size_t outside = 0;
    for (const auto& e : rows)
      if (e.v < range->lo[0] || e.v > range->hi[0] || e.omega < range->lo[1] || e.omega > range->hi[1]) ++outside;
    if (outside > 0) {
      std::ostringstream o;
      o << std::setprecision(3) << outside << " of " << rows.size() << " scored rows ("
        << 100.0 * static_cast<double>(outside) / static_cast<double>(rows.size())
        << " %) have commands outside the model's training range (v in [" << range->lo[0] << ", " << range->hi[0]
        << "], omega in [" << range->lo[1] << ", " << range->hi[1] << "]): the network extrapolates there";
      w.push_back(o.str());
    }
  }
  std::vector<std::pair<double, double>> cmds;
  for (const auto& e : rows) cmds.emplace_back(e.v, e.omega);
  std::sort(cmds.begin(), cmds.end());
  const auto distinct = static_cast<std::size_t>(std::unique(cmds.begin(), cmds.end()) - cmds.begin());
  if (distinct < kMinDistinctCommands)
    w.push_back("the scored rows hold " + std::to_string(distinct) + " distinct commands (fewer than " +
                std::to_string(kMinDistinctCommands) + "): the scores rest on them");
  return w;
}

}  // namespace

std::string run_evaluate(const EvaluateOptions& opt) {
  const Mlp mlp = load_mlp(opt.weights);
  const KinematicsMap map = KinematicsMap::of(mlp, opt.weights);
  const std::string text = read_file(opt.data);
  const auto data = dataset_from_table(parse_csv(text, opt.data));
  Scoring s = choose_rows(opt, mlp, data, sha256_hex(text));
  const std::size_t without_prev = keep_known_previous(s.scored);
  const bool with_prev = !s.scored.empty() && s.scored.front().prev.known;
  if (map.has_velocity() && !with_prev)
    throw InputError(opt.data + ": " + opt.weights +
                     " is a velocity-state model (inputs v_b, omega_b) and reads the "
                     "previous rates: make the dataset with `dataset --previous-rates`");
  const SlipFit slip = fit_unicycle_slip(s.fit);
  const LagLine lag = with_prev ? fit_lag_line(s.fit, opt.fit_data.empty() ? opt.data : opt.fit_data) : LagLine{};
  NetworkDynamics net(mlp);
  std::vector<Eigen::Vector3d> p_net, p_uni, p_lag, p_zero(s.scored.size(), Eigen::Vector3d::Zero());
  for (const auto& e : s.scored) {
    p_net.push_back(net.rates(Vec3(e.x, e.y, e.theta), Vec2(e.v, e.omega), Vec2(e.prev.forward, e.prev.heading)));
    p_uni.push_back(unicycle_rates(slip, e));
    if (with_prev) p_lag.push_back(lag_line_rates(lag, e));
  }
  const FitQuality qn = fit_quality(s.scored, p_net), qu = fit_quality(s.scored, p_uni),
                   qz = fit_quality(s.scored, p_zero);
  json report = {{"weights", opt.weights},
                 {"data", opt.data},
                 {"scored", s.scored_what},
                 {"baselines_fitted_on", s.fit_what},
                 {"n_scored", s.scored.size()},
                 {"n_fit", s.fit.size()},
                 {"frame", "world: (xdot, ydot, thetadot), every model's rates rotated into the world frame"},
                 {"outputs", {"xdot", "ydot", "thetadot"}},
                 {"network", {{"mse", json_array(qn.mse)}, {"r2", json_array(qn.r2)}}},
                 {"unicycle_slip",
                  {{"slip_v", slip.slip_v},
                   {"slip_omega", slip.slip_omega},
                   {"mse", json_array(qu.mse)},
                   {"r2", json_array(qu.r2)}}},
                 {"zero", {{"mse", json_array(qz.mse)}, {"r2", json_array(qz.r2)}}}};
  const FitQuality ql = with_prev ? fit_quality(s.scored, p_lag) : FitQuality{};
  std::string lag_tau_text;
  // Each ratio with its interval over blocks of the scored rows (the predictions are fixed: the
  // interval is the scoring's uncertainty, not the baselines' fit).
  const auto blocks = row_blocks(s.scored);
  std::string l_uni, l_zero, l_lag;
  report["network"]["against"] = {{"unicycle_slip", against(s.scored, p_net, p_uni, blocks, 0, l_uni)},
                                  {"zero", against(s.scored, p_net, p_zero, blocks, 1, l_zero)}};
  if (with_prev) report["network"]["against"]["lag_line"] = against(s.scored, p_net, p_lag, blocks, 2, l_lag);
  report["bootstrap"] = {
      {"draws", kDraws}, {"blocks", blocks.size()}, {"block_rows", kBlockRows}, {"interval", "5-95 %"}};
  const std::vector<std::string> warnings = score_warnings(mlp, opt.weights, s.scored, qn);
  report["warnings"] = warnings;
  if (with_prev) {
    report["n_without_previous_rates"] = without_prev;
    report["lag_line"] = {
        {"pole", json_array(lag.pole)},
        {"input", json_array(lag.input)},
        {"n_fit", lag.rows},
        {"mse", json_array(ql.mse)},
        {"r2", json_array(ql.r2)},
        {"time_constant",
         lag_line_time_constants(s.fit, lag, opt.fit_data.empty() ? opt.data : opt.fit_data, lag_tau_text)}};
  }
  if (!opt.out.empty()) write_file_atomic(opt.out, report.dump(2) + "\n");
  std::ostringstream o;
  o << std::setprecision(4) << "evaluate: " << opt.weights << " on " << s.scored_what << ", " << s.scored.size()
    << " rows"
    << (with_prev ? " (" + std::to_string(without_prev) + " more begin their segment: no previous rates)" : "")
    << "; baselines fitted on " << s.fit_what << ", " << s.fit.size()
    << " rows.\nMSE and R^2 in the world frame (xdot, ydot, thetadot):\n";
  auto row = [&](const std::string& name, const FitQuality& q) {
    o << "  " << std::left << std::setw(34) << name << q.mse[0] << ", " << q.mse[1] << ", " << q.mse[2] << "   R^2 "
      << q.r2[0] << ", " << q.r2[1] << ", " << q.r2[2] << "\n";
  };
  row("network (full)", qn);
  std::ostringstream uni, line;
  uni << std::setprecision(3) << "unicycle, slip " << slip.slip_v << ", " << slip.slip_omega;
  row(uni.str(), qu);
  line << std::setprecision(3) << "lag line, pole " << lag.pole[0] << ", " << lag.pole[1];
  if (with_prev) row(line.str(), ql);
  row("zero", qz);
  o << "network MSE over each baseline's (xdot; ydot; thetadot), 5-95 % over " << kDraws << " draws of "
    << blocks.size() << " blocks of up to " << kBlockRows << " consecutive rows:\n"
    << "  unicycle: " << l_uni << "\n";
  if (with_prev)
    o << "  lag line: " << l_lag << "\n"
      << "the lag line's " << lag_tau_text << "\n";
  o << "  zero:     " << l_zero << "\n";
  for (const std::string& w : warnings) o << "warning: " << w << "\n";
  std::string text_out = o.str();
  if (!opt.out.empty())
    text_out += "evaluate: wrote " + opt.out;
  else
    text_out.pop_back();
  return text_out;
}

}  // namespace dmpc
