// fit-plant's identification (data/plant_identification.hpp) on simulated logs whose true plant is
// known: the segment-bootstrap intervals cover a lagged, delayed plant's parameters and call them
// identified; a replay with the true plant reproduces the log; the lag plant replays a lagged log
// better than the slip plant and a kinematic log not; a 54 s log gets a refusal that names what
// is missing, never a lag its interval does not support, and 54 s of a clean simulated lag is
// identified within its intervals.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dropout_mpc/data/plant_identification.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

/// `segments` segments of `seconds` s at 10 Hz, 5 s apart (gaps), of piecewise-constant commands
/// held 1-4 s, through the plant p (its own seeded noise).
std::vector<PoseSample> simulated_log(const PlantParams& p, int segments, double seconds, std::uint64_t seed = 3) {
  Rng rng(seed);
  std::vector<PoseSample> log;
  double t0 = 0.0;
  for (int s = 0; s < segments; ++s) {
    Plant plant(p, Vec3(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3)));
    Vec2 u = Vec2::Zero();
    int hold = 0;
    const int n = static_cast<int>(std::lround(seconds / 0.1));
    for (int k = 0; k < n; ++k) {
      if (hold-- <= 0) {
        u = Vec2(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        hold = 10 + static_cast<int>(rng.below(31));
      }
      const Vec3& x = plant.state();
      log.push_back({t0 + 0.1 * k, x[0], x[1], x[2], u[0], u[1]});
      plant.advance(u, static_cast<std::uint64_t>(100000 * s + 10 * k), 10);
    }
    t0 += 0.1 * n + 5.0;
  }
  return log;
}

LogRows rows_of(const std::vector<PoseSample>& log) {
  DatasetSettings set;
  set.max_speed = 5.0;
  set.max_turn = 5.0;
  DatasetReport rep;
  LogRows r;
  r.data = build_dataset(log, set, "simulated", rep);
  r.segment = rep.example_segment;
  r.step = rep.example_step;
  r.settled = rep.example_settled;
  return r;
}

PlantParams plant_of(double tau_v, double tau_w, double delay, double noise) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.slip_v = 0.9;
  p.slip_omega = 0.8;
  p.time_constant = Vec2(tau_v, tau_w);
  p.delay = delay;
  p.noise_std = Vec3(noise, noise, noise);
  return p;
}

void write_log(const std::vector<PoseSample>& log, const std::string& path) {
  std::ofstream f(path);
  f.precision(17);
  f << "t,x,y,theta,v,omega\n";
  for (const auto& s : log)
    f << s.t << "," << s.x << "," << s.y << "," << s.theta << "," << s.v << "," << s.omega << "\n";
}

TEST(PlantIdentification, TheWidthRuleIsTheDocumentedOne) {
  EXPECT_TRUE(identified_by_width(1.0, 0.6, 1.6, 0.1));      // width 1.0 = the estimate
  EXPECT_FALSE(identified_by_width(1.0, 0.5, 1.6, 0.1));     // 1.1 > 1.0
  EXPECT_TRUE(identified_by_width(0.02, 0.0, 0.1, 0.1));     // below the resolution: no lag at this step
  EXPECT_FALSE(identified_by_width(11.9, 0.27, 19.6, 0.1));  // the issue's one-session lag
}

TEST(PlantIdentification, IntervalsCoverALaggedDelayedPlantAndItsLagReplaysBetter) {
  const LogRows rows = rows_of(simulated_log(plant_of(0.3, 0.5, 0.2, 0.05), 20, 30.0));
  ASSERT_EQ(segment_count(rows), 20u);
  const PlantEstimate est = estimate_plant(rows, PlantFitSettings{});
  ASSERT_TRUE(est.lag.ok);
  EXPECT_EQ(est.lag.delay_steps, 2);
  EXPECT_TRUE(est.lag.heldout);
  const PlantIntervals iv = bootstrap_plant(rows, est, PlantFitSettings{}, 40, 0);
  const double truth_tau[2] = {0.3, 0.5}, truth_gain[2] = {0.9, 0.8};
  for (int c = 0; c < 2; ++c) {
    EXPECT_LE(iv.time_constant[c].lo, truth_tau[c]) << c;
    EXPECT_GE(iv.time_constant[c].hi, truth_tau[c]) << c;
    EXPECT_TRUE(iv.time_constant[c].identified) << c;
    EXPECT_LE(iv.gain[c].lo, truth_gain[c]) << c;
    EXPECT_GE(iv.gain[c].hi, truth_gain[c]) << c;
    EXPECT_TRUE(iv.gain[c].identified) << c;
  }
  EXPECT_LE(iv.delay.lo, 0.2 + 1e-9);
  EXPECT_GE(iv.delay.hi, 0.2 - 1e-9);
  EXPECT_TRUE(iv.delay.identified);
  EXPECT_EQ(iv.lag_failed, 0);
  // The settled rows' slip is short of the gains where the lag has not settled in 1 s; the
  // interval is stated, whatever it covers.
  EXPECT_TRUE(iv.slip_v.identified);
  EXPECT_LE(iv.slip_v.lo, iv.slip_v.estimate);
  EXPECT_GE(iv.slip_v.hi, iv.slip_v.estimate);
  // Replayed on held-out segments, the lag plant's 3 s heading error is well below the slip plant's.
  const std::vector<ReplayScore> r = cross_validated_replay(rows, PlantFitSettings{}, 5, 40, 0);
  ASSERT_EQ(r.size(), 3u);  // slip, bias, lag
  ASSERT_EQ(r[2].name, "lag");
  EXPECT_GT(r[0].windows[1], 80u);
  EXPECT_EQ(r[0].windows[1], r[2].windows[1]);
  EXPECT_LT(r[2].heading_ratio.hi, 0.7);
  EXPECT_LT(r[2].pos_rms[1], r[0].pos_rms[1]);
}

TEST(PlantIdentification, AReplayWithTheTruePlantReproducesTheLog) {
  // The kinematic plant without noise: the replay integrates as the log was made, to round-off.
  PlantParams k = plant_of(0.0, 0.0, 0.0, 0.0);
  const LogRows rows = rows_of(simulated_log(k, 3, 20.0));
  k.u_limit = Vec2::Constant(INFINITY);
  const std::vector<ReplayWindow> w = replay_windows(rows, k, 6);
  ASSERT_GT(w.size(), 40u);
  for (const auto& x : w)
    for (int c = 0; c < 2; ++c)
      if (!std::isnan(x.pos[c])) {
        EXPECT_LT(x.pos[c], 1e-9);
        EXPECT_LT(x.heading[c], 1e-9);
      }
  // A lagged, delayed plant: primed with the measured rates (a step's average, not the lag's state)
  // the true plant replays within a few cm, an order of magnitude better than without its lag.
  PlantParams l = plant_of(0.3, 0.5, 0.2, 0.0);
  const LogRows lagged = rows_of(simulated_log(l, 3, 20.0));
  l.u_limit = Vec2::Constant(INFINITY);
  PlantParams no_lag = l;
  no_lag.time_constant = Vec2::Zero();
  no_lag.delay = 0.0;
  double e_true = 0.0, e_slip = 0.0;
  const std::vector<ReplayWindow> wt = replay_windows(lagged, l, 6), ws = replay_windows(lagged, no_lag, 6);
  ASSERT_EQ(wt.size(), ws.size());
  for (std::size_t i = 0; i < wt.size(); ++i)
    if (!std::isnan(wt[i].pos[1])) {
      e_true = std::max(e_true, wt[i].pos[1]);
      e_slip = std::max(e_slip, ws[i].pos[1]);
    }
  EXPECT_LT(e_true, 0.05);
  EXPECT_LT(e_true, 0.1 * e_slip);
  // A delay line of the wrong length is refused.
  Plant p(l, Vec3::Zero());
  EXPECT_NE(test::error_of([&] { p.prime(Vec2::Zero(), {}); }).find("0 delayed commands for a delay line of 20"),
            std::string::npos);
}

TEST(PlantIdentification, FitPlantWritesTheLagOnlyWhereTheDataSupportIt) {
  const std::string dir = test::temp_dir("plant_ident");
  // The lagged, delayed plant: best writes the lag (slip = its gains), within its intervals.
  write_log(simulated_log(plant_of(0.3, 0.5, 0.2, 0.05), 20, 40.0), dir + "/lagged.csv");
  auto r = test::run_dmpc("fit-plant --log " + dir + "/lagged.csv --max-speed 5 --max-turn 5 --bootstrap 20 --out " +
                          dir + "/l.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote " + dir + "/l.json: the lag plant"), std::string::npos) << r.output;
  const auto l = nlohmann::json::parse(test::slurp(dir + "/l.json"))["plant"];
  EXPECT_NEAR(l["time_constant"][0].get<double>(), 0.3, 0.05);
  EXPECT_NEAR(l["time_constant"][1].get<double>(), 0.5, 0.05);
  EXPECT_NEAR(l["delay"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(l["slip_omega"].get<double>(), 0.8, 0.03);
  // The negative control: a kinematic plant gets the slip plant, and says why.
  write_log(simulated_log(plant_of(0.0, 0.0, 0.0, 0.05), 20, 40.0), dir + "/kin.csv");
  r = test::run_dmpc("fit-plant --log " + dir + "/kin.csv --max-speed 5 --max-turn 5 --bootstrap 20 --out " + dir +
                     "/k.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("the slip plant, because the bias is not"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("; the lag fit finds no lag and no delay"), std::string::npos) << r.output;
  EXPECT_FALSE(nlohmann::json::parse(test::slurp(dir + "/k.json"))["plant"].contains("time_constant"));
  // 54 s of driving of a simulated lagged robot (one segment, 19 command changes, noise 0.4): the
  // lag is identified, and its intervals cover the truth (the report's JSON).
  write_log(simulated_log(plant_of(0.3, 0.5, 0.2, 0.4), 1, 54.0, 7), dir + "/sim54.csv");
  r = test::run_dmpc("fit-plant --log " + dir + "/sim54.csv --max-speed 5 --max-turn 5 --bootstrap 40 --report " + dir +
                     "/sim54.json --out " + dir + "/sim54.plant.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rep = nlohmann::json::parse(test::slurp(dir + "/sim54.json"));
  EXPECT_EQ(rep["format"], "dropout-mpc-fit-plant/1");
  EXPECT_TRUE(rep["lag"]["identified"].get<bool>()) << r.output;
  const double truth[2] = {0.3, 0.5};
  for (int c = 0; c < 2; ++c) {
    EXPECT_LE(rep["lag"]["time_constant"][c]["lo"].get<double>(), truth[c]) << c;
    EXPECT_GE(rep["lag"]["time_constant"][c]["hi"].get<double>(), truth[c]) << c;
  }
  EXPECT_EQ(rep["written"]["form"], "lag");
  // The real Warthog's first 54 s of driving in its last session (rows 2823-3370 of the shipped
  // log, 25 segments, irregular steps): the lag is not identified. --lag refuses and writes
  // nothing; best writes the slip plant and says why.
  {
    std::ifstream in(test::source_dir() + "/data/robot_logs/warthog_grass.csv");
    std::ofstream o(dir + "/short.csv");
    std::string line;
    for (int n = 1; std::getline(in, line) && n <= 3370; ++n)
      if (n == 1 || n >= 2823) o << line << "\n";
  }
  r = test::run_dmpc("fit-plant --log " + dir + "/short.csv --lag --out " + dir + "/s.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("the lag is not identified: time constant (v)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("draws fit no lag (more than 5 %)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("wrote nothing"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/s.json"));
  r = test::run_dmpc("fit-plant --log " + dir + "/short.csv --out " + dir + "/s.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("the slip plant, because the bias is not"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("; the lag is not identified"), std::string::npos) << r.output;
  // Ten seconds of it: too few blocks for any interval; the slip is refused, naming the number needed.
  {
    std::ifstream in(dir + "/short.csv");
    std::ofstream o(dir + "/tiny.csv");
    std::string line;
    for (int n = 1; std::getline(in, line) && n <= 101; ++n) o << line << "\n";
  }
  r = test::run_dmpc("fit-plant --log " + dir + "/tiny.csv --out " + dir + "/t.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir + "/t.json"));
  EXPECT_TRUE(r.output.find("the bootstrap needs at least 10 blocks") != std::string::npos ||
              r.output.find("fit-plant needs at least") != std::string::npos)
      << r.output;
  // A robot that turns one way more easily (omega_bias -0.1 rad/s, slip_omega 0.5): best writes
  // the bias plant, its bias inside its interval; the oracle on it, which knows the bias, parks.
  PlantParams biased = plant_of(0.0, 0.0, 0.0, 0.05);
  biased.slip_omega = 0.5;
  biased.omega_bias = -0.1;
  write_log(simulated_log(biased, 20, 30.0), dir + "/biased.csv");
  r = test::run_dmpc("fit-plant --log " + dir + "/biased.csv --max-speed 5 --max-turn 5 --bootstrap 20 --report " +
                     dir + "/b.json --out " + dir + "/b.plant.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("the bias plant (plant.omega_bias, with its own slip_omega), because it replays better"),
            std::string::npos)
      << r.output;
  const auto b = nlohmann::json::parse(test::slurp(dir + "/b.json"))["bias"];
  EXPECT_LE(b["omega_bias"]["lo"].get<double>(), -0.1);
  EXPECT_GE(b["omega_bias"]["hi"].get<double>(), -0.1);
  EXPECT_NEAR(b["slip_omega"]["estimate"].get<double>(), 0.5, 0.02);
  const auto bp = nlohmann::json::parse(test::slurp(dir + "/b.plant.json"))["plant"];
  EXPECT_NEAR(bp["omega_bias"].get<double>(), -0.1, 0.01);
  r = test::run_dmpc("run --config configs/parking.json --set 'controllers=[\"oracle_mpc\"]' --plant " + dir +
                     "/b.plant.json --set plant.noise_std=[0,0,0] --out " + dir + "/b_run");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(
      nlohmann::json::parse(test::slurp(dir + "/b_run/summary.json"))["controllers"]["oracle_mpc"]["reached_goal"]
          .get<bool>());
  // A bad --form names the flag.
  r = test::run_dmpc("fit-plant --log " + dir + "/short.csv --form fast --out " + dir + "/s.json");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--form"), std::string::npos) << r.output;
}

// Issue 50, "one estimator of the lag": evaluate's lag line and fit-plant's lag are two models,
// each named for what it is. On a robot that is exactly a first-order lag (0.3 s, 0.5 s; no delay,
// then 0.3 s of delay), fit-plant's intervals cover the truth. The line (the previous measured
// rate and the command, one step, the form a velocity-state network sees) is the best one-step
// predictor of that form, not the lag: with no term for the command of the step before, which the
// exact relation of step averages has (fit_first_order_lag), and none for the delay, its time
// constants lie above the truth, beyond their intervals (measured 0.36, 0.57 s with no delay). So
// "the two agree within their intervals" cannot hold even where the lag is exactly first order;
// results/plant_identification/report.md measures them on the shipped logs.
TEST(PlantIdentification, FitPlantsLagCoversAFirstOrderLagWhereEvaluatesOneStepLineIsAnotherModel) {
  const std::string dir = test::temp_dir("lag_agree");
  test::write_text(dir + "/t.json", R"({"inputs": ["v", "omega"], "frame": "body", "hidden": [8], "epochs": 2})");
  const double truth[2] = {0.3, 0.5};
  for (const double delay : {0.0, 0.3}) {
    const std::string base = dir + "/delay" + std::to_string(static_cast<int>(10 * delay)), log = base + ".csv";
    write_log(simulated_log(plant_of(truth[0], truth[1], delay, 0.05), 20, 40.0), log);
    auto r = test::run_dmpc("fit-plant --log " + log + " --max-speed 5 --max-turn 5 --bootstrap 40 --report " + base +
                            ".fp.json --out " + base + ".plant.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = test::run_dmpc("dataset --log " + log + " --max-speed 5 --max-turn 5 --previous-rates --out " + base +
                       ".d.csv");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = test::run_dmpc("train --data " + base + ".d.csv --config " + dir + "/t.json --out " + base + ".w.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = test::run_dmpc("evaluate --weights " + base + ".w.json --data " + base + ".d.csv --out " + base + ".ev.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("(one step, no delay: not fit-plant's delayed lag)"), std::string::npos) << r.output;
    const auto fp = nlohmann::json::parse(test::slurp(base + ".fp.json"))["lag"];
    const auto line = nlohmann::json::parse(test::slurp(base + ".ev.json"))["lag_line"]["time_constant"];
    EXPECT_TRUE(fp["identified"].get<bool>()) << delay;
    EXPECT_NEAR(fp["delay"]["estimate"].get<double>(), delay, 1e-3);
    for (int c = 0; c < 2; ++c) {
      EXPECT_LE(fp["time_constant"][c]["lo"].get<double>(), truth[c]) << delay << " " << c;
      EXPECT_GE(fp["time_constant"][c]["hi"].get<double>(), truth[c]) << delay << " " << c;
      EXPECT_GT(line["lo"][c].get<double>(), truth[c]) << delay << " " << c << " " << line;
    }
  }
}

}  // namespace
}  // namespace dmpc
