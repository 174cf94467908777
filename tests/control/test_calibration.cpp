#include <gtest/gtest.h>

#include <cmath>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/util/angles.hpp"

namespace dmpc {
namespace {

using V = Eigen::Vector3d;

TEST(Calibration, ErrorWrapsTheHeading) {
  const V e = pose_difference(V(1.0, 2.0, 3.1), V(0.5, 2.5, -3.1));
  EXPECT_DOUBLE_EQ(e[0], 0.5);
  EXPECT_DOUBLE_EQ(e[1], -0.5);
  EXPECT_NEAR(e[2], 6.2 - 2 * M_PI, 1e-15);  // 3.1 - (-3.1) wrapped
}

TEST(Calibration, CoverageNllBiasRmseByHand) {
  // Component x: errors 0.5, -1.5, 2.5, -3.5 with std 1 -> within 1: 1/4, 2: 2/4, 3: 3/4.
  const std::vector<V> err = {V(0.5, 0.1, 0.0), V(-1.5, 0.1, 0.0), V(2.5, 0.1, 0.0), V(-3.5, 0.1, 0.0)};
  const std::vector<V> sd = {V(1, 0.2, 0), V(1, 0.2, 0), V(1, 0.2, 0), V(1, 0.2, 0)};
  const CalibrationStats c = calibration_stats(err, sd);
  EXPECT_DOUBLE_EQ(c.coverage1[0], 0.25);
  EXPECT_DOUBLE_EQ(c.coverage2[0], 0.5);
  EXPECT_DOUBLE_EQ(c.coverage3[0], 0.75);
  EXPECT_DOUBLE_EQ(c.bias[0], -0.5);
  EXPECT_DOUBLE_EQ(c.rmse[0], std::sqrt((0.25 + 2.25 + 6.25 + 12.25) / 4));
  EXPECT_NEAR(c.nll[0], 0.5 * std::log(2 * M_PI) + (0.25 + 2.25 + 6.25 + 12.25) / 8, 1e-15);
  EXPECT_DOUBLE_EQ(c.mean_std[0], 1.0);
  EXPECT_EQ(c.n[0], 4);
  // Component y: every error inside 1 std.
  EXPECT_DOUBLE_EQ(c.coverage1[1], 1.0);
  EXPECT_NEAR(c.nll[1], 0.5 * std::log(2 * M_PI * 0.04) + 0.01 / 0.08, 1e-14);
  // Component theta: std 0 everywhere -> nothing counted, NaN figures.
  EXPECT_EQ(c.n[2], 0);
  EXPECT_TRUE(std::isnan(c.coverage1[2]));
}

}  // namespace
}  // namespace dmpc
