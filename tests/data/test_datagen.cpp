#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"

namespace dmpc {
namespace {

nlohmann::json small_config() {
  nlohmann::json user = {{"seed", 5}, {"examples", {{"random_walk", 3000}, {"teleop", 3000}}}};
  return merge_strict(datagen_defaults(), user, "test");
}

TEST(Datagen, CoversTheWorkspaceBothDirectionsAndEveryHeading) {
  DatagenSummary s;
  const auto data = generate_data(small_config(), "test", &s);
  ASSERT_EQ(data.size(), 6000u);
  EXPECT_EQ(s.random_walk, 3000u);
  EXPECT_EQ(s.teleop, 3000u);
  int fwd = 0, back = 0, stop = 0, in_place = 0;
  int quadrant[4] = {0, 0, 0, 0};
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  for (const auto& e : data) {
    fwd += e.v > 0.1;
    back += e.v < -0.1;
    stop += std::abs(e.v) < 1e-9 && std::abs(e.omega) < 1e-9;
    in_place += std::abs(e.v) < 1e-9 && std::abs(e.omega) > 0.2;
    quadrant[static_cast<int>(std::floor((e.theta + M_PI) / (M_PI / 2))) % 4]++;
    xmin = std::min(xmin, e.x);
    xmax = std::max(xmax, e.x);
    ymin = std::min(ymin, e.y);
    ymax = std::max(ymax, e.y);
    ASSERT_GT(e.theta, -M_PI);
    ASSERT_LE(e.theta, M_PI);
    ASSERT_LT(std::abs(e.thetadot), 4.0);  // no wrap spikes
  }
  EXPECT_GT(fwd, 1000);
  EXPECT_GT(back, 1000);
  EXPECT_GT(stop, 10);
  EXPECT_GT(in_place, 10);
  for (int q : quadrant) EXPECT_GT(q, 600);
  // Defaults: x in [-1, 2], y in [-1, 3] with a 0.5 m margin.
  EXPECT_GE(xmin, -1.5 - 0.05);
  EXPECT_LE(xmax, 2.5 + 0.05);
  EXPECT_LT(xmin, -1.0);
  EXPECT_GT(xmax, 2.0);
  EXPECT_LT(ymin, -0.5);
  EXPECT_GT(ymax, 2.5);
}

TEST(Datagen, TargetsAreTheDifferenceQuotientOfTheNoisyPlant) {
  nlohmann::json cfg = small_config();
  cfg["plant"]["noise_std"] = {0.0, 0.0, 0.0};
  const auto data = generate_data(cfg, "test", nullptr);
  // Without noise: |(xdot, ydot)| = s_v |v| up to the chord effect, thetadot = s_w omega exactly.
  for (const auto& e : data) {
    ASSERT_NEAR(e.thetadot, 0.9 * e.omega, 1e-9);
    ASSERT_NEAR(std::hypot(e.xdot, e.ydot), 0.95 * std::abs(e.v), 2e-3);
  }
}

// previous_rates: every example but an episode's first knows the step before's targets, in the
// body frame at that step's heading, and its own step; the rest of each example is unchanged.
TEST(Datagen, PreviousRatesAreThePreviousExamplesTargetsInTheBodyFrame) {
  nlohmann::json cfg = small_config();
  const auto plain = generate_data(cfg, "test", nullptr);
  cfg["previous_rates"] = 1;
  cfg["plant"]["time_constant"] = {0.3, 0.3};
  const auto lagged = generate_data(cfg, "test", nullptr);
  cfg["plant"]["time_constant"] = {0.0, 0.0};
  const auto data = generate_data(cfg, "test", nullptr);
  ASSERT_EQ(data.size(), plain.size());
  std::size_t known = 0, first = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    EXPECT_EQ(data[i].xdot, plain[i].xdot);
    EXPECT_NEAR(data[i].dt, 1.0 / 53.0, 1e-12);
    if (!data[i].prev.known) {
      ++first;
      continue;
    }
    ++known;
    const Example& b = data[i - 1];
    const double c = std::cos(b.theta), s = std::sin(b.theta);
    EXPECT_NEAR(data[i].prev.forward, c * b.xdot + s * b.ydot, 1e-9);
    EXPECT_NEAR(data[i].prev.heading, b.thetadot, 1e-12);
  }
  EXPECT_GT(known, 20 * first);  // one unknown per episode
  EXPECT_GT(first, 0u);
  // With a lag the forward rate follows its own past: it is far closer to the previous rate than to
  // the command's slip-scaled value (without a lag, the reverse).
  auto mean_gap = [](const std::vector<Example>& d, bool to_prev) {
    double sum = 0.0;
    int n = 0;
    for (const auto& e : d) {
      if (!e.prev.known) continue;
      const double fwd = std::cos(e.theta) * e.xdot + std::sin(e.theta) * e.ydot;
      sum += std::abs(fwd - (to_prev ? e.prev.forward : 0.95 * e.v));
      ++n;
    }
    return sum / n;
  };
  EXPECT_LT(mean_gap(lagged, true), mean_gap(lagged, false));
  EXPECT_GT(mean_gap(data, true), mean_gap(data, false));
}

TEST(Datagen, SeededAndStrict) {
  const auto a = generate_data(small_config(), "test", nullptr);
  const auto b = generate_data(small_config(), "test", nullptr);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].xdot, b[i].xdot);
  EXPECT_THROW(merge_strict(datagen_defaults(), nlohmann::json{{"exampels", 3}}, "c.json"), InputError);
  nlohmann::json bad = small_config();
  bad["workspace"]["x"] = {2.0, 1.0};
  EXPECT_THROW(generate_data(bad, "c.json", nullptr), InputError);
}

}  // namespace
}  // namespace dmpc
