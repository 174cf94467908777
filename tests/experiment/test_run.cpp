#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "dropout_mpc/util/fileio.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

test::CommandResult run(const std::string& args) { return test::run_dmpc("run " + args); }

const std::map<std::string, std::vector<std::string>> kHeaders = {
    {"trajectory.csv", {"step", "t", "x", "y", "theta"}},
    {"inputs.csv", {"step", "t", "v", "omega", "v_nn", "omega_nn", "v_ens", "omega_ens"}},
    {"members.csv", {"step", "t", "member", "cost", "weight", "v", "omega", "status"}},
    // The shipped model's calibration has the conformal intervals at 0.68 and 0.95 (issue 22).
    {"uncertainty.csv", {"step",    "t",         "mean_x",          "mean_y",          "mean_theta",          "std_x",
                         "std_y",   "std_theta", "epistemic_std_x", "epistemic_std_y", "epistemic_std_theta", "lo_68_x",
                         "hi_68_x", "lo_68_y",   "hi_68_y",         "lo_68_theta",     "hi_68_theta",         "lo_95_x",
                         "hi_95_x", "lo_95_y",   "hi_95_y",         "lo_95_theta",     "hi_95_theta"}},
    {"calibration.csv", {"step", "t", "err_x", "err_y", "err_theta", "z_x", "z_y", "z_theta"}},
};

// calibration.csv against trajectory.csv and uncertainty.csv: err = x_{s+1} - mean_s (heading
// wrapped), z = err / std; metrics.json's 1-sigma coverage from the same rows. std_* is the
// reported model's std, recomputed here from the epistemic columns, the heading, the input and the
// residual and scale that metrics.json states (README "Is the uncertainty calibrated?").
void check_calibration(const std::string& dir, const std::string& expected_model) {
  const auto traj = test::read_text_csv(dir + "/trajectory.csv");
  const auto unc = test::read_text_csv(dir + "/uncertainty.csv");
  const auto cal = test::read_text_csv(dir + "/calibration.csv");
  const auto inp = test::read_text_csv(dir + "/inputs.csv");
  const json m = json::parse(test::slurp(dir + "/metrics.json"));
  const json& u = m["uncertainty"];
  ASSERT_EQ(u["model"], expected_model);
  EXPECT_EQ(m["calibration"]["model"], expected_model);
  ASSERT_EQ(cal.rows.size(), unc.rows.size());
  auto vec = [](const json& j) { return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); };
  const Eigen::Vector3d a = vec(u["residual"]["a"]), b = vec(u["residual"]["b_v2"]), c = vec(u["residual"]["c_omega2"]);
  const Eigen::Vector3d scale = vec(u["scale"]);
  if (expected_model == "epistemic") {
    EXPECT_EQ(a + b + c, Eigen::Vector3d::Zero());
    EXPECT_EQ(scale, Eigen::Vector3d::Ones());
  } else {
    EXPECT_GT(a.minCoeff(), 0.0);
  }
  int inside[3] = {0, 0, 0};
  for (std::size_t s = 0; s < cal.rows.size(); ++s) {
    const double th = std::stod(traj.rows[s][4]), v = std::stod(inp.rows[s][2]), w = std::stod(inp.rows[s][3]);
    const Eigen::Vector3d q = a + b * v * v + c * w * w;  // body frame: along, cross, heading
    const double T = 0.1, cs = std::cos(th), sn = std::sin(th);
    const Eigen::Vector3d res(cs * cs * q[0] + sn * sn * q[1], sn * sn * q[0] + cs * cs * q[1], q[2]);
    for (int j = 0; j < 3; ++j) {
      double e = std::stod(traj.rows[s + 1][2 + j]) - std::stod(unc.rows[s][2 + j]);
      if (j == 2) e = std::remainder(e, 2 * M_PI);
      EXPECT_NEAR(std::stod(cal.rows[s][2 + j]), e, 1e-12) << "step " << s;
      const double epi = std::stod(unc.rows[s][8 + j]);
      const double sd = std::stod(unc.rows[s][5 + j]);
      EXPECT_NEAR(sd, scale[j] * std::sqrt(epi * epi + T * T * res[j]), 1e-12 * sd)
          << "step " << s << " component " << j;
      EXPECT_NEAR(std::stod(cal.rows[s][5 + j]), e / sd, 1e-9 * std::max(1.0, std::abs(e / sd))) << "step " << s;
      inside[j] += std::abs(e) <= sd;
    }
  }
  for (int j = 0; j < 3; ++j)
    EXPECT_DOUBLE_EQ(m["calibration"]["coverage_1sigma"][j].get<double>(),
                     static_cast<double>(inside[j]) / static_cast<double>(cal.rows.size()));
  // Every model up to the reported one is scored on the same errors; the reported one is "calibration".
  EXPECT_EQ(m["calibration_by_model"][expected_model]["coverage_1sigma"], m["calibration"]["coverage_1sigma"]);
  EXPECT_TRUE(m["calibration_by_model"].contains("epistemic"));
}

double num(const std::string& s) { return std::stod(s); }

// Recomputes eqs. (10)-(12) from members.csv and checks inputs.csv, step by step.
void check_votes(const std::string& dir, double kappa, double lambda, double xi) {
  const auto members = test::read_text_csv(dir + "/members.csv");
  const auto inputs = test::read_text_csv(dir + "/inputs.csv");
  std::map<long long, std::vector<std::size_t>> by_step;
  for (std::size_t r = 0; r < members.rows.size(); ++r) by_step[std::stoll(members.rows[r][0])].push_back(r);
  ASSERT_EQ(by_step.size(), inputs.rows.size());
  for (const auto& row : inputs.rows) {
    const long long step = std::stoll(row[0]);
    std::vector<double> c, v, w, wfile;
    for (std::size_t r : by_step[step]) {
      const auto& m = members.rows[r];
      const std::string status = m[7];
      const bool voter = (status == "ok" || status == "maxeval" || status == "maxtime" || status == "roundoff" ||
                          status == "infeasible") &&
                         std::isfinite(num(m[3]));
      if (!voter) {
        EXPECT_EQ(num(m[4]), 0.0);
        continue;
      }
      c.push_back(num(m[3]));
      v.push_back(num(m[5]));
      w.push_back(num(m[6]));
      wfile.push_back(num(m[4]));
    }
    const double n = static_cast<double>(c.size());
    double v_ens = num(row[4]), w_ens = num(row[5]);  // default: nobody voted -> u_nn
    if (!c.empty()) {
      double mean = 0, var = 0;
      for (double x : c) mean += x / n;
      for (double x : c) var += (x - mean) * (x - mean) / n;
      const double sd = std::sqrt(var);
      std::vector<double> wt;
      for (double x : c) wt.push_back(std::exp(-((c.size() > 1 && sd > 0) ? (x - mean) / sd : 0.0) / kappa));
      const double lo = *std::min_element(wt.begin(), wt.end()), hi = *std::max_element(wt.begin(), wt.end());
      double sw = 0, sv = 0, so = 0;
      for (std::size_t i = 0; i < wt.size(); ++i) {
        wt[i] = hi > lo ? (wt[i] - lo) / (hi - lo) : 1.0;
        EXPECT_NEAR(wt[i], wfile[i], 1e-12) << "step " << step;
        sw += wt[i];
        sv += wt[i] * v[i];
        so += wt[i] * w[i];
      }
      v_ens = sv / sw;
      w_ens = so / sw;
    }
    EXPECT_NEAR(num(row[6]), v_ens, 1e-12) << "step " << step;
    EXPECT_NEAR(num(row[7]), w_ens, 1e-12) << "step " << step;
    const double vb = std::clamp(lambda * num(row[4]) + xi * v_ens, -1.0, 1.0);
    const double wb = std::clamp(lambda * num(row[5]) + xi * w_ens, -1.5, 1.5);
    EXPECT_NEAR(num(row[2]), vb, 1e-12) << "step " << step;
    EXPECT_NEAR(num(row[3]), wb, 1e-12) << "step " << step;
  }
}

// metrics.json's split_votes recomputed from members.csv and inputs.csv.
void check_split_votes(const std::string& dir) {
  const auto members = test::read_text_csv(dir + "/members.csv");
  const auto inputs = test::read_text_csv(dir + "/inputs.csv");
  std::map<long long, std::vector<std::pair<double, double>>> by_step;  // (weight, v)
  for (const auto& m : members.rows) by_step[std::stoll(m[0])].emplace_back(num(m[4]), num(m[5]));
  long long steps = 0, split = 0, slower = 0, as_nn = 0;
  for (const auto& row : inputs.rows) {
    bool fwd = false, rev = false;
    double min_speed = INFINITY;
    for (const auto& [w, v] : by_step[std::stoll(row[0])])
      if (w > 0) fwd = fwd || v > 0, rev = rev || v < 0, min_speed = std::min(min_speed, std::abs(v));
    steps += std::isfinite(min_speed);
    if (fwd && rev) {
      ++split;
      slower += std::abs(num(row[6])) < min_speed;
      as_nn += (num(row[2]) > 0) == (num(row[4]) > 0);
    }
  }
  const json sv = json::parse(test::slurp(dir + "/metrics.json"))["split_votes"];
  EXPECT_EQ(sv["steps_with_voters"], steps);
  EXPECT_EQ(sv["split_steps"], split);
  EXPECT_EQ(sv["ens_slower_than_every_voter"], slower);
  EXPECT_EQ(sv["applied_sign_as_nn"], as_nn);
}

class Scenario : public ::testing::TestWithParam<std::string> {};

// "scenario" with the shipped default (converged box_ddp member solves), "scenario_slsqp" with
// SLSQP's own defaults (15 evaluations, tail blocking: one key away), "scenario_feedback" with the
// default and the feedback warm start.
TEST_P(Scenario, BothControllersReachTheGoalAndWriteTheSpecifiedFiles) {
  std::string scenario = GetParam(), extra;
  if (const auto p = scenario.find("_slsqp"); p != std::string::npos) {
    scenario.resize(p);
    extra = " --set mpc.solver.method=slsqp";
  }
  if (const auto p = scenario.find("_feedback"); p != std::string::npos) {
    scenario.resize(p);
    extra = " --set ensemble.warm_start=feedback";
  }
  const std::string dir = test::temp_dir(GetParam());
  const auto r = run("--config configs/" + scenario + ".json --out " + dir + "/run --set ensemble.threads=2" + extra);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reached goal              yes             yes"), std::string::npos) << r.output;
  const json summary = json::parse(test::slurp(dir + "/run/summary.json"));
  const json cfg = json::parse(test::slurp(dir + "/run/config.json"));
  EXPECT_EQ(cfg["ensemble"]["M"], 10);
  EXPECT_NEAR(cfg["ensemble"]["xi"].get<double>(), 0.3, 1e-15);  // unset: 1 - lambda
  for (const std::string ctrl : {"neural_mpc", "dropout_mpc"}) {
    const std::string d = dir + "/run/" + ctrl;
    const json m = json::parse(test::slurp(d + "/metrics.json"));
    EXPECT_TRUE(m["reached_goal"].get<bool>()) << ctrl;
    EXPECT_LE(m["final_error"]["norm"].get<double>(), 0.05) << ctrl;
    EXPECT_LT(m["time_to_goal"].get<double>(), 0.5 * cfg["scenario"]["max_time"].get<double>()) << ctrl;
    EXPECT_EQ(summary["controllers"][ctrl]["reached_goal"], true);
    for (const auto& [file, header] : kHeaders) {
      const auto t = test::read_text_csv(d + "/" + file);
      EXPECT_EQ(t.header, header) << ctrl << "/" << file;
    }
    const long long steps = m["steps"].get<long long>();
    EXPECT_EQ(test::read_text_csv(d + "/trajectory.csv").rows.size(), static_cast<std::size_t>(steps + 1));
    EXPECT_EQ(test::read_text_csv(d + "/inputs.csv").rows.size(), static_cast<std::size_t>(steps));
    EXPECT_EQ(test::read_text_csv(d + "/uncertainty.csv").rows.size(), static_cast<std::size_t>(steps));
    EXPECT_EQ(test::read_text_csv(d + "/members.csv").rows.size(),
              static_cast<std::size_t>(ctrl == "dropout_mpc" ? 10 * steps : 0));
    EXPECT_EQ(m["step_time_ms"]["per_step"].size(), static_cast<std::size_t>(steps));
    if (extra.find("slsqp") == std::string::npos) {
      // The shipped default (a config that names no solver): box_ddp, every solve to convergence
      // (status ok, or a stall at rounding level: roundoff), none stopped by a budget.
      EXPECT_EQ(cfg["mpc"]["solver"]["method"], "box_ddp");
      EXPECT_EQ(m["solves"]["by_status"]["maxeval"], 0) << ctrl;
      EXPECT_EQ(m["solves"]["by_status"]["maxtime"], 0) << ctrl;
      EXPECT_GE(m["solves"]["by_status"]["ok"].get<double>(), 0.99 * m["solves"]["total"].get<double>()) << ctrl;
    } else {
      EXPECT_GT(m["solves"]["by_status"]["maxeval"].get<long long>(), 0) << ctrl << ": SLSQP's budget of 15";
    }
    for (const char* k : {"A", "B", "P", "P_source"}) EXPECT_TRUE(m["terminal_cost"].contains(k)) << k;
    // The final trajectory row is the final state of the metrics.
    const auto tr = test::read_text_csv(d + "/trajectory.csv");
    EXPECT_EQ(num(tr.rows.back()[2]), m["final_state"][0].get<double>());
    // The uncertainty is a real spread of the members' predictions.
    const auto u = test::read_text_csv(d + "/uncertainty.csv");
    EXPECT_GT(num(u.rows[0][5]) + num(u.rows[0][6]), 0.0);
  }
  check_votes(dir + "/run/dropout_mpc", 1.0, 0.7, 0.3);
  check_split_votes(dir + "/run/dropout_mpc");
  // The shipped model carries a calibration fitted at control.period 0.1: the default reports it.
  check_calibration(dir + "/run/dropout_mpc", "calibrated");
  check_calibration(dir + "/run/neural_mpc", "calibrated");
  // The neural MPC applies its own input.
  for (const auto& row : test::read_text_csv(dir + "/run/neural_mpc/inputs.csv").rows) {
    EXPECT_EQ(row[2], row[4]);
    EXPECT_EQ(row[3], row[5]);
  }
}

INSTANTIATE_TEST_SUITE_P(Shipped, Scenario,
                         ::testing::Values("parking", "point_goal", "parking_slsqp", "point_goal_slsqp",
                                           "parking_feedback", "point_goal_feedback"));

TEST(Run, SameSeedGivesIdenticalFilesWithOneAndTwoThreads) {
  const std::string dir = test::temp_dir("det");
  const std::string base = "--config configs/parking.json --set scenario.max_time=1.5 --seed 4 ";
  ASSERT_EQ(run(base + "--out " + dir + "/t1 --set ensemble.threads=1").exit_code, 0);
  ASSERT_EQ(run(base + "--out " + dir + "/t2 --set ensemble.threads=2").exit_code, 0);
  ASSERT_EQ(run(base + "--out " + dir + "/t2b --set ensemble.threads=2").exit_code, 0);
  for (const std::string ctrl : {"neural_mpc", "dropout_mpc"})
    for (const char* f :
         {"trajectory.csv", "inputs.csv", "members.csv", "uncertainty.csv", "calibration.csv", "solves.csv"}) {
      const std::string a = test::slurp(dir + "/t1/" + ctrl + "/" + f);
      EXPECT_FALSE(a.empty());
      EXPECT_EQ(a, test::slurp(dir + "/t2/" + ctrl + "/" + f)) << ctrl << "/" << f;
      EXPECT_EQ(a, test::slurp(dir + "/t2b/" + ctrl + "/" + f)) << ctrl << "/" << f;
    }
  // Another seed: other noise, other masks.
  ASSERT_EQ(run("--config configs/parking.json --set scenario.max_time=1.5 --seed 5 --out " + dir + "/s5").exit_code,
            0);
  EXPECT_NE(test::slurp(dir + "/t1/dropout_mpc/trajectory.csv"), test::slurp(dir + "/s5/dropout_mpc/trajectory.csv"));
}

TEST(Run, BothControllersSeeTheSameNoiseAndLambdaOneIsNeuralMpc) {
  const std::string dir = test::temp_dir("lambda1");
  const auto r =
      run("--config configs/parking.json --set scenario.max_time=1.0 --set ensemble.lambda=1 --set "
          "ensemble.M=3 --out " +
          dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json cfg = json::parse(test::slurp(dir + "/run/config.json"));
  EXPECT_EQ(cfg["ensemble"]["M"], 3);
  EXPECT_EQ(cfg["ensemble"]["lambda"], 1);
  // xi is unset in parking.json, so it resolves to 1 - lambda = 0: plain neural MPC.
  EXPECT_EQ(cfg["ensemble"]["xi"], 0.0);
  const auto r2 =
      run("--config configs/parking.json --set scenario.max_time=1.0 --set ensemble.lambda=1 --set "
          "ensemble.xi=0 --set ensemble.M=3 --out " +
          dir + "/run2");
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  // With lambda = 1, xi = 0 Dropout MPC applies u_nn: the same closed loop as neural MPC.
  EXPECT_EQ(test::slurp(dir + "/run2/neural_mpc/trajectory.csv"),
            test::slurp(dir + "/run2/dropout_mpc/trajectory.csv"));
  EXPECT_EQ(test::slurp(dir + "/run/neural_mpc/trajectory.csv"), test::slurp(dir + "/run/dropout_mpc/trajectory.csv"));
  // With xi set explicitly, lambda = 1 is not neural MPC.
  const auto r3 =
      run("--config configs/parking.json --set scenario.max_time=1.0 --set ensemble.lambda=1 --set "
          "ensemble.xi=0.3 --set ensemble.M=3 --out " +
          dir + "/run3");
  ASSERT_EQ(r3.exit_code, 0) << r3.output;
  EXPECT_NE(test::slurp(dir + "/run3/neural_mpc/inputs.csv"), test::slurp(dir + "/run3/dropout_mpc/inputs.csv"));
  EXPECT_EQ(test::read_text_csv(dir + "/run2/dropout_mpc/members.csv").rows.size(),
            3 * test::read_text_csv(dir + "/run2/dropout_mpc/inputs.csv").rows.size());
}

TEST(Run, PaperTerminalEqualityRunsToTheEndAndReportsItPerStep) {
  const std::string dir = test::temp_dir("paper");
  const auto r = run("--config configs/paper_parking.json --set ensemble.M=4 --out " + dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto solves = test::read_text_csv(dir + "/run/dropout_mpc/solves.csv");
  EXPECT_EQ(solves.header,
            (std::vector<std::string>{"step", "t", "member", "status", "evaluations", "cost", "terminal_violation",
                                      "terminal_met", "obstacle_violation", "margin_scale"}));
  const json m = json::parse(test::slurp(dir + "/run/dropout_mpc/metrics.json"));
  ASSERT_EQ(solves.rows.size(), 5 * m["steps"].get<std::size_t>());
  long long met = 0;
  for (const auto& row : solves.rows) {
    const bool flag = row[7] == "1";
    EXPECT_EQ(flag, num(row[6]) <= 1e-4) << "step " << row[0];
    met += flag;
  }
  EXPECT_EQ(m["terminal_constraint"]["solves_met"].get<long long>(), met);
  EXPECT_EQ(m["terminal_constraint"]["type"], "equality");
  EXPECT_NE(r.output.find("terminal met (solves)"), std::string::npos) << r.output;
}

TEST(Run, HorizonsAreWrittenForTheRequestedSteps) {
  const std::string dir = test::temp_dir("hz");
  const auto r =
      run("--config configs/parking.json --set scenario.max_time=1.0 --set ensemble.M=2 "
          "--set 'output.horizons=[0,3]' --out " +
          dir + "/run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto h = test::read_text_csv(dir + "/run/dropout_mpc/horizons.csv");
  EXPECT_EQ(h.header, (std::vector<std::string>{"step", "member", "k", "x", "y", "theta"}));
  EXPECT_EQ(h.rows.size(), 2u * 3u * 21u);  // 2 steps x (nn + 2 members) x (N + 1) states
  EXPECT_EQ(h.rows[0][1], "nn");
  EXPECT_EQ(num(h.rows[0][3]), 0.0);  // x_0 is the start state
}

struct ConfigError {
  std::string name, args, expected;
};
void PrintTo(const ConfigError& c, std::ostream* os) { *os << c.name; }

class RunConfigErrors : public ::testing::TestWithParam<ConfigError> {};

TEST_P(RunConfigErrors, ExitWith2AndAOneLineMessageNamingTheKey) {
  const std::string dir = test::temp_dir("err");
  test::write_text(dir + "/typo.json", R"({"ensemble": {"lamda": 0.5}})");
  test::write_text(dir + "/type.json", R"({"ensemble": {"M": "ten"}})");
  test::write_text(dir + "/old.json", R"({"mpc": {"solver": {"xtol_rel": 1e-6}}})");
  test::write_text(dir + "/old_block.json", R"({"mpc": {"blocking": {"length": 1}}})");
  test::write_text(dir + "/syntax.json", "{\n \"ensemble\": {\"M\": 10,}\n}\n");
  test::write_text(
      dir + "/names.json",
      R"({"format":"dropout-mpc-mlp/1","inputs":["a","b","c","d","e"],"outputs":["p","q","r"],"activation":"sigmoid","dropout":{"p":0.2,"sites":[]},"input_scaling":{"mean":[0,0,0,0,0],"std":[1,1,1,1,1]},"output_scaling":{"mean":[0,0,0],"std":[1,1,1]},"layers":[{"weight":[[0,0,0,0,0],[0,0,0,0,0],[0,0,0,0,0]],"bias":[0,0,0]}]})");
  std::string args = GetParam().args;
  for (std::size_t p; (p = args.find("DIR")) != std::string::npos;) args.replace(p, 3, dir);
  const auto r = run(args + " --out " + dir + "/out");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  std::string expected = GetParam().expected;
  for (std::size_t p; (p = expected.find("DIR")) != std::string::npos;) expected.replace(p, 3, dir);
  EXPECT_NE(r.output.find(expected), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out"));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RunConfigErrors,
    ::testing::Values(
        ConfigError{"UnknownKey", "--config DIR/typo.json", "DIR/typo.json: ensemble.lamda: unknown key"},
        ConfigError{"WrongType", "--config DIR/type.json",
                    "DIR/type.json: ensemble.M: expected an integer, got string \"ten\""},
        ConfigError{"MalformedJson", "--config DIR/syntax.json", "DIR/syntax.json:2:"},
        ConfigError{"MissingConfig", "--config DIR/none.json", "DIR/none.json: cannot read file"},
        ConfigError{"NegativeM", "--config configs/parking.json --set ensemble.M=-1",
                    "ensemble.M: expected an integer in [0,"},
        ConfigError{"PIsOne", "--config configs/parking.json --set ensemble.dropout_p=1",
                    "ensemble.dropout_p: expected a number in [0, 1)"},
        ConfigError{"KappaZero", "--config configs/parking.json --set ensemble.kappa=0",
                    "ensemble.kappa: expected a number > 0"},
        ConfigError{"NegativeLambda", "--config configs/parking.json --set ensemble.lambda=-0.1",
                    "ensemble.lambda: expected a number >= 0"},
        ConfigError{"HorizonZero", "--config configs/parking.json --set mpc.horizon=0",
                    "mpc.horizon: expected an integer in [1,"},
        ConfigError{"BlockLengthZero", "--config configs/parking.json --set mpc.solver.slsqp.blocking.length=0",
                    "mpc.solver.slsqp.blocking.length: expected an integer in [1,"},
        ConfigError{"BlockingUnknownKey", "--config configs/parking.json --set mpc.solver.slsqp.blocking.size=2",
                    "--set: mpc.solver.slsqp.blocking.size: unknown key"},
        // Keys that moved under their solver (issue 23): one line naming the key that replaced them.
        ConfigError{"MovedBlocking", "--config configs/parking.json --set mpc.blocking.length=1",
                    "--set: mpc.blocking.length: moved to mpc.solver.slsqp.blocking.length"},
        ConfigError{"MovedMaxeval", "--config configs/parking.json --set mpc.solver.maxeval=200",
                    "--set: mpc.solver.maxeval: moved to mpc.solver.slsqp.maxeval"},
        ConfigError{"MovedKeyInFile", "--config DIR/old.json",
                    "DIR/old.json: mpc.solver.xtol_rel: moved to mpc.solver.slsqp.xtol_rel"},
        ConfigError{"MovedBlockInFile", "--config DIR/old_block.json",
                    "DIR/old_block.json: mpc.blocking: moved to mpc.solver.slsqp.blocking"},
        ConfigError{"NoStoppingCriterion",
                    "--config configs/parking.json --set mpc.solver.slsqp.xtol_rel=0 --set mpc.solver.slsqp.ftol_rel=0 "
                    "--set mpc.solver.slsqp.maxeval=0",
                    "mpc.solver.slsqp: expected at least one stopping criterion"},
        ConfigError{"DtZero", "--config configs/parking.json --set mpc.dt=0", "mpc.dt: expected a number > 0"},
        ConfigError{"ToleranceNegative", "--config configs/parking.json --set scenario.tolerance=-1",
                    "scenario.tolerance: expected a number > 0"},
        ConfigError{"NoiseNegative", "--config configs/parking.json --set 'plant.noise_std=[0,-1,0]'",
                    "plant.noise_std[1]: expected a number >= 0"},
        ConfigError{"UminAboveUmax", "--config configs/parking.json --set 'mpc.u_min=[2,-1]'",
                    "mpc.u_min: expected u_min < u_max"},
        ConfigError{"GoalLength", "--config configs/parking.json --set 'scenario.goal=[0,1]'",
                    "scenario.goal: expected 3 numbers, got 2"},
        ConfigError{"SetUnknown", "--config configs/parking.json --set ensemble.lamda=0.5",
                    "--set: ensemble.lamda: unknown key"},
        ConfigError{"SetBadValue", "--config configs/parking.json --set ensemble.M=ten",
                    "--set: ensemble.M: expected an integer, got 'ten'"},
        // Invalid UTF-8 from the command line (found by fuzz_config): an error, not std::terminate.
        ConfigError{"SetNotUtf8", "--config configs/parking.json --set \"$(printf 'ensemble.xi=M\\263')\"",
                    "--set: not valid UTF-8"},
        ConfigError{"FeedbackNeedsBoxDdp",
                    "--config configs/parking.json --set mpc.solver.method=slsqp --set ensemble.warm_start=feedback",
                    "ensemble.warm_start: feedback needs mpc.solver.method = box_ddp"},
        ConfigError{"BoxDdpEquality", "--config configs/paper_parking.json --set mpc.solver.method=box_ddp",
                    "mpc.solver.method: box_ddp has no terminal constraint"},
        ConfigError{"BoxDdpExactRk4", "--config configs/parking.json --set mpc.integrator=rk4",
                    "mpc.solver.method: box_ddp's exact second-order terms need mpc.integrator = euler"},
        ConfigError{"SolverMethodUnknown", "--config configs/parking.json --set mpc.solver.method=ipopt",
                    "mpc.solver.method: expected one of"},
        ConfigError{"SetNumberOverflow", "--config configs/parking.json --set ensemble.M=3e999",
                    "--set: ensemble.M: expected an integer, got '3e999'"},
        ConfigError{"SetNoEquals", "--config configs/parking.json --set ensemble.M",
                    "--set ensemble.M: expected key=value"},
        ConfigError{"PeriodNotMultiple", "--config configs/parking.json --set control.period=0.105",
                    "control.period: expected an integer multiple of plant.dt"},
        ConfigError{"MissingWeights", "--config configs/parking.json --weights DIR/none.json",
                    "DIR/none.json: cannot read file"},
        ConfigError{"UnknownController", "--config configs/parking.json --set 'controllers=[\"neural_mpc\",\"lqr\"]'",
                    "controllers: expected names from neural_mpc, dropout_mpc, oracle_mpc, cautious_dropout_mpc, "
                    "scenario_mpc, mean_vote_mpc, got \"lqr\""},
        ConfigError{"NegativeObstacleRadius",
                    "--config configs/parking.json --set 'scenario.obstacles=[{\"center\":[2,2],\"radius\":-0.1}]'",
                    "scenario.obstacles[0].radius: expected a finite number > 0, got -0.1"},
        // JSON has no infinity: a non-finite value comes as a string (or an overflow, refused by the parser).
        ConfigError{"NonFiniteObstacleRadius",
                    "--config configs/parking.json --set 'scenario.obstacles=[{\"center\":[2,2],\"radius\":\"inf\"}]'",
                    "scenario.obstacles[0].radius: expected a number > 0"},
        ConfigError{
            "NonFiniteObstacleCenter",
            "--config configs/parking.json --set 'scenario.obstacles=[{\"center\":[\"nan\",2],\"radius\":0.1}]'",
            "scenario.obstacles[0].center: expected 2 numbers [x, y]"},
        ConfigError{"ObstacleUnknownKey",
                    "--config configs/parking.json --set 'scenario.obstacles=[{\"center\":[2,2],\"r\":0.1}]'",
                    "scenario.obstacles[0].r: unknown key (center, radius)"},
        ConfigError{"StartInsideObstacle",
                    "--config configs/parking.json --set "
                    "'scenario.obstacles=[{\"center\":[2,2],\"radius\":0.1},{\"center\":[0.3,0],\"radius\":0.1}]'",
                    "scenario.start: the robot (plant.radius 0.333000 m) overlaps scenario.obstacles[1] there"},
        ConfigError{"GoalInsideObstacle",
                    "--config configs/parking.json --set 'scenario.obstacles=[{\"center\":[0,1.2],\"radius\":0.2}]'",
                    "scenario.goal: the robot (plant.radius 0.333000 m) overlaps scenario.obstacles[0] there"},
        ConfigError{"DuplicateController",
                    "--config configs/parking.json --set 'controllers=[\"oracle_mpc\",\"oracle_mpc\"]'",
                    "controllers: duplicate \"oracle_mpc\""},
        ConfigError{"WeightsDoNotFit", "--config configs/parking.json --weights DIR/names.json",
                    "DIR/names.json: inputs: 'a' is not one of the controller's features "
                    "[x,y,theta,v,omega,sin_theta,cos_theta,v_b,omega_b]"}),
    [](const ::testing::TestParamInfo<ConfigError>& i) { return i.param.name; });

TEST(Run, OracleMpcReachesBothGoalsOnThePlantsOwnModel) {
  for (const std::string scenario : {"parking", "point_goal"}) {
    const std::string dir = test::temp_dir("oracle_" + scenario);
    const auto r = run("--config configs/" + scenario +
                       ".json --set 'controllers=[\"neural_mpc\",\"oracle_mpc\"]' --out " + dir + "/run");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json s = json::parse(test::slurp(dir + "/run/summary.json"));
    EXPECT_EQ(s["controllers"].size(), 2u);
    EXPECT_FALSE(std::filesystem::exists(dir + "/run/dropout_mpc"));
    const json m = json::parse(test::slurp(dir + "/run/oracle_mpc/metrics.json"));
    EXPECT_TRUE(m["reached_goal"].get<bool>()) << scenario;
    EXPECT_LT(m["time_to_goal"].get<double>(), 5.0) << scenario;
    // Its own linearization: B of the unicycle at the goal, dt (s_v cos, s_v sin; s_w).
    const double th = json::parse(test::slurp(dir + "/run/config.json"))["scenario"]["goal"][2].get<double>();
    EXPECT_NEAR(m["terminal_cost"]["B"][0][0].get<double>(), 0.1 * 0.95 * std::cos(th), 1e-12);
    EXPECT_NEAR(m["terminal_cost"]["B"][2][1].get<double>(), 0.1 * 0.9, 1e-12);
    EXPECT_EQ(test::read_text_csv(dir + "/run/oracle_mpc/members.csv").rows.size(), 0u);
    // Its one solve per step is on the plant's model, and solves.csv says so (not the network's "nn").
    const auto solves = test::read_text_csv(dir + "/run/oracle_mpc/solves.csv");
    ASSERT_FALSE(solves.rows.empty());
    for (const auto& row : solves.rows) EXPECT_EQ(row[2], "plant");
    // The first two controllers are the default ones, unchanged by the third.
    EXPECT_NE(r.output.find("oracle_mpc"), std::string::npos) << r.output;
  }
}

TEST(Run, ExistingRunDirectoryNeedsForce) {
  const std::string dir = test::temp_dir("force");
  const std::string args =
      "--config configs/parking.json --set scenario.max_time=0.3 --set ensemble.M=1 --out " + dir + "/run";
  ASSERT_EQ(run(args).exit_code, 0);
  const auto again = run(args);
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_NE(again.output.find("run directory exists and is not empty (use --force to replace it)"), std::string::npos);
  EXPECT_EQ(run(args + " --force").exit_code, 0);
}

}  // namespace
}  // namespace dmpc
