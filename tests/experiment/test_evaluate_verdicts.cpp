// evaluate's intervals, verdicts and warnings: the block bootstrap of a ratio of sums on exact
// cases; a network better than the zero model and worse than an in-sample unicycle on data of the
// unicycle itself, with no warning; and rows that should raise each warning (R^2 < 0, commands
// outside the training range, few distinct commands).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dropout_mpc/util/rng.hpp"
#include "dropout_mpc/util/stats.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

std::vector<std::vector<std::size_t>> blocks_of(std::size_t n, std::size_t size) {
  std::vector<std::vector<std::size_t>> b;
  for (std::size_t i = 0; i < n; ++i) {
    if (i % size == 0) b.emplace_back();
    b.back().push_back(i);
  }
  return b;
}

TEST(EvaluateVerdicts, TheBlockBootstrapOfARatioIsExactWhereTheRatioIsConstant) {
  Rng rng(1);
  std::vector<double> b(400), half(400), twice(400), near(400);
  for (std::size_t i = 0; i < b.size(); ++i) {
    b[i] = rng.uniform(0.1, 2.0);
    half[i] = 0.5 * b[i];
    twice[i] = 2.0 * b[i];
  }
  for (std::size_t i = 0; i < b.size(); ++i) near[i] = b[(i * 7 + 3) % b.size()];  // b permuted: the same sum, ratio 1
  const auto blocks = blocks_of(b.size(), 20);
  const RatioInterval h = block_ratio_interval(half, b, blocks, 100, 0, 9),
                      t = block_ratio_interval(twice, b, blocks, 100, 0, 9);
  EXPECT_NEAR(h.estimate, 0.5, 1e-12);
  EXPECT_NEAR(h.lo, 0.5, 1e-12);
  EXPECT_NEAR(h.hi, 0.5, 1e-12);
  EXPECT_EQ(ratio_verdict(h), "better");
  EXPECT_EQ(ratio_verdict(t), "worse");
  const RatioInterval n = block_ratio_interval(near, b, blocks, 200, 0, 9);
  EXPECT_NEAR(n.estimate, 1.0, 1e-12);
  EXPECT_LT(n.lo, 1.0);
  EXPECT_GT(n.hi, 1.0);
  EXPECT_EQ(ratio_verdict(n), "not distinguishable");
  // The same draws for the same seed and stream; others for another stream.
  EXPECT_EQ(block_ratio_interval(near, b, blocks, 200, 0, 9).lo, n.lo);
  EXPECT_NE(block_ratio_interval(near, b, blocks, 200, 0, 10).lo, n.lo);
}

/// A dataset CSV of `n` rows of the unicycle with slip (0.95, 0.9) at random poses, commands drawn
/// by `command`, targets (times `gain`) plus noise of std `noise`.
template <class Command>
void write_dataset_csv(const std::string& path, int n, double noise, Command command, double gain = 1.0,
                       std::uint64_t seed = 2) {
  Rng rng(seed);
  std::ofstream f(path);
  f.precision(17);
  f << "x,y,theta,v,omega,xdot,ydot,thetadot\n";
  for (int i = 0; i < n; ++i) {
    const double th = rng.uniform(-3.0, 3.0);
    const auto [v, w] = command(i, rng);
    f << rng.uniform(-2, 2) << "," << rng.uniform(-2, 2) << "," << th << "," << v << "," << w << ","
      << gain * 0.95 * v * std::cos(th) + noise * rng.normal() << ","
      << gain * 0.95 * v * std::sin(th) + noise * rng.normal() << "," << gain * 0.9 * w + noise * rng.normal() << "\n";
  }
}

TEST(EvaluateVerdicts, VerdictsAndWarningsOfTheShippedModel) {
  const std::string dir = test::temp_dir("evaluate_verdicts");
  const std::string weights = test::source_dir() + "/data/jackal_mlp.json";
  // Inside the training range, many commands: no warning; better than the zero model; worse than
  // the unicycle fitted in-sample to its own kinematics (the network's learned gains are 0.915 and
  // 0.862 of the command, the data's 0.95 and 0.9).
  write_dataset_csv(dir + "/in.csv", 600, 0.01,
                    [](int, Rng& r) { return std::pair<double, double>(r.uniform(-1.0, 1.0), r.uniform(-1.5, 1.5)); });
  auto r = test::run_dmpc("evaluate --weights " + weights + " --data " + dir + "/in.csv --out " + dir + "/in.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json in = json::parse(test::slurp(dir + "/in.json"));
  EXPECT_TRUE(in["warnings"].empty()) << in["warnings"];
  EXPECT_EQ(in["bootstrap"]["blocks"], 12);  // 600 rows in blocks of 50
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(in["network"]["against"]["zero"]["verdict"][c], "better") << c;
    EXPECT_EQ(in["network"]["against"]["unicycle_slip"]["verdict"][c], "worse") << c;
    const double lo = in["network"]["against"]["zero"]["lo"][c], hi = in["network"]["against"]["zero"]["hi"][c];
    const double est = in["network"]["against"]["zero"]["mse_ratio"][c];
    EXPECT_LE(lo, est);
    EXPECT_GE(hi, est);
    EXPECT_NEAR(est, in["network"]["mse"][c].get<double>() / in["zero"]["mse"][c].get<double>(), 1e-12);
  }
  EXPECT_EQ(r.output.find("warning:"), std::string::npos) << r.output;
  // Three commands, one outside the range (v = 1.5 > 1.2), a robot that moves against its
  // commands (gain -1): every warning.
  write_dataset_csv(
      dir + "/out.csv", 90, 0.05,
      [](int i, Rng&) {
        const double v[3] = {1.5, 0.2, -0.3}, w[3] = {0.0, 0.5, -0.5};
        return std::pair<double, double>(v[i % 3], w[i % 3]);
      },
      -1.0);
  r = test::run_dmpc("evaluate --weights " + weights + " --data " + dir + "/out.csv --out " + dir + "/out.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json out = json::parse(test::slurp(dir + "/out.json"));
  const std::string all = out["warnings"].dump();
  EXPECT_NE(all.find("the network's R^2 on thetadot is -"), std::string::npos) << all;
  EXPECT_NE(all.find("30 of 90 scored rows (33.3 %) have commands outside the model's training range"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("the scored rows hold 3 distinct commands (fewer than 10)"), std::string::npos) << all;
  EXPECT_NE(r.output.find("warning: the scored rows hold 3 distinct commands"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace dmpc
