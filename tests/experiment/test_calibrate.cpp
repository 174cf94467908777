// `dropout_mpc calibrate` and uncertainty.model through the executable: what is fitted on what,
// what a run then reports, and the refusals.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

// The shipped network without its calibration (an "older" weights file).
std::string uncalibrated_weights(const std::string& dir) {
  json w = json::parse(test::slurp(test::source_dir() + "/data/jackal_mlp.json"));
  w.erase("calibration");
  test::write_text(dir + "/w0.json", w.dump(1) + "\n");
  return dir + "/w0.json";
}

// n rows of the plant's noise-free kinematics (unicycle with slip 0.95, 0.9) at random poses and
// commands: data the shipped model was not trained on.
std::string plant_dataset(const std::string& dir, int n) {
  std::ostringstream o;
  o << "x,y,theta,v,omega,xdot,ydot,thetadot\n";
  Rng rng(5);
  for (int i = 0; i < n; ++i) {
    const double x = rng.uniform(-1, 2), y = rng.uniform(-1, 2), th = rng.uniform(-M_PI, M_PI);
    const double v = rng.uniform(-1, 1), w = rng.uniform(-1.5, 1.5);
    o << format_double(x) << "," << format_double(y) << "," << format_double(th) << "," << format_double(v) << ","
      << format_double(w) << "," << format_double(0.95 * v * std::cos(th)) << ","
      << format_double(0.95 * v * std::sin(th)) << "," << format_double(0.9 * w) << "\n";
  }
  const std::string path = dir + "/plant" + std::to_string(n) + ".csv";
  test::write_text(path, o.str());
  return path;
}

json weights_json(const std::string& path) { return json::parse(test::slurp(path)); }

std::string run_model(const std::string& run_dir) {
  return json::parse(test::slurp(run_dir + "/dropout_mpc/metrics.json"))["uncertainty"]["model"].get<std::string>();
}

TEST(Calibrate, ResidualOnHeldOutRowsThenScaleOnRunsAndRunsReportTheBestSupportedModel) {
  const std::string dir = test::temp_dir("calibrate");
  const std::string w0 = uncalibrated_weights(dir), data = plant_dataset(dir, 600);
  const std::string short_run = " --set scenario.max_time=2.0 --set ensemble.M=4 --set ensemble.threads=1";

  // An older file: runs report the epistemic spread.
  auto r =
      test::run_dmpc("run --config configs/calibration.json --weights " + w0 + " --out " + dir + "/r0" + short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(run_model(dir + "/r0"), "epistemic");

  // Residual only: every row is held out (not the model's training data).
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + w0 + " --data " + data + " --out " +
                     dir + "/w1.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("600 held-out rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("every row"), std::string::npos) << r.output;
  const json w1 = weights_json(dir + "/w1.json");
  ASSERT_TRUE(w1.contains("calibration"));
  EXPECT_FALSE(w1["calibration"].contains("scale"));
  EXPECT_EQ(w1["calibration"]["residual_fit"]["rows"], 600);
  EXPECT_EQ(w1["calibration"]["residual_fit"]["members"], 10);
  // The network is untouched: only the optional field was added.
  json stripped = w1;
  stripped.erase("calibration");
  EXPECT_EQ(stripped, weights_json(w0));
  // The shipped body-frame model nearly matches the plant's speed (gain 0.915 against 0.95): its
  // along-track residual barely grows with v^2; the raw-heading model it replaced realizes 0.70
  // of the speed, and its residual grows with v^2 (a bias that the residual absorbs).
  EXPECT_LT(w1["calibration"]["residual"]["b_v2"][0].get<double>(), 0.01);
  {
    json raw = json::parse(test::slurp(test::source_dir() + "/data/zoo/raw_theta.json"));
    raw.erase("calibration");
    test::write_text(dir + "/raw0.json", raw.dump(1) + "\n");
    const auto rr = test::run_dmpc("calibrate --config configs/calibration.json --weights " + dir +
                                   "/raw0.json --data " + data + " --out " + dir + "/raw1.json");
    ASSERT_EQ(rr.exit_code, 0) << rr.output;
    EXPECT_GT(weights_json(dir + "/raw1.json")["calibration"]["residual"]["b_v2"][0].get<double>(), 0.01);
  }

  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir + "/w1.json --out " + dir + "/r1" +
                     short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(run_model(dir + "/r1"), "predictive");
  EXPECT_EQ(test::slurp(dir + "/r0/dropout_mpc/trajectory.csv"), test::slurp(dir + "/r1/dropout_mpc/trajectory.csv"))
      << "the reported std must not change the closed loop";

  // Scale on two calibration runs (seeds 100, 101).
  for (int seed : {100, 101}) {
    r = test::run_dmpc("run --config configs/calibration.json --weights " + dir + "/w1.json --seed " +
                       std::to_string(seed) + " --out " + dir + "/c" + std::to_string(seed) + short_run);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + dir + "/w1.json --runs " + dir +
                     "/c100 " + dir + "/c101 --min-rows 10 --out " + dir + "/w2.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json w2 = weights_json(dir + "/w2.json");
  ASSERT_TRUE(w2["calibration"].contains("scale"));
  EXPECT_EQ(w2["calibration"]["residual"], w1["calibration"]["residual"]);  // kept
  EXPECT_EQ(w2["calibration"]["scale_period"], 0.1);
  EXPECT_EQ(w2["calibration"]["scale_fit"]["seeds"], json({100, 101}));
  // Every calibration step's error e_j and predictive std s_pred_j, recomputed from the runs' files.
  const json& res = w1["calibration"]["residual"];
  std::vector<std::array<double, 3>> err, s_pred;
  for (const char* run : {"/c100", "/c101"}) {
    const std::string d = dir + run + "/dropout_mpc";
    const auto unc = test::read_text_csv(d + "/uncertainty.csv"), cal = test::read_text_csv(d + "/calibration.csv");
    const auto traj = test::read_text_csv(d + "/trajectory.csv"), inp = test::read_text_csv(d + "/inputs.csv");
    for (std::size_t s = 0; s < cal.rows.size(); ++s) {
      const double th = std::stod(traj.rows[s][4]), v = std::stod(inp.rows[s][2]), w = std::stod(inp.rows[s][3]);
      double q[3];
      for (int j = 0; j < 3; ++j)
        q[j] =
            res["a"][j].get<double>() + res["b_v2"][j].get<double>() * v * v + res["c_omega2"][j].get<double>() * w * w;
      const double c = std::cos(th), sn = std::sin(th);
      const double rv[3] = {c * c * q[0] + sn * sn * q[1], sn * sn * q[0] + c * c * q[1], q[2]};
      err.emplace_back();
      s_pred.emplace_back();
      for (int j = 0; j < 3; ++j) {
        const double epi = std::stod(unc.rows[s][8 + j]);
        err.back()[j] = std::stod(cal.rows[s][2 + j]);
        s_pred.back()[j] = std::sqrt(epi * epi + 0.01 * rv[j]);
      }
    }
  }
  // scale_j = sqrt(mean e^2 / s_pred^2).
  for (int j = 0; j < 3; ++j) {
    double sum = 0.0;
    for (std::size_t i = 0; i < err.size(); ++i) sum += err[i][j] * err[i][j] / (s_pred[i][j] * s_pred[i][j]);
    EXPECT_NEAR(w2["calibration"]["scale"][j].get<double>(), std::sqrt(sum / err.size()), 1e-12) << j;
  }
  // The conformal multiples: at each default level and component, q is the ceil((n+1) a)-th
  // smallest |e| / (scale s_pred) of the same steps.
  {
    std::vector<std::vector<double>> score(3);
    for (std::size_t i = 0; i < err.size(); ++i)
      for (int j = 0; j < 3; ++j)
        score[j].push_back(std::abs(err[i][j]) / (w2["calibration"]["scale"][j].get<double>() * s_pred[i][j]));
    const json& iv = w2["calibration"]["intervals"];
    ASSERT_EQ(iv["levels"], json({0.68, 0.95}));
    for (int l = 0; l < 2; ++l)
      for (int j = 0; j < 3; ++j) {
        std::vector<double> sc = score[j];
        std::sort(sc.begin(), sc.end());
        const double a = iv["levels"][l].get<double>();
        const auto k = static_cast<std::size_t>(std::ceil((sc.size() + 1) * a - 1e-12));
        ASSERT_LE(k, sc.size());
        EXPECT_NEAR(iv["q"][l][j].get<double>(), sc[k - 1], 1e-9 * sc[k - 1]) << l << " " << j;
      }
  }

  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir + "/w2.json --out " + dir + "/r2" +
                     short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(run_model(dir + "/r2"), "calibrated");
  {
    // A calibrated run writes the intervals: mean -+ q std per level and component.
    const auto unc = test::read_text_csv(dir + "/r2/dropout_mpc/uncertainty.csv");
    const json& iv = w2["calibration"]["intervals"];
    ASSERT_GE(unc.rows.size(), 3u);
    const char* comp[3] = {"x", "y", "theta"};
    for (const auto& row : unc.rows)
      for (int l = 0; l < 2; ++l)
        for (int j = 0; j < 3; ++j) {
          const std::string tag = l == 0 ? "68" : "95";
          const double mean = std::stod(row[unc.col(std::string("mean_") + comp[j])]);
          const double sd = std::stod(row[unc.col(std::string("std_") + comp[j])]);
          const double q = iv["q"][l][j].get<double>();
          EXPECT_DOUBLE_EQ(std::stod(row[unc.col("lo_" + tag + "_" + comp[j])]), mean - q * sd);
          EXPECT_DOUBLE_EQ(std::stod(row[unc.col("hi_" + tag + "_" + comp[j])]), mean + q * sd);
        }
    const json m2 = json::parse(test::slurp(dir + "/r2/dropout_mpc/metrics.json"))["calibration"];
    EXPECT_EQ(m2["interval_levels"], json({0.68, 0.95}));
    EXPECT_EQ(m2["interval_coverage"].size(), 2u);
    // A predictive run has no intervals.
    EXPECT_EQ(test::read_text_csv(dir + "/r1/dropout_mpc/uncertainty.csv").header.size(), 11u);
  }
  // Seed 0 and goal (1, 0, 0) were not among the calibration runs' seeds; seed 100 was, with that goal.
  EXPECT_EQ(json::parse(test::slurp(dir + "/r2/dropout_mpc/metrics.json"))["calibration"]["scale_in_sample"], false);
  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir + "/w2.json --seed 100 --out " + dir +
                     "/r3" + short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(json::parse(test::slurp(dir + "/r3/dropout_mpc/metrics.json"))["calibration"]["scale_in_sample"], true);
  // Another control period: the scale does not apply, the default falls back to predictive ...
  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir +
                     "/w2.json --set control.period=0.2 --out " + dir + "/r4" + short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(run_model(dir + "/r4"), "predictive");
  // ... and asking for calibrated is refused.
  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir +
                     "/w2.json --set control.period=0.2 "
                     "--set uncertainty.model=calibrated --out " +
                     dir + "/r5" + short_run);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("uncertainty.model = \"calibrated\" was fitted at control.period = 0.1"), std::string::npos)
      << r.output;
  // Any model may be asked for explicitly.
  r = test::run_dmpc("run --config configs/calibration.json --weights " + dir +
                     "/w2.json --set uncertainty.model=epistemic "
                     "--out " +
                     dir + "/r6" + short_run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(run_model(dir + "/r6"), "epistemic");
  EXPECT_EQ(test::slurp(dir + "/r0/dropout_mpc/uncertainty.csv"), test::slurp(dir + "/r6/dropout_mpc/uncertainty.csv"));
}

// The residual's fit is reported on rows that fitted nothing (cross-fitted by blocks) beside the
// in-sample one. The case: few distinct commands. Three commands, each held for one
// 50-row block, with noise 0.3, 0.02 and 0.3: in-sample the residual (a + b v^2 + c omega^2)
// fits each command's level; fitted without a command's block, it cannot know that command's
// level, and the cross-fitted NLL is far worse.
TEST(Calibrate, TheResidualsFitIsCrossFittedOnRowsThatFittedNothing) {
  const std::string dir = test::temp_dir("calibrate_crossfit");
  const std::string w0 = uncalibrated_weights(dir);
  std::ostringstream o;
  o << "x,y,theta,v,omega,xdot,ydot,thetadot\n";
  Rng rng(8);
  const double cv[3] = {0.2, 0.6, 1.0}, cw[3] = {0.3, -0.5, 1.2}, noise[3] = {0.3, 0.02, 0.3};
  for (int i = 0; i < 150; ++i) {
    const int g = i / 50;
    const double th = rng.uniform(-M_PI, M_PI), v = cv[g], w = cw[g], n = noise[g];
    o << format_double(rng.uniform(-1, 2)) << "," << format_double(rng.uniform(-1, 2)) << "," << format_double(th)
      << "," << format_double(v) << "," << format_double(w) << ","
      << format_double(0.95 * v * std::cos(th) + n * rng.normal()) << ","
      << format_double(0.95 * v * std::sin(th) + n * rng.normal()) << "," << format_double(0.9 * w + n * rng.normal())
      << "\n";
  }
  test::write_text(dir + "/d.csv", o.str());
  const auto r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + w0 + " --data " + dir +
                                "/d.csv --min-rows 100 --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // "NLL (a, b, c)" after each label: the heading rate's.
  auto heading_nll = [&](const std::string& label) {
    const auto at = r.output.find(label);
    EXPECT_NE(at, std::string::npos) << r.output;
    const auto p = r.output.find("NLL (", at), q = r.output.rfind(", ", r.output.find(')', p));
    return std::stod(r.output.substr(q + 2));
  };
  const double crossed = heading_nll("predictive, cross-fitted (5 folds of 50-row blocks"),
               in_sample = heading_nll("predictive with the written residual (in-sample");
  EXPECT_GT(crossed, in_sample + 0.5) << r.output;
}

TEST(Calibrate, TheModelsOwnTrainingDataContributesOnlyItsTestSplit) {
  const std::string dir = test::temp_dir("calibrate_split");
  const std::string data = plant_dataset(dir, 400);
  auto r = test::run_dmpc("train --data " + data + " --config configs/train.json --epochs 2 --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const long long n_test = weights_json(dir + "/w.json")["training"]["n_test"].get<long long>();
  EXPECT_EQ(n_test, 80);
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + dir + "/w.json --data " + data +
                     " --min-rows 50 --out " + dir + "/wc.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("80 held-out rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the trainer's test split"), std::string::npos) << r.output;
  // The default minimum is 200 held-out rows: 80 are refused.
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + dir + "/w.json --data " + data +
                     " --out " + dir + "/wc2.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("80 held-out rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("needs at least 200"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/wc2.json"));
}

// A model trained on a subsample never saw the rows the subsample left out: they are held out too.
TEST(Calibrate, ASubsampledModelsHeldOutRowsAreEveryRowItDidNotTrainOn) {
  const std::string dir = test::temp_dir("calibrate_subsample");
  const std::string data = plant_dataset(dir, 400);
  json cfg = json::parse(test::slurp(test::source_dir() + "/configs/train.json"));
  cfg["subsample"] = 0.25;
  test::write_text(dir + "/train.json", cfg.dump());
  auto r =
      test::run_dmpc("train --data " + data + " --config " + dir + "/train.json --epochs 2 --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json tr = weights_json(dir + "/w.json")["training"];
  const long long n_test = tr["n_test"].get<long long>(), n_train = tr["n_train"].get<long long>();
  EXPECT_EQ(n_test + n_train, 100);  // a quarter of the 400 rows
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + dir + "/w.json --data " + data +
                     " --out " + dir + "/wc.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(weights_json(dir + "/wc.json")["calibration"]["residual_fit"]["rows"].get<long long>(), 400 - n_train);
  EXPECT_NE(r.output.find(std::to_string(400 - n_train) + " held-out rows"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("and the 300 rows its subsample (0.25) left out"), std::string::npos) << r.output;
}

// data/README.md's commands reproduce the shipped model's calibration field: the training data
// regenerated, the calibration runs of configs/calibration_runs.json, then calibrate.
TEST(ShippedModel, ItsCalibrationIsReproducedByTheDocumentedCommands) {
  const std::string dir = test::temp_dir("shipped_calibration");
  auto r = test::run_dmpc("generate-data --config configs/datagen.json --out " + dir + "/jackal_sim.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("sweep --config configs/calibration_runs.json --out " + dir + "/runs --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc("calibrate --config configs/calibration.json --weights " + uncalibrated_weights(dir) + " --data " +
                     dir + "/jackal_sim.csv --runs " + dir + "/runs/calibration/*/ --out " + dir + "/w.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json got = weights_json(dir + "/w.json")["calibration"];
  const json shipped = weights_json(test::source_dir() + "/data/jackal_mlp.json")["calibration"];
  EXPECT_EQ(got["network_sha256"], shipped["network_sha256"]);
  EXPECT_EQ(got["residual_fit"]["rows"], 8726);
  EXPECT_EQ(got["scale_fit"]["runs"], 50);
  EXPECT_EQ(got["scale_fit"]["steps"], shipped["scale_fit"]["steps"]);
  auto near = [](const json& a, const json& b, const std::string& what) {
    ASSERT_EQ(a.size(), b.size()) << what;
    for (std::size_t i = 0; i < a.size(); ++i)
      EXPECT_NEAR(a[i].get<double>(), b[i].get<double>(), 1e-9 * std::abs(b[i].get<double>()) + 1e-15) << what << i;
  };
  for (const char* k : {"a", "b_v2", "c_omega2"}) near(got["residual"][k], shipped["residual"][k], k);
  near(got["scale"], shipped["scale"], "scale");
  ASSERT_TRUE(shipped.contains("intervals"));
  EXPECT_EQ(got["intervals"]["levels"], shipped["intervals"]["levels"]);
  for (std::size_t l = 0; l < shipped["intervals"]["q"].size(); ++l)
    near(got["intervals"]["q"][l], shipped["intervals"]["q"][l], "intervals.q");
}

struct Bad {
  const char* name;
  std::string args;      // DIR, W0 (uncalibrated), W1 (calibrated) and DATA are substituted
  const char* expected;  // substring of the one-line error
};

TEST(Calibrate, BadInputGetsOneLineAndExit2) {
  const std::string dir = test::temp_dir("calibrate_bad");
  const std::string w0 = uncalibrated_weights(dir), data = plant_dataset(dir, 300);
  ASSERT_EQ(test::run_dmpc("calibrate --config configs/calibration.json --weights " + w0 + " --data " + data +
                           " --out " + dir + "/w1.json")
                .exit_code,
            0);
  // A run with another network (one bias changed) than W1's.
  json other = weights_json(w0);
  other["layers"][1]["bias"][0] = other["layers"][1]["bias"][0].get<double>() + 1e-3;
  test::write_text(dir + "/other.json", other.dump(1));
  ASSERT_EQ(test::run_dmpc("run --config configs/calibration.json --weights " + dir + "/other.json --out " + dir +
                           "/other_run --set scenario.max_time=1.0 --set ensemble.M=3")
                .exit_code,
            0);
  // A calibration copied onto another network.
  json wrong = other;
  wrong["calibration"] = weights_json(dir + "/w1.json")["calibration"];
  test::write_text(dir + "/wrong.json", wrong.dump(1));
  const std::vector<Bad> cases = {
      {"NothingToFit", "calibrate --config configs/calibration.json --weights W0 --out DIR/o.json", "give --data"},
      {"TooFewRows",
       "calibrate --config configs/calibration.json --weights W0 --data DATA --min-rows 301 --out DIR/o.json",
       "300 held-out rows"},
      {"ScaleWithoutResidual",
       "calibrate --config configs/calibration.json --weights W0 --runs DIR/other_run --out DIR/o.json",
       "has no residual"},
      {"RunOfAnotherNetwork",
       "calibrate --config configs/calibration.json --weights W1 --runs DIR/other_run --min-rows 1 --out DIR/o.json",
       "model.network_sha256: the run used another network"},
      {"NotARunDirectory", "calibrate --config configs/calibration.json --weights W1 --runs DIR --out DIR/o.json",
       "not a complete run directory"},
      {"MissingDataFile",
       "calibrate --config configs/calibration.json --weights W0 --data DIR/none.csv --out DIR/o.json", "none.csv"},
      {"BadLevels",
       "calibrate --config configs/calibration.json --weights W0 --data DATA --levels 0.5 1.5 --out DIR/o.json",
       "--levels: expected increasing levels in (0, 1), got 1.5"},
      {"OneMember",
       "calibrate --config configs/calibration.json --weights W0 --data DATA --set ensemble.M=1 --out DIR/o.json",
       "ensemble.M: calibrate needs at least 2 members"},
      {"PredictiveWithoutCalibration",
       "run --config configs/calibration.json --weights W0 --set uncertainty.model=predictive --out DIR/o",
       "uncertainty.model = \"predictive\" needs a calibration"},
      {"UnknownModel", "run --config configs/calibration.json --set uncertainty.model=aleatoric --out DIR/o",
       "uncertainty.model: expected one of"},
      {"CalibrationOfAnotherNetwork", "run --config configs/calibration.json --weights DIR/wrong.json --out DIR/o",
       "calibration.network_sha256: fitted for another network"},
  };
  for (const Bad& c : cases) {
    std::string a = c.args;
    for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
             {"DIR", dir}, {"W0", w0}, {"W1", dir + "/w1.json"}, {"DATA", data}}) {
      for (std::size_t p = a.find(key); p != std::string::npos; p = a.find(key, p + value.size()))
        a.replace(p, key.size(), value);
    }
    const auto r = test::run_dmpc(a);
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.expected), std::string::npos) << c.name << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << c.name << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir + "/o.json")) << c.name;
    EXPECT_FALSE(std::filesystem::exists(dir + "/o")) << c.name;
  }
}

}  // namespace
}  // namespace dmpc
