#include <gtest/gtest.h>

#include "dropout_mpc/mpc/dynamics.hpp"

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(PredictCli, WritesFullNetworkOutputsAndMcDropoutStatistics) {
  const std::string dir = test::temp_dir("predict");
  Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, 21);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  save_mlp(m, dir + "/w.json");
  // Columns in another order plus an extra one: predict picks the model's inputs by name.
  test::write_text(dir + "/in.csv", "omega,extra,v,theta,y,x\n0.5,9,1.0,0.1,2.0,1.0\n-1.5,9,-0.3,3.0,-1,0.25\n");
  const auto r = test::run_command(test::exe() + " predict --weights " + dir + "/w.json --input " + dir +
                                   "/in.csv --out " + dir + "/out.csv --samples 4000 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CsvTable out = read_csv(dir + "/out.csv");
  const std::vector<std::string> header = {"xdot",          "ydot",     "thetadot", "mean_xdot",   "mean_ydot",
                                           "mean_thetadot", "std_xdot", "std_ydot", "std_thetadot"};
  EXPECT_EQ(out.header, header);
  ASSERT_EQ(out.rows.size(), 2u);
  MlpWorkspace ws(m);
  const Eigen::Matrix<double, 5, 1> in0(1.0, 2.0, 0.1, 1.0, 0.5);
  Eigen::VectorXd y(3);
  mlp_forward(m, nullptr, in0, ws, y);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(out.rows[0][i], y[i]);  // round-trip exact
  // MC statistics against a direct computation with an independent stream.
  DropoutMask mask;
  Rng rng(999);
  Eigen::VectorXd s = Eigen::VectorXd::Zero(3), s2 = Eigen::VectorXd::Zero(3), d(3);
  const int K = 20000;
  for (int k = 0; k < K; ++k) {
    draw_mask(m, 0.2, rng, mask);
    mlp_forward(m, &mask, in0, ws, d);
    s += d;
    s2 += d.cwiseAbs2();
  }
  const Eigen::VectorXd mean = s / K, sd = (s2 / K - mean.cwiseAbs2()).cwiseSqrt();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(out.rows[0][3 + i], mean[i], 5 * sd[i] / std::sqrt(4000.0)) << i;
    EXPECT_NEAR(out.rows[0][6 + i] / sd[i], 1.0, 0.06) << i;
  }
  // Same seed, same bytes.
  const auto r2 = test::run_command(test::exe() + " predict --weights " + dir + "/w.json --input " + dir +
                                    "/in.csv --out " + dir + "/out2.csv --samples 4000 --seed 3");
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_EQ(test::slurp(dir + "/out.csv"), test::slurp(dir + "/out2.csv"));
}

TEST(PredictCli, WithoutSamplesWritesOnlyOutputs) {
  const std::string dir = test::temp_dir("plain");
  test::write_text(dir + "/in.csv", "x,y,theta,v,omega\n0,0,0,0,0\n");
  const auto r = test::run_command(test::exe() + " predict --weights " + test::source_dir() +
                                   "/data/jackal_mlp.json --input " + dir + "/in.csv --out " + dir + "/out.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(read_csv(dir + "/out.csv").header, (std::vector<std::string>{"xdot", "ydot", "thetadot"}));
}

TEST(PredictCli, BuildsTheInputAsTheControllerDoesWrappingTheHeading) {
  // The shipped model at raw headings beyond +-pi equals the controller's (wrapped) prediction.
  const std::string dir = test::temp_dir("wrap");
  test::write_text(dir + "/in.csv",
                   "x,y,theta,v,omega\n0.5,1.0,4.0,0.8,-0.5\n0.5,1.0,-2.2831853071795862,0.8,-0.5\n"
                   "-0.3,0.2,-7.0,-0.6,1.2\n-0.3,0.2,-0.7168146928204138,-0.6,1.2\n");
  const auto r = test::run_command(test::exe() + " predict --weights " + test::source_dir() +
                                   "/data/jackal_mlp.json --input " + dir + "/in.csv --out " + dir + "/out.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const CsvTable t = read_csv(dir + "/out.csv");
  NetworkDynamics d(test::shipped_model());
  for (int row = 0; row < 4; row += 2)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(t.rows[row][j], t.rows[row + 1][j], 1e-12) << row << " " << j;
  const Vec3 f = d.f(Vec3(0.5, 1.0, 4.0), Vec2(0.8, -0.5));
  for (int j = 0; j < 3; ++j) EXPECT_EQ(t.rows[0][j], f[j]);
  // A subset model reads only its columns.
  const std::string w = test::source_dir() + "/data/warthog_mlp.json";
  test::write_text(dir + "/s.csv", "theta,v,omega\n4.0,0.8,-0.5\n");
  ASSERT_EQ(test::run_command(test::exe() + " predict --weights " + w + " --input " + dir + "/s.csv --out " + dir +
                              "/s_out.csv")
                .exit_code,
            0);
  const Mlp wm = load_mlp(w);
  NetworkDynamics dw(wm);
  const Vec3 g = dw.f(Vec3(123.0, -45.0, 4.0), Vec2(0.8, -0.5));  // x, y are not its inputs
  const CsvTable ts = read_csv(dir + "/s_out.csv");
  for (int j = 0; j < 3; ++j) EXPECT_EQ(ts.rows[0][j], g[j]);
}

TEST(PredictCli, MissingColumnAndBadRowAreOneLineErrorsWithExitCode2) {
  const std::string dir = test::temp_dir("bad");
  const std::string w = test::source_dir() + "/data/jackal_mlp.json";
  test::write_text(dir + "/a.csv", "x,y,theta,v\n0,0,0,0\n");
  auto r =
      test::run_command(test::exe() + " predict --weights " + w + " --input " + dir + "/a.csv --out " + dir + "/o.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/a.csv: missing column 'omega'"), std::string::npos) << r.output;
  test::write_text(dir + "/b.csv", "x,y,theta,v,omega\n0,0,0,0,0\n1,2,abc,0,0\n");
  r = test::run_command(test::exe() + " predict --weights " + w + " --input " + dir + "/b.csv --out " + dir + "/o.csv");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(dir + "/b.csv:3: column 'theta': 'abc' is not a number"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.csv"));
}

}  // namespace
}  // namespace dmpc
