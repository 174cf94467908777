// The state each step solved from, in solves.csv (issue 47): a velocity-state run writes the pose
// and the velocity state (v_b, omega_b) it estimated, and its horizons.csv each knot's velocity
// state; a kinematic run with control.delay writes the predicted pose; a plain kinematic run adds
// no column (its solves start at trajectory.csv's pose).
#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/experiment/run_directory.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

double num(const std::string& s) { return std::stod(s); }

TEST(SolvedFrom, AVelocityStateRunWritesThePoseAndVelocityItSolvedFrom) {
  const std::string dir = test::temp_dir("solved_from");
  auto r = test::run_dmpc(
      "run --config configs/warthog_parking.json --weights data/warthog_velocity_mlp.json --set "
      "scenario.max_time=1 --set 'output.horizons=[0,4]' --set "
      "'controllers=[\"dropout_mpc\",\"oracle_mpc\"]' --out " +
      dir + "/v");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* c : {"dropout_mpc", "oracle_mpc"}) {
    const auto s = test::read_text_csv(dir + "/v/" + c + "/solves.csv");
    std::vector<std::string> want = run_dir::solves_columns();
    for (const char* k : {"from_x", "from_y", "from_theta", "from_v_b", "from_omega_b"}) want.push_back(k);
    EXPECT_EQ(s.header, want) << c;
    const auto tr = test::read_text_csv(dir + "/v/" + c + "/trajectory.csv");
    // No delay: each step solved from the measured pose, and from the body rates over the period
    // before it (zero at rest, before the second pose).
    for (const auto& row : s.rows) {
      const std::size_t k = std::stoul(row[s.col("step")]);
      for (const char* p : {"x", "y", "theta"})
        EXPECT_EQ(row[s.col(std::string("from_") + p)], tr.rows[k][tr.col(p)]) << c << " step " << k;
      if (k == 0) {
        EXPECT_EQ(num(row[s.col("from_v_b")]), 0.0);
        continue;
      }
      // The dataset's rule (VelocityEstimate): the forward rate in the body frame at the period's
      // start heading, and the heading rate.
      const double dx = num(tr.rows[k][tr.col("x")]) - num(tr.rows[k - 1][tr.col("x")]);
      const double dy = num(tr.rows[k][tr.col("y")]) - num(tr.rows[k - 1][tr.col("y")]);
      const double th = num(tr.rows[k - 1][tr.col("theta")]);
      const double dth = num(tr.rows[k][tr.col("theta")]) - th;
      EXPECT_NEAR(num(row[s.col("from_v_b")]), (std::cos(th) * dx + std::sin(th) * dy) / 0.1, 1e-12) << c << " " << k;
      EXPECT_NEAR(num(row[s.col("from_omega_b")]), std::remainder(dth, 2 * M_PI) / 0.1, 1e-12) << c << " " << k;
    }
    const auto h = test::read_text_csv(dir + "/v/" + c + "/horizons.csv");
    EXPECT_EQ(h.header.back(), "omega_b");
    // Knot 0 of every horizon is the state its step solved from.
    for (const auto& row : h.rows)
      if (row[h.col("k")] == "0")
        for (const auto& srow : s.rows)
          if (srow[s.col("step")] == row[h.col("step")] && srow[s.col("member")] == row[h.col("member")]) {
            EXPECT_EQ(row[h.col("v_b")], srow[s.col("from_v_b")]) << c;
          }
  }
}

TEST(SolvedFrom, AKinematicRunAddsThePredictedPoseOnlyWithADelay) {
  const std::string dir = test::temp_dir("solved_from_k");
  auto r = test::run_dmpc("run --config configs/point_goal.json --set scenario.max_time=0.5 --out " + dir + "/plain");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::read_text_csv(dir + "/plain/dropout_mpc/solves.csv").header, run_dir::solves_columns());
  r = test::run_dmpc(
      "run --config configs/point_goal.json --set scenario.max_time=0.5 --set plant.delay=0.2 --set "
      "control.delay=0.2 --out " +
      dir + "/delayed");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto s = test::read_text_csv(dir + "/delayed/dropout_mpc/solves.csv");
  EXPECT_EQ(s.header.back(), "from_theta");
  const auto tr = test::read_text_csv(dir + "/delayed/dropout_mpc/trajectory.csv");
  // Predicted over the delay: after the first moves, not the measured pose.
  int differ = 0;
  for (const auto& row : s.rows) differ += row[s.col("from_x")] != tr.rows[std::stoul(row[s.col("step")])][tr.col("x")];
  EXPECT_GT(differ, 0);
}

}  // namespace
}  // namespace dmpc
