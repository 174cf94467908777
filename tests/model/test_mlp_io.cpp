#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

json valid() {
  Mlp m = test::random_mlp({5, 30, 3}, Activation::Sigmoid, 0.2, 4);
  m.input_names = {"x", "y", "theta", "v", "omega"};
  m.output_names = {"xdot", "ydot", "thetadot"};
  return mlp_to_json(m);
}

// valid() with a calibration fitted for its network.
json calibrated() {
  Mlp m = mlp_from_json(valid(), "w.json");
  UncertaintyCalibration c;
  c.network_sha256 = network_sha256(m);
  c.residual.a = Eigen::Vector3d(1e-4, 2e-4, 3e-4);
  c.residual.b = Eigen::Vector3d(0.03, 0.0, 1e-4);
  c.residual.c = Eigen::Vector3d(0.0, 1e-5, 0.0);
  c.residual_fit = {{"rows", 100}};
  c.scale = Eigen::Vector3d(1.0, 0.8, 0.6);
  c.scale_period = 0.1;
  c.scale_fit = {{"seeds", {100, 101}}};
  c.interval_levels = {0.68, 0.95};
  c.interval_q = {Eigen::Vector3d(1.1, 0.9, 1.0), Eigen::Vector3d(2.2, 1.8, 2.5)};
  m.calibration = c;
  return mlp_to_json(m);
}

std::string load_error(const json& j) {
  try {
    mlp_from_json(j, "w.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(MlpIo, RoundTripIsBitExact) {
  const Mlp m = test::random_mlp({5, 30, 3}, Activation::Tanh, 0.2, 9);
  const std::string dir = test::temp_dir("rt");
  save_mlp(m, dir + "/w.json");
  const Mlp r = load_mlp(dir + "/w.json");
  ASSERT_EQ(r.layers.size(), m.layers.size());
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    EXPECT_EQ(r.layers[l].W, m.layers[l].W);
    EXPECT_EQ(r.layers[l].b, m.layers[l].b);
  }
  EXPECT_EQ(r.in_mean, m.in_mean);
  EXPECT_EQ(r.in_std, m.in_std);
  EXPECT_EQ(r.out_mean, m.out_mean);
  EXPECT_EQ(r.out_std, m.out_std);
  EXPECT_EQ(r.activation, Activation::Tanh);
  EXPECT_EQ(r.dropout_p, 0.2);
  EXPECT_EQ(r.dropout_sites, m.dropout_sites);
  // Writing the loaded model again gives the same bytes.
  save_mlp(r, dir + "/w2.json");
  EXPECT_EQ(test::slurp(dir + "/w.json"), test::slurp(dir + "/w2.json"));
}

// A prior round-trips with its fit; it is part of the network's hash (audit and calibrate tell a
// changed prior apart), its fit is not; a file without one has none.
TEST(MlpIo, APriorRoundTripsAndIsPartOfTheNetworksHash) {
  Mlp m = test::random_mlp({5, 8, 3}, Activation::Relu, 0.1, 4);
  const std::string plain_sha = network_sha256(m);
  m.prior.type = "lag_line";
  m.prior.W = Eigen::MatrixXd::Zero(3, 5);
  m.prior.W(0, 3) = 0.25;
  m.prior.b = Eigen::Vector3d::Zero();
  m.prior.fit = {{"n", 12}};
  const std::string dir = test::temp_dir("prior_rt");
  save_mlp(m, dir + "/w.json");
  const Mlp r = load_mlp(dir + "/w.json");
  EXPECT_EQ(r.prior.W, m.prior.W);
  EXPECT_EQ(r.prior.b, m.prior.b);
  EXPECT_EQ(r.prior.fit, m.prior.fit);
  EXPECT_EQ(network_sha256(r), network_sha256(m));
  EXPECT_NE(network_sha256(m), plain_sha);
  Mlp refit = m;
  refit.prior.fit = {{"n", 13}};
  EXPECT_EQ(network_sha256(refit), network_sha256(m));
  refit.prior.W(0, 3) = 0.26;
  EXPECT_NE(network_sha256(refit), network_sha256(m));
  EXPECT_TRUE(load_mlp(test::source_dir() + "/data/jackal_mlp.json").prior.empty());
}

TEST(MlpIo, ShippedModelLoads) {
  const Mlp m = load_mlp(test::source_dir() + "/data/jackal_mlp.json");
  EXPECT_EQ(m.n_in(), 2);  // body-frame rates of (v, omega): issue 22
  EXPECT_EQ(m.input_names, (std::vector<std::string>{"v", "omega"}));
  EXPECT_EQ(m.output_names, body_output_names());
  EXPECT_EQ(m.n_out(), 3);
  ASSERT_EQ(m.layers.size(), 2u);
  EXPECT_EQ(m.layers[0].W.rows(), 30);
  EXPECT_EQ(m.activation, Activation::Sigmoid);
  EXPECT_EQ(m.dropout_p, 0.2);
}

TEST(MlpIo, CalibrationRoundTripsAndAFileWithoutOneStillLoads) {
  const Mlp old = mlp_from_json(valid(), "w.json");
  EXPECT_FALSE(old.calibration.has_value());
  const Mlp m = mlp_from_json(calibrated(), "w.json");
  ASSERT_TRUE(m.calibration.has_value());
  EXPECT_EQ(m.calibration->residual.b, Eigen::Vector3d(0.03, 0.0, 1e-4));
  EXPECT_EQ(m.calibration->scale, Eigen::Vector3d(1.0, 0.8, 0.6));
  EXPECT_EQ(m.calibration->scale_period, 0.1);
  EXPECT_EQ(m.calibration->scale_fit["seeds"], json({100, 101}));
  EXPECT_EQ(m.calibration->interval_levels, (std::vector<double>{0.68, 0.95}));
  EXPECT_EQ(m.calibration->interval_q[1], Eigen::Vector3d(2.2, 1.8, 2.5));
  EXPECT_EQ(mlp_to_json(m).dump(), calibrated().dump());
  // The calibration is metadata: the network's hash is that of the uncalibrated file.
  EXPECT_EQ(network_sha256(m), network_sha256(old));
  // A residual without a scale is the predictive-only calibration.
  json j = calibrated();
  for (const char* k : {"scale", "scale_period", "scale_fit", "intervals"}) j["calibration"].erase(k);
  const Mlp p = mlp_from_json(j, "w.json");
  ASSERT_TRUE(p.calibration.has_value());
  EXPECT_FALSE(p.calibration->has_scale());
  // A calibration before the conformal intervals (issue 22) loads without them.
  json k = calibrated();
  k["calibration"].erase("intervals");
  EXPECT_FALSE(mlp_from_json(k, "w.json").calibration->has_intervals());
}

struct BadCase {
  const char* name;
  std::function<void(json&)> mutate;
  const char* expected;  // substring of the one-line message
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class MlpIoMalformed : public ::testing::TestWithParam<BadCase> {};

TEST_P(MlpIoMalformed, FailsWithOneLineMessageNamingTheField) {
  json j = valid();
  GetParam().mutate(j);
  const std::string msg = load_error(j);
  EXPECT_NE(msg.find(GetParam().expected), std::string::npos) << msg;
  EXPECT_EQ(msg.rfind("w.json: ", 0), 0u) << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, MlpIoMalformed,
    ::testing::Values(
        BadCase{"FormatTag", [](json& j) { j["format"] = "dropout-mpc-mlp/2"; }, "format: expected \"dropout-mpc-mlp/1\""},
        BadCase{"FormatMissing", [](json& j) { j.erase("format"); }, "format: missing"},
        BadCase{"UnknownTopKey", [](json& j) { j["activaton"] = "relu"; }, "activaton: unknown key"},
        BadCase{"InputsNotNames", [](json& j) { j["inputs"] = json::array({1, 2}); }, "inputs[0]: expected a non-empty string"},
        BadCase{"DuplicateName", [](json& j) { j["outputs"][1] = "xdot"; }, "outputs: duplicate name 'xdot'"},
        BadCase{"FewerInputNamesThanColumns", [](json& j) { j["inputs"].erase(4); },
                "layers[0].weight: expected 30 rows of 4, got row 0 with 5 numbers"},
        BadCase{"ShapesDoNotChain", [](json& j) { for (auto& r : j["layers"][1]["weight"]) r.erase(29); },
                "layers[1].weight: expected 3 rows of 30, got row 0 with 29 numbers"},
        BadCase{"LastLayerRowsNotOutputs", [](json& j) { j["layers"][1]["weight"].erase(2); j["layers"][1]["bias"].erase(2); },
                "layers[1].weight: expected 3 rows (one per output), got 2"},
        BadCase{"BiasLength", [](json& j) { j["layers"][0]["bias"].erase(0); }, "layers[0].bias: expected 30 numbers, got 29"},
        BadCase{"NonNumberWeight", [](json& j) { j["layers"][0]["weight"][3][2] = "x"; },
                "layers[0].weight[3][2]: expected a number, got string"},
        BadCase{"NullWeight", [](json& j) { j["layers"][0]["weight"][3][2] = nullptr; }, "layers[0].weight[3][2]: not a finite number"},
        BadCase{"InfiniteWeight", [](json& j) { j["layers"][1]["bias"][0] = 1e308 * 10; }, "layers[1].bias[0]: not a finite number"},
        BadCase{"EmptyLayers", [](json& j) { j["layers"] = json::array(); }, "layers: expected a non-empty array"},
        BadCase{"PriorType", [](json& j) { j["prior"] = {{"type", "cubic"}, {"weight", json::array()}, {"bias", {0, 0, 0}}}; },
                "prior.type: expected \"lag_line\", got \"cubic\""},
        BadCase{"PriorRows", [](json& j) { j["prior"] = {{"type", "lag_line"}, {"weight", json::array({json::array({0, 0, 0, 0, 0})})}, {"bias", {0, 0, 0}}}; },
                "prior.weight: expected 3 rows (one per output)"},
        BadCase{"PriorUnknownKey", [](json& j) { j["prior"] = {{"type", "lag_line"}, {"poles", 1}}; },
                "prior.poles: unknown key"},
        BadCase{"PNegative", [](json& j) { j["dropout"]["p"] = -0.1; }, "dropout.p: expected 0 <= p < 1"},
        BadCase{"POne", [](json& j) { j["dropout"]["p"] = 1.0; }, "dropout.p: expected 0 <= p < 1"},
        BadCase{"SiteOutOfRange", [](json& j) { j["dropout"]["sites"] = json::array({0, 2}); }, "dropout.sites[1]: layer index 2 out of range"},
        BadCase{"UnknownActivation", [](json& j) { j["activation"] = "gelu"; }, "activation: expected \"sigmoid\", \"tanh\", \"relu\" or \"softplus\""},
        BadCase{"ZeroInputStd", [](json& j) { j["input_scaling"]["std"][2] = 0.0; }, "input_scaling.std[2]: expected a positive number"},
        BadCase{"NegativeOutputStd", [](json& j) { j["output_scaling"]["std"][0] = -1.0; }, "output_scaling.std[0]: expected a positive number"},
        BadCase{"ScalingLength", [](json& j) { j["input_scaling"]["mean"].erase(0); }, "input_scaling.mean: expected 5 numbers, got 4"},
        BadCase{"MissingScaling", [](json& j) { j.erase("output_scaling"); }, "output_scaling: missing"},
        BadCase{"CalibrationOfAnotherNetwork",
                [](json& j) { j = calibrated(); j["layers"][1]["bias"][0] = j["layers"][1]["bias"][0].get<double>() + 1e-9; },
                "calibration.network_sha256: fitted for another network"},
        BadCase{"CalibrationOutputsDiffer",
                [](json& j) { j = calibrated(); j["calibration"]["outputs"] = json::array({"vx", "vy", "wz"}); },
                "calibration.outputs: fitted for outputs [\"vx\",\"vy\",\"wz\"]"},
        BadCase{"CalibrationInputsDiffer",
                [](json& j) { j = calibrated(); j["calibration"]["inputs"] = json::array({"theta", "v", "omega"}); },
                "calibration.inputs: fitted for inputs"},
        BadCase{"CalibrationNegativeVariance", [](json& j) { j = calibrated(); j["calibration"]["residual"]["b_v2"][0] = -1.0; },
                "calibration.residual.b_v2: expected variances >= 0"},
        BadCase{"CalibrationResidualMissing", [](json& j) { j = calibrated(); j["calibration"].erase("residual"); },
                "calibration.residual: missing"},
        BadCase{"CalibrationScaleWithoutPeriod", [](json& j) { j = calibrated(); j["calibration"].erase("scale_period"); },
                "calibration.scale_period: missing"},
        BadCase{"CalibrationZeroScale", [](json& j) { j = calibrated(); j["calibration"]["scale"][2] = 0.0; },
                "calibration.scale: expected positive numbers"},
        BadCase{"CalibrationUnknownKey", [](json& j) { j = calibrated(); j["calibration"]["tau"] = 1.0; },
                "calibration.tau: unknown key"},
        BadCase{"IntervalsWithoutScale",
                [](json& j) {
                  j = calibrated();
                  for (const char* k : {"scale", "scale_period", "scale_fit"}) j["calibration"].erase(k);
                },
                "calibration.intervals: given without calibration.scale"},
        BadCase{"IntervalLevelOutOfRange", [](json& j) { j = calibrated(); j["calibration"]["intervals"]["levels"][1] = 1.0; },
                "calibration.intervals.levels: expected levels in (0, 1)"},
        BadCase{"IntervalLevelsNotIncreasing",
                [](json& j) { j = calibrated(); j["calibration"]["intervals"]["levels"] = {0.95, 0.68}; },
                "calibration.intervals.levels: expected increasing levels"},
        BadCase{"IntervalRowShort", [](json& j) { j = calibrated(); j["calibration"]["intervals"]["q"][0].erase(0); },
                "calibration.intervals.q[0]: expected 3 numbers, got 2"},
        BadCase{"IntervalRowsPerLevel", [](json& j) { j = calibrated(); j["calibration"]["intervals"]["q"].erase(0); },
                "calibration.intervals.q: expected one row of 3 numbers per level (2)"},
        BadCase{"IntervalNegativeMultiple",
                [](json& j) { j = calibrated(); j["calibration"]["intervals"]["q"][1][2] = -1.0; },
                "calibration.intervals.q[1]: expected positive multiples of the std"}),
    [](const ::testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(MlpIo, MalformedJsonNamesFileAndLine) {
  const std::string dir = test::temp_dir("bad");
  test::write_text(dir + "/w.json", "{\n  \"format\": \"dropout-mpc-mlp/1\",\n  \"inputs\": [,]\n}\n");
  try {
    load_mlp(dir + "/w.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(dir + "/w.json:3:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("malformed JSON"), std::string::npos) << msg;
  }
}

TEST(MlpIo, MissingFileIsAnInputError) { EXPECT_THROW(load_mlp("/nonexistent/w.json"), InputError); }

}  // namespace
}  // namespace dmpc
