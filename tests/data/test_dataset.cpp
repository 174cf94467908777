#include <gtest/gtest.h>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

// A log of a circle driven at constant (v, omega) with jittered timestamps; the heading is
// logged wrapped, as a localisation stack reports it.
std::vector<PoseSample> circle_log(double v, double w, int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<PoseSample> log;
  double t = 0.0;
  const double R = v / w;
  for (int i = 0; i < n; ++i) {
    const double th = w * t;
    log.push_back({t, R * std::sin(th), R * (1.0 - std::cos(th)), wrap_angle(th), v, w});
    t += rng.uniform(0.015, 0.023);  // uneven, around 53 Hz
  }
  return log;
}

TEST(Dataset, CircleLogRecoversVAndOmegaAcrossTheHeadingWrap) {
  const double v = 0.8, w = 1.3;
  const auto log = circle_log(v, w, 2000, 1);  // ~37 s: many crossings of +-pi
  std::vector<Example> ex;
  const auto st = difference_quotients(log, 0.1, ex);
  ASSERT_EQ(ex.size(), log.size() - 1);
  EXPECT_EQ(st.segments, 1u);
  EXPECT_EQ(st.gaps, 0u);
  for (std::size_t i = 0; i < ex.size(); ++i) {
    const double h = log[i + 1].t - log[i].t;
    // A chord of the circle: speed v * sinc(omega h / 2), exact for the difference quotient.
    const double chord_speed = v * std::sin(w * h / 2) / (w * h / 2);
    EXPECT_NEAR(std::hypot(ex[i].xdot, ex[i].ydot), chord_speed, 1e-9);
    EXPECT_NEAR(std::hypot(ex[i].xdot, ex[i].ydot), v, 3e-4);  // within 0.04 %
    EXPECT_NEAR(ex[i].thetadot, w, 1e-9) << "at t = " << log[i].t;
    EXPECT_GT(ex[i].theta, -M_PI);
    EXPECT_LE(ex[i].theta, M_PI);
  }
}

TEST(Dataset, NoDerivativeAcrossAGap) {
  auto log = circle_log(0.5, 0.5, 100, 2);
  for (std::size_t i = 50; i < log.size(); ++i) log[i].t += 2.0;  // a 2 s dropout of the logger
  std::vector<Example> ex;
  const auto st = difference_quotients(log, 0.1, ex);
  EXPECT_EQ(ex.size(), log.size() - 2);  // the pair (49, 50) is skipped
  EXPECT_EQ(st.segments, 2u);
  EXPECT_EQ(st.gaps, 1u);
  for (const auto& e : ex) EXPECT_NEAR(e.thetadot, 0.5, 1e-9);
}

TEST(Dataset, ReadsLogAndNamesTheLineOfABadRow) {
  const std::string dir = test::temp_dir("log");
  test::write_text(dir + "/ok.csv", "t,x,y,theta,v,omega,extra\n0,0,0,0,1,0,5\n0.02,0.02,0,0,1,0,5\n");
  EXPECT_EQ(read_pose_log(dir + "/ok.csv").size(), 2u);
  auto error_of = [&](const std::string& text) -> std::string {
    test::write_text(dir + "/bad.csv", text);
    try {
      read_pose_log(dir + "/bad.csv");
    } catch (const InputError& e) {
      return e.what();
    }
    return "(no error)";
  };
  const std::string f = dir + "/bad.csv";
  EXPECT_EQ(error_of("t,x,y,theta,v,omega\n0,0,0,0,1,0\n0.02,0,0,0,1\n"), f + ":3: expected 6 fields, got 5");
  EXPECT_EQ(error_of("t,x,y,theta,v,omega\n0,0,0,0,1,0\n0.02,0,0,zero,1,0\n"),
            f + ":3: column 'theta': 'zero' is not a number");
  EXPECT_EQ(error_of("t,x,y,theta,v,omega\n0,0,0,0,1,0\n0.0,0,0,0,1,0\n"),
            f + ":3: column 't': time 0 does not increase (previous 0)");
  EXPECT_EQ(error_of("t,x,y,theta,v\n0,0,0,0,1\n"), f + ": missing column 'omega'");
  EXPECT_EQ(error_of(""), f + ": empty file (expected a header row)");
  EXPECT_EQ(error_of("t,x,y,theta,v,omega\n0,0,nan,0,1,0\n"), f + ":2: column 'y': value is not finite");
  EXPECT_EQ(error_of("t,x,x,theta,v,omega\n"), f + ":1: duplicate column 'x'");
}

TEST(Dataset, WriteThenReadIsExact) {
  const std::string dir = test::temp_dir("rt");
  std::vector<Example> ex;
  difference_quotients(circle_log(0.7, -0.9, 50, 3), 0.1, ex);
  write_dataset(ex, dir + "/d.csv");
  const auto back = read_dataset(dir + "/d.csv");
  ASSERT_EQ(back.size(), ex.size());
  for (std::size_t i = 0; i < ex.size(); ++i) {
    EXPECT_EQ(back[i].xdot, ex[i].xdot);
    EXPECT_EQ(back[i].theta, ex[i].theta);
  }
}

}  // namespace
}  // namespace dmpc
