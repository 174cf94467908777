// fit_first_order_lag (fit-plant's lag and delay) recovers a known lag, gain and delay from the log
// of a simulated lagged plant, and finds no delay where there is none; the dataset's previous
// rates are the previous step's body rates, never across a gap; the first-order lag line
// (evaluate's baseline) recovers the lag's pole and gain.
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/rng.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

/// 600 s at 10 Hz of piecewise-constant commands (held 1-2 s) through the plant, noise-free.
std::vector<PoseSample> lagged_log(const PlantParams& p) {
  Plant plant(p, Vec3::Zero());
  Rng rng(3);
  std::vector<PoseSample> log;
  Vec2 u = Vec2::Zero();
  int hold = 0;
  for (int k = 0; k < 6000; ++k) {
    if (hold-- <= 0) {
      u = Vec2(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
      hold = 10 + static_cast<int>(rng.below(11));
    }
    const Vec3& x = plant.state();
    log.push_back({0.1 * k, x[0], x[1], x[2], u[0], u[1]});
    plant.advance(u, static_cast<std::uint64_t>(10 * k), 10);
  }
  return log;
}

std::vector<Example> dataset_of(const std::vector<PoseSample>& log, DatasetReport& rep, bool previous = false) {
  DatasetSettings set;
  set.max_speed = 5.0;
  set.max_turn = 5.0;
  set.previous_rates = previous;
  return build_dataset(log, set, "lagged", rep);
}

LagFit fit_of(const PlantParams& p) {
  DatasetReport rep;
  const std::vector<Example> data = dataset_of(lagged_log(p), rep);
  return fit_first_order_lag(data, rep.example_segment, rep.example_step);
}

PlantParams lagged_plant(double tau_v, double tau_w) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.slip_v = 0.9;
  p.slip_omega = 0.8;
  p.time_constant = Vec2(tau_v, tau_w);
  return p;
}

TEST(LagFit, RecoversTheLagGainAndDelayOfASimulatedPlant) {
  PlantParams p = test::ideal_plant();
  p.dt = 0.01;
  p.slip_v = 0.9;
  p.slip_omega = 0.8;
  p.time_constant = Vec2(0.3, 0.5);
  p.delay = 0.2;
  const LagFit f = fit_of(p);
  ASSERT_TRUE(f.ok);
  EXPECT_NEAR(f.step, 0.1, 1e-9);
  EXPECT_EQ(f.delay_steps, 2);
  EXPECT_NEAR(f.time_constant[0], 0.3, 0.03);
  EXPECT_NEAR(f.time_constant[1], 0.5, 0.05);
  EXPECT_NEAR(f.gain[0], 0.9, 0.02);
  EXPECT_NEAR(f.gain[1], 0.8, 0.02);
  EXPECT_GT(f.r2[0], 0.99);
  // The negative control: the kinematic plant (no lag, no delay) gives delay 0, no time constant
  // and its gain.
  PlantParams k = test::ideal_plant();
  k.dt = 0.01;
  const LagFit g = fit_of(k);
  EXPECT_EQ(g.delay_steps, 0);
  EXPECT_EQ(g.time_constant, Vec2::Zero());
  EXPECT_NEAR(g.gain[0], 1.0, 0.01);
}

TEST(PreviousRates, AreThePreviousStepsBodyRatesFromTheSameSegmentOnly) {
  std::vector<PoseSample> log = lagged_log(lagged_plant(0.3, 0.5));
  for (std::size_t i = 3000; i < log.size(); ++i) log[i].t += 5.0;  // a gap: two segments
  DatasetReport plain_rep, rep;
  const std::vector<Example> plain = dataset_of(log, plain_rep), data = dataset_of(log, rep, true);
  // Every example is kept; the two that begin a segment do not know their previous rates.
  ASSERT_EQ(data.size(), plain.size());
  EXPECT_EQ(rep.segments, 2u);
  EXPECT_EQ(rep.previous_unknown, 2u);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    EXPECT_EQ(data[i].xdot, plain[i].xdot);
    EXPECT_FALSE(plain[i].prev.known);
    const bool first = i == 0 || rep.example_segment[i] != rep.example_segment[i - 1];
    EXPECT_EQ(data[i].prev.known, !first) << "example " << i;
    if (first) continue;
    // Example i-1 is the previous step (no row is dropped here): its target in its body frame.
    const Example& b = data[i - 1];
    const double c = std::cos(b.theta), s = std::sin(b.theta);
    EXPECT_NEAR(data[i].prev.forward, c * b.xdot + s * b.ydot, 1e-12);
    EXPECT_NEAR(data[i].prev.lateral, -s * b.xdot + c * b.ydot, 1e-12);
    EXPECT_EQ(data[i].prev.heading, b.thetadot);
    ++checked;
  }
  EXPECT_EQ(checked, data.size() - 2);
  // The file carries them exactly; without any known, it has no such columns.
  const std::string dir = test::temp_dir("prev_rates");
  write_dataset(data, dir + "/p.csv");
  write_dataset(plain, dir + "/q.csv");
  const std::vector<Example> back = read_dataset(dir + "/p.csv");
  for (std::size_t i = 0; i < data.size(); ++i) {
    EXPECT_EQ(back[i].prev.known, data[i].prev.known);
    EXPECT_EQ(back[i].prev.forward, data[i].prev.forward);
    EXPECT_EQ(back[i].prev.heading, data[i].prev.heading);
    EXPECT_EQ(back[i].dt, data[i].dt);
    EXPECT_GT(back[i].dt, 0.0);
  }
  const std::string plain_text = test::slurp(dir + "/q.csv");
  EXPECT_EQ(plain_text.substr(0, plain_text.find('\n')), "x,y,theta,v,omega,xdot,ydot,thetadot");
  // A bad flag names its line; a partial set of columns names the one missing.
  test::write_text(dir + "/bad.csv",
                   "x,y,theta,v,omega,xdot,ydot,thetadot,prev_known,prev_xdot_body,prev_ydot_body,"
                   "prev_thetadot,dt\n0,0,0,1,0,1,0,0,2,0,0,0,0.1\n");
  EXPECT_NE(
      test::error_of([&] { read_dataset(dir + "/bad.csv"); }).find("bad.csv:2: column 'prev_known': expected 0 or 1"),
      std::string::npos);
  test::write_text(dir + "/dt.csv",
                   "x,y,theta,v,omega,xdot,ydot,thetadot,prev_known,prev_xdot_body,prev_ydot_body,"
                   "prev_thetadot,dt\n0,0,0,1,0,1,0,0,1,0,0,0,0\n");
  EXPECT_NE(test::error_of([&] { read_dataset(dir + "/dt.csv"); }).find("dt.csv:2: column 'dt': expected a step > 0"),
            std::string::npos);
  test::write_text(dir + "/part.csv", "x,y,theta,v,omega,xdot,ydot,thetadot,prev_known\n0,0,0,1,0,1,0,0,1\n");
  EXPECT_NE(test::error_of([&] { read_dataset(dir + "/part.csv"); }).find("prev_xdot_body"), std::string::npos);
}

TEST(LagLine, IsExactOnItsOwnFormAndBeatsTheUnicycleOnALaggedPlant) {
  // Examples that follow the line exactly (world-frame rates at random headings): recovered exactly.
  Rng rng(5);
  std::vector<Example> exact;
  for (int i = 0; i < 200; ++i) {
    Example e{0, 0, rng.uniform(-M_PI, M_PI), rng.uniform(-1, 1), rng.uniform(-1, 1), 0, 0, 0};
    e.prev = PreviousRates{rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1), true};
    const double fw = 0.6 * e.prev.forward + 0.35 * e.v;
    e.xdot = fw * std::cos(e.theta);
    e.ydot = fw * std::sin(e.theta);
    e.thetadot = 0.8 * e.prev.heading + 0.15 * e.omega;
    exact.push_back(e);
  }
  exact[7].prev.known = false;
  exact[7].xdot = 99.0;  // not read: its previous rates are not known
  const LagLine x = fit_lag_line(exact, "exact");
  EXPECT_EQ(x.rows, 199u);
  EXPECT_NEAR(x.pole[0], 0.6, 1e-12);
  EXPECT_NEAR(x.input[0], 0.35, 1e-12);
  EXPECT_NEAR(x.pole[1], 0.8, 1e-12);
  EXPECT_NEAR(x.input[1], 0.15, 1e-12);
  const Eigen::Vector3d r = lag_line_rates(x, exact[3]);
  EXPECT_NEAR(r[0], exact[3].xdot, 1e-12);
  EXPECT_NEAR(r[1], exact[3].ydot, 1e-12);
  EXPECT_NEAR(r[2], exact[3].thetadot, 1e-12);
  // A simulated lagged plant: the line's steady-state gain b / (1 - a) is the slip. Its pole lies a
  // little above the lag's exp(-h / tau): the exact relation of step averages also has the
  // previous command, which the line leaves out (fit_first_order_lag has it).
  DatasetReport rep;
  const std::vector<Example> data = dataset_of(lagged_log(lagged_plant(0.3, 0.5)), rep, true);
  const LagLine f = fit_lag_line(data, "lagged");
  EXPECT_EQ(f.rows, data.size() - 1);
  const Eigen::Vector2d pole_true(std::exp(-0.1 / 0.3), std::exp(-0.1 / 0.5)), gain(0.9, 0.8);
  for (int c = 0; c < 2; ++c) {
    EXPECT_GT(f.pole[c], pole_true[c]) << "channel " << c;
    EXPECT_LT(f.pole[c], pole_true[c] + 0.08) << "channel " << c;
    EXPECT_NEAR(f.input[c] / (1 - f.pole[c]), gain[c], 0.03) << "channel " << c;
  }
  std::vector<Example> known;
  for (const auto& e : data)
    if (e.prev.known) known.push_back(e);
  const SlipFit slip = fit_unicycle_slip(known);
  std::vector<Eigen::Vector3d> pl, pu;
  for (const auto& e : known) {
    pl.push_back(lag_line_rates(f, e));
    pu.push_back(unicycle_rates(slip, e));
  }
  const FitQuality ql = fit_quality(known, pl), qu = fit_quality(known, pu);
  for (int j = 0; j < 3; ++j) EXPECT_LT(ql.mse[j], 0.3 * qu.mse[j]) << "output " << j;
  // The negative control: on the kinematic plant the pole is 0 and the input the slip.
  const std::vector<Example> kin = dataset_of(lagged_log(lagged_plant(0.0, 0.0)), rep, true);
  const LagLine g = fit_lag_line(kin, "kinematic");
  // (The heading rate is exact; the forward rate is the chord's, a little short of v in a turn.)
  EXPECT_NEAR(g.pole[0], 0.0, 0.02);
  EXPECT_NEAR(g.pole[1], 0.0, 1e-9);
  EXPECT_NEAR(g.input[1], 0.8, 1e-9);
  // Without previous rates there is no line.
  const std::vector<Example> plain = dataset_of(lagged_log(lagged_plant(0.0, 0.0)), rep);
  EXPECT_NE(
      test::error_of([&] { fit_lag_line(plain, "plain.csv"); }).find("plain.csv: no example knows its previous rates"),
      std::string::npos);
}

}  // namespace
}  // namespace dmpc
