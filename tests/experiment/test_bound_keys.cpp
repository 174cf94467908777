// train's, generate-data's and the sweep file's keys are bound to the members they fill, as the
// run config's are: the structs' own defaults are the declared ones, and each binding fills its
// member. And an unknown key is answered with the nearest declared one.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

// The keys whose member differs between a and b (bound keys only).
template <class T>
std::vector<std::string> differing(const BoundSchema<T>& bound, const T& a, const T& b,
                                   std::size_t* n_bound = nullptr) {
  std::vector<std::string> d;
  std::size_t n = 0;
  for (const BoundKey<T>& k : bound) {
    if (!k.read) continue;
    ++n;
    EXPECT_TRUE(k.same) << k.key.key;
    if (k.same && !k.same(a, b)) d.push_back(k.key.key);
  }
  if (n_bound) *n_bound = n;
  return d;
}

TEST(BoundKeys, TrainAndDatagenStructDefaultsAreTheDeclaredDefaults) {
  std::size_t n = 0;
  EXPECT_EQ(differing(train_bound_keys(), train_options_from_json(train_defaults(), "t"), TrainOptions{}, &n),
            std::vector<std::string>{});
  EXPECT_GE(n, 14u);
  EXPECT_EQ(differing(datagen_bound_keys(), datagen_options_from_json(datagen_defaults(), "d"), DatagenOptions{}, &n),
            std::vector<std::string>{});
  EXPECT_GE(n, 19u);
  // The negative control: a member that differs is caught, by its key.
  TrainOptions t;
  t.frame = OutputFrame::Body;
  t.hidden = {30, 30};
  EXPECT_EQ(differing(train_bound_keys(), TrainOptions{}, t), (std::vector<std::string>{"hidden", "frame"}));
  DatagenOptions g;
  g.teleop_accel[1] = 3.0;
  g.plant.slip_omega = 0.5;
  EXPECT_EQ(differing(datagen_bound_keys(), DatagenOptions{}, g),
            (std::vector<std::string>{"plant.slip_omega", "teleop.accel"}));
}

TEST(BoundKeys, EachTrainAndDatagenBindingFillsItsMember) {
  json doc = train_defaults();
  for (const char* o : {"split=time", "frame=body", "inputs=[\"v\", \"omega\"]", "activation=relu", "hidden=[8, 4]",
                        "epochs=7", "seed=12"})
    apply_override(doc, train_defaults(), o);
  const TrainOptions t = train_options_from_json(doc, "t");
  EXPECT_EQ(t.split, TrainOptions::SplitKind::Time);
  EXPECT_EQ(t.frame, OutputFrame::Body);
  EXPECT_EQ(t.inputs, (std::vector<std::string>{"v", "omega"}));
  EXPECT_EQ(t.activation, Activation::Relu);
  EXPECT_EQ(t.hidden, (std::vector<int>{8, 4}));
  EXPECT_EQ(t.epochs, 7);
  EXPECT_EQ(t.seed, 12u);
  json d = datagen_defaults();
  apply_override(d, datagen_defaults(), "rate_hz=20");
  apply_override(d, datagen_defaults(), "plant.u_limit=[1.0, 2.0]");
  apply_override(d, datagen_defaults(), "examples.teleop=9");
  const DatagenOptions g = datagen_options_from_json(d, "d");
  EXPECT_DOUBLE_EQ(g.plant.dt, 0.05);
  EXPECT_EQ(g.plant.u_limit[1], 2.0);
  EXPECT_EQ(g.examples_teleop, 9);
}

// A sweep file that sets only scenarios gets the struct's defaults, which are the declared ones.
TEST(BoundKeys, ASweepFileLeavesTheDeclaredDefaults) {
  const std::string dir = test::temp_dir("bound_sweep");
  std::filesystem::create_directories(dir);
  test::write_text(dir + "/s.json", R"({"scenarios": ["configs/parking.json"]})");
  const SweepSpec s = load_sweep_spec(dir + "/s.json");
  EXPECT_EQ(s.out, json::parse(find_key(sweep_file_keys(), "out").def).get<std::string>());
  EXPECT_EQ(s.jobs, json::parse(find_key(sweep_file_keys(), "jobs").def).get<int>());
  EXPECT_EQ(s.seeds, std::vector<long long>{0});
  EXPECT_TRUE(s.grid.empty());
  test::write_text(dir + "/t.json", R"({"scenarios": ["configs/parking.json"], "sedes": [1]})");
  try {
    load_sweep_spec(dir + "/t.json");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/t.json: sedes: unknown key (did you mean 'seeds'?)");
  }
}

TEST(BoundKeys, AnUnknownKeyNamesTheNearestDeclaredOne) {
  EXPECT_EQ(closest_name("horizn", {"horizon", "dt", "Q"}), "horizon");
  EXPECT_EQ(closest_name("hroizon", {"horizon", "dt"}), "horizon");  // a swap is one edit
  EXPECT_EQ(closest_name("banana", {"horizon", "dt"}), "");
  EXPECT_EQ(closest_name("M", {"N", "Q", "R"}), "");  // a tie names none
  EXPECT_EQ(closest_name("mm", {"M", "dt"}), "");     // two edits on a short name is too far
  auto message = [](const std::vector<std::string>& sets) {
    try {
      load_experiment_config("", sets);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message({"mpc.horizn=5"}), "--set: mpc.horizn: unknown key (did you mean 'mpc.horizon'?)");
  EXPECT_EQ(message({"ensembel.M=5"}), "--set: ensembel: unknown key (did you mean 'ensemble'?)");
  EXPECT_EQ(message({"mpc.zzz=5"}), "--set: mpc.zzz: unknown key");
  const std::string dir = test::temp_dir("bound_unknown");
  std::filesystem::create_directories(dir);
  test::write_text(dir + "/c.json", R"({"mpc": {"solver": {"metod": "slsqp"}}})");
  try {
    load_experiment_config(dir + "/c.json", {});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              dir + "/c.json: mpc.solver.metod: unknown key (did you mean 'mpc.solver.method'?)");
  }
}

}  // namespace
}  // namespace dmpc
