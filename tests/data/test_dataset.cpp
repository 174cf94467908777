#include <gtest/gtest.h>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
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

// A straight drive along x at 1 m/s, 10 Hz, command (1, 0).
std::vector<PoseSample> straight_log(int n) {
  std::vector<PoseSample> log;
  for (int i = 0; i < n; ++i) log.push_back({0.1 * i, 0.1 * i, 0.0, 0.0, 1.0, 0.0});
  return log;
}

std::size_t accounted(const DatasetReport& r) {
  return r.examples + r.segment_ends + r.outlier_poses + r.window_short + r.command_changes + r.unsettled;
}

TEST(BuildDataset, SpikesAreDroppedJumpsAndGapsSplitAndEveryRowIsCounted) {
  auto log = straight_log(100);
  log[30].y += 1.0;                                // a spike: 10 m/s in and out
  for (int i = 60; i < 100; ++i) log[i].x += 2.0;  // a jump that stays (relocalization)
  for (int i = 80; i < 100; ++i) log[i].t += 5.0;  // a gap
  DatasetSettings set;
  DatasetReport r;
  const auto ex = build_dataset(log, set, "log.csv", r);
  EXPECT_DOUBLE_EQ(r.median_step, 0.1);
  EXPECT_NEAR(r.max_gap, 0.25, 1e-15);  // 2.5 x median step
  EXPECT_DOUBLE_EQ(r.max_speed, 1.5);   // largest |v| + 0.5
  EXPECT_DOUBLE_EQ(r.max_turn, 1.0);    // largest |omega| + 1
  EXPECT_EQ(r.outlier_poses, 1u);
  EXPECT_EQ(r.outlier_splits, 1u);
  EXPECT_EQ(r.gaps, 1u);
  EXPECT_EQ(r.segments, 3u);
  EXPECT_EQ(r.segment_ends, 3u);
  EXPECT_EQ(ex.size(), 96u);
  EXPECT_EQ(accounted(r), log.size());
  // The spike's neighbours are joined by one 0.2 s step; every target is the true 1 m/s.
  for (const auto& e : ex) {
    EXPECT_NEAR(e.xdot, 1.0, 1e-9);
    EXPECT_NEAR(e.ydot, 0.0, 1e-9);
  }
  // A given gap threshold is used as is.
  set.max_gap = 10.0;
  build_dataset(log, set, "log.csv", r);
  EXPECT_EQ(r.gaps, 0u);
  EXPECT_EQ(accounted(r), log.size());
}

TEST(BuildDataset, LocalQuadraticTargetsAreExactForQuadraticMotionAcrossTheHeadingWrap) {
  Rng rng(4);
  std::vector<PoseSample> log;
  double t = 0;
  auto X = [](double t) { return 0.3 + 0.8 * t - 0.2 * t * t; };
  auto Y = [](double t) { return -0.1 + 0.1 * t + 0.05 * t * t; };
  auto TH = [](double t) { return M_PI - 0.2 + 0.6 * t + 0.1 * t * t; };  // crosses +pi
  for (int i = 0; i < 60; ++i) {
    log.push_back({t, X(t), Y(t), wrap_angle(TH(t)), 0.5, 0.2});
    t += rng.uniform(0.05, 0.15);
  }
  for (int window : {4, 6}) {
    DatasetSettings set;
    set.window = window;
    set.min_examples = 1;
    set.max_gap = 1.0;
    DatasetReport r;
    const auto ex = build_dataset(log, set, "log.csv", r);
    EXPECT_EQ(r.window_short, static_cast<std::size_t>(window - 2)) << window;
    EXPECT_EQ(accounted(r), log.size());
    // Example k belongs to pose i = k + window/2 - 1; its slope is at the interval's midpoint.
    for (std::size_t k = 0; k < ex.size(); ++k) {
      const std::size_t i = k + window / 2 - 1;
      const double tm = 0.5 * (log[i].t + log[i + 1].t);
      EXPECT_NEAR(ex[k].x, log[i].x, 0.0);
      EXPECT_NEAR(ex[k].xdot, 0.8 - 0.4 * tm, 1e-9) << window << " " << k;
      EXPECT_NEAR(ex[k].ydot, 0.1 + 0.1 * tm, 1e-9) << window << " " << k;
      EXPECT_NEAR(ex[k].thetadot, 0.6 + 0.2 * tm, 1e-9) << window << " " << k;
    }
  }
}

TEST(BuildDataset, TargetsBelongToOneHeldCommandAndSettleSkipsTheResponse) {
  auto log = straight_log(100);
  for (int i = 50; i < 100; ++i) log[i].v = 0.8;  // the command changes at pose 50
  DatasetSettings set;
  set.window = 4;
  DatasetReport r;
  auto ex = build_dataset(log, set, "log.csv", r);
  EXPECT_EQ(r.command_changes, 2u);  // rows 49 and 50: their windows span the change
  EXPECT_EQ(accounted(r), log.size());
  for (const auto& e : ex) EXPECT_TRUE(e.v == 1.0 || e.v == 0.8);
  set.window = 2;
  set.settle = 0.45;  // rows 0-4 (segment start) and 50-54 (after the change)
  ex = build_dataset(log, set, "log.csv", r);
  EXPECT_EQ(r.unsettled, 10u);
  EXPECT_EQ(accounted(r), log.size());
  EXPECT_EQ(ex.size(), 89u);
}

TEST(KinematicFit, SlipIsRecoveredAndTheResidualSplitsIntoPoseAndProcessNoise) {
  // A unicycle with slip (0.9, 0.3) driven by commands held 3 s, logged at 10 Hz with pose noise
  // sigma_m = 0.01 m and process noise sigma_p = 0.3 m/s per 0.01 s plant step.
  Rng rng(9);
  const double sv = 0.9, sw = 0.3, sm = 0.01, sp = 0.3, dtp = 0.01;
  std::vector<PoseSample> log;
  double x = 0, y = 0, th = 0, v = 0.5, w = 0.5;
  for (int i = 0; i < 20000; ++i) {
    if (i % 30 == 0) v = rng.uniform(-1, 1), w = rng.uniform(-1.5, 1.5);
    log.push_back({0.1 * i, x + sm * rng.normal(), y + sm * rng.normal(), wrap_angle(th), v, w});
    for (int k = 0; k < 10; ++k) {
      x += dtp * (sv * v * std::cos(th) + sp * rng.normal());
      y += dtp * (sv * v * std::sin(th) + sp * rng.normal());
      th += dtp * sw * w;
    }
  }
  DatasetSettings set;
  set.max_speed = 100, set.max_turn = 100;
  DatasetReport r;
  const auto ex = build_dataset(log, set, "log.csv", r);
  const SlipFit f = fit_unicycle_slip(ex);
  EXPECT_NEAR(f.slip_v, sv, 0.01);
  EXPECT_NEAR(f.slip_omega, sw, 0.01);
  std::vector<Eigen::Vector3d> model;
  for (const auto& e : ex) model.push_back(unicycle_rates(f, e));
  const NoiseSplit ns = split_residual_noise(ex, model, r.example_segment, r.example_step, dtp);
  EXPECT_NEAR(ns.pose_std[0], sm, 0.1 * sm);
  EXPECT_NEAR(ns.pose_std[1], sm, 0.1 * sm);
  EXPECT_NEAR(ns.process_std[0], sp, 0.15 * sp);
  EXPECT_NEAR(ns.process_std[1], sp, 0.15 * sp);
  // Noise-free data: exact slip, zero noise.
  std::vector<Example> clean;
  for (const auto& e : ex) {
    Example c = e;
    c.xdot = sv * e.v * std::cos(e.theta), c.ydot = sv * e.v * std::sin(e.theta), c.thetadot = sw * e.omega;
    clean.push_back(c);
  }
  const SlipFit g = fit_unicycle_slip(clean);
  EXPECT_NEAR(g.slip_v, sv, 1e-12);
  EXPECT_NEAR(g.slip_omega, sw, 1e-12);
  std::vector<Eigen::Vector3d> pred;
  for (const auto& e : clean) pred.push_back(unicycle_rates(g, e));
  const FitQuality q = fit_quality(clean, pred);
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(q.r2[j], 1.0, 1e-12);
}

}  // namespace
}  // namespace dmpc
