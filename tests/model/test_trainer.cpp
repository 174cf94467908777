#include <gtest/gtest.h>

#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/sha256.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(Trainer, DrivesTestMseDownOnAKnownFunction) {
  // y0 = sin(2 x0) + x1 x2, y1 = 0.5 x0 - x2^2 on [-1, 1]^3.
  Rng rng(3);
  const int n = 4000;
  Eigen::MatrixXd X(n, 3), Y(n, 2);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 3; ++j) X(i, j) = rng.uniform(-1, 1);
    Y(i, 0) = std::sin(2 * X(i, 0)) + X(i, 1) * X(i, 2);
    Y(i, 1) = 0.5 * X(i, 0) - X(i, 2) * X(i, 2);
  }
  TrainOptions o;
  o.hidden = {32};
  o.dropout_p = 0.0;
  o.epochs = 150;
  o.learning_rate = 3e-3;
  std::vector<double> test_curve;
  const TrainResult r =
      train_mlp(X, Y, {"a", "b", "c"}, {"p", "q"}, o, [&](const EpochReport& e) { test_curve.push_back(e.test_mse); });
  ASSERT_EQ(test_curve.size(), 150u);
  // Scaled MSE starts near 1 (the targets' variance) and must fall by two orders of magnitude.
  EXPECT_GT(test_curve.front(), 0.05);
  EXPECT_LT(test_curve.back(), 0.01);
  const Eigen::VectorXd var = (Y.rowwise() - Y.colwise().mean()).cwiseAbs2().colwise().mean().transpose();
  for (int k = 0; k < 2; ++k) EXPECT_LT(r.test_mse[k], 0.01 * var[k]) << k;
  EXPECT_EQ(r.n_test, 800u);
  EXPECT_EQ(r.n_train, 3200u);
}

TEST(Trainer, DropoutTrainingStillLearnsAndRecordsSites) {
  Rng rng(4);
  const int n = 2000;
  Eigen::MatrixXd X(n, 2), Y(n, 1);
  for (int i = 0; i < n; ++i) {
    X(i, 0) = rng.uniform(-1, 1);
    X(i, 1) = rng.uniform(-1, 1);
    Y(i, 0) = X(i, 0) - 2 * X(i, 1);
  }
  TrainOptions o;
  o.hidden = {30};
  o.dropout_sites = {1};
  o.epochs = 100;
  const TrainResult r = train_mlp(X, Y, {"a", "b"}, {"y"}, o, nullptr);
  EXPECT_EQ(r.mlp.dropout_sites, std::vector<int>{1});
  EXPECT_EQ(r.mlp.dropout_p, 0.2);
  EXPECT_LT(r.test_mse[0], 0.05 * 5.0 / 3.0);  // var(y) = 5/3
}

TEST(ShippedModel, HeldOutMseIsBelowTheStatedBound) {
  // Fresh data from the same plant, seed 99 (the model was trained on seed 1).
  const std::string cfg_path = test::source_dir() + "/configs/datagen.json";
  nlohmann::json cfg = merge_strict(datagen_defaults(), read_json_file(cfg_path), cfg_path);
  cfg["seed"] = 99;
  cfg["examples"] = {{"random_walk", 4000}, {"teleop", 4000}};
  const auto data = generate_data(cfg, cfg_path, nullptr);
  const Mlp m = load_mlp(test::source_dir() + "/data/jackal_mlp.json");
  NetworkDynamics net(m);  // through the model's kinematics map: world-frame rates
  Eigen::Vector3d mse = Eigen::Vector3d::Zero();
  for (const auto& e : data)
    mse += (net.f(Vec3(e.x, e.y, e.theta), Vec2(e.v, e.omega)) - Vec3(e.xdot, e.ydot, e.thetadot)).cwiseAbs2();
  mse /= static_cast<double>(data.size());
  // data/README.md states the bound: MSE < 0.03 (m/s)^2 or (rad/s)^2 per output.
  for (int k = 0; k < 3; ++k) EXPECT_LT(mse[k], 0.03) << "output " << k;
  std::cout << "shipped model held-out MSE: " << mse.transpose() << "\n";
}

TEST(ShippedModel, ItsDatasetIsRegeneratedBitExactlyByTheDocumentedCommand) {
  const std::string dir = test::temp_dir("regen");
  const auto r = test::run_command(test::exe() + " generate-data --config " + test::source_dir() +
                                   "/configs/datagen.json --out " + dir + "/jackal_sim.csv");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Mlp m = load_mlp(test::source_dir() + "/data/jackal_mlp.json");
  EXPECT_EQ(sha256_hex(read_file(dir + "/jackal_sim.csv")), m.training["data_sha256"].get<std::string>());
  EXPECT_EQ(m.training["examples"].get<int>(), 43628);
}

// R^2 per output of a model's full network against the plant's noise-free kinematics (slip 0.95,
// 0.9) over scripts/tool.py zoo's grid.
Eigen::Vector3d r2_against_plant(const Mlp& m) {
  NetworkDynamics d(m);
  std::vector<Eigen::Vector3d> truth, pred;
  for (double x : {-2, -1, 0, 1, 2})
    for (double y : {-2, -1, 0, 1, 2})
      for (int k = 0; k < 12; ++k)
        for (double v : {-1.0, -0.5, 0.0, 0.5, 1.0})
          for (double w : {-1.5, -0.75, 0.0, 0.75, 1.5}) {
            const double th = (30.0 * k - 180.0) * M_PI / 180.0;
            truth.emplace_back(0.95 * v * std::cos(th), 0.95 * v * std::sin(th), 0.9 * w);
            pred.push_back(d.f(Vec3(x, y, th), Vec2(v, w)));
          }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), sse = mean, sst = mean;
  for (const auto& t : truth) mean += t / static_cast<double>(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    sse += (truth[i] - pred[i]).cwiseAbs2();
    sst += (truth[i] - mean).cwiseAbs2();
  }
  return Eigen::Vector3d::Ones() - sse.cwiseQuotient(sst);
}

TEST(Zoo, TheShippedAndUnbiasedRecipesMatchThePlantWithRSquaredAbove099AndTheRawHeadingOneDoesNot) {
  // Issue 22's target for the shipped model, and the unbiased recipe's character.
  for (const std::string f : {"/data/jackal_mlp.json", "/data/zoo/unbiased.json"}) {
    const Eigen::Vector3d r2 = r2_against_plant(load_mlp(test::source_dir() + f));
    for (int j = 0; j < 3; ++j) EXPECT_GE(r2[j], 0.99) << f << " " << j;
  }
  // The raw-heading model kept in the zoo is the shipped recipe before the heading map: biased.
  const Mlp raw = load_mlp(test::source_dir() + "/data/zoo/raw_theta.json");
  EXPECT_TRUE(KinematicsMap::of(raw, "raw_theta").is_plain());
  EXPECT_LT(r2_against_plant(raw)[0], 0.95);
  // Every zoo model loads, is a kinematics model and records how it was trained.
  for (const char* f :
       {"paper", "scarce_01", "scarce_05", "scarce_20", "forward_only", "overtrained", "unbiased", "raw_theta"}) {
    const Mlp m = load_mlp(test::source_dir() + "/data/zoo/" + f + ".json");
    EXPECT_NO_THROW(KinematicsMap::of(m, f));
    EXPECT_TRUE(m.training.contains("history")) << f;
    EXPECT_TRUE(m.training.contains("data_sha256")) << f;
    EXPECT_TRUE(m.calibration.has_value()) << f;
  }
  // The over-trained model's test MSE rose after its best epoch while its training loss fell.
  const nlohmann::json h = load_mlp(test::source_dir() + "/data/zoo/overtrained.json").training["history"];
  const auto& t = h["test_mse"];
  std::size_t best = 0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i].get<double>() < t[best].get<double>()) best = i;
  EXPECT_LT(best + 5, t.size());
  EXPECT_GT(t.back().get<double>(), 1.1 * t[best].get<double>());
  EXPECT_LT(h["train_loss"].back().get<double>(), h["train_loss"][best].get<double>());
}

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(std::string(1000, 'a')).substr(0, 16), "41edece42d63e8d9");
}

}  // namespace
}  // namespace dmpc
