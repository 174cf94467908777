#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/experiment/config_keys.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/plant/plant_keys.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

using nlohmann::json;

// The dotted names of a document's leaves (scalars and arrays).
void leaves(const json& j, const std::string& prefix, std::set<std::string>& out) {
  if (!j.is_object()) {
    out.insert(prefix);
    return;
  }
  for (const auto& [k, v] : j.items()) leaves(v, prefix.empty() ? k : prefix + "." + k, out);
}

// docs/config.md is the output of `config --list --markdown`: the reference cannot drift from the
// declarations. (Regenerate it with: ./build/dropout_mpc config --list --markdown > docs/config.md)
TEST(ConfigKeys, DocsConfigMdIsTheGeneratedReference) {
  const auto r = test::run_dmpc("config --list --markdown");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(test::slurp(test::source_dir() + "/docs/config.md"), r.output)
      << "docs/config.md is stale: ./build/dropout_mpc config --list --markdown > docs/config.md";
  const auto t = test::run_dmpc("config --list");
  ASSERT_EQ(t.exit_code, 0) << t.output;
  for (const auto& k : config_keys()) EXPECT_NE(t.output.find(k.key + "\n"), std::string::npos) << k.key;
}

// Every key that a run accepts is declared, and every declared key is one that a run accepts and
// writes into its resolved config.json.
TEST(ConfigKeys, TheDeclaredKeysAreExactlyTheKeysOfTheResolvedConfig) {
  const std::string dir = test::temp_dir("config_keys");
  const auto r = test::run_dmpc("run --config configs/parking.json --out " + dir + "/run --set scenario.max_time=0.2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::set<std::string> written, declared;
  leaves(json::parse(test::slurp(dir + "/run/config.json")), "", written);
  for (const auto& k : config_keys()) {
    EXPECT_TRUE(declared.insert(k.key).second) << k.key << " declared twice";
    EXPECT_FALSE(k.meaning.empty()) << k.key;
    json parsed;
    EXPECT_NO_THROW(parsed = json::parse(k.def)) << k.key;
  }
  EXPECT_EQ(written, declared);
  std::set<std::string> defaults;
  leaves(run_defaults(), "", defaults);
  EXPECT_EQ(defaults, declared);
}

// Values just outside a key's declared type and range.
std::vector<std::string> bad_values(const ConfigKey& k) {
  std::vector<std::string> bad;
  auto num = [](double x) {
    std::ostringstream o;
    o.precision(17);
    o << x;
    return o.str();
  };
  const bool lo = std::isfinite(k.lo) && k.lo > -1e15, hi = std::isfinite(k.hi) && k.hi < 1e15;
  using Kd = ConfigKey::Kind;
  if (k.kind == Kd::Number || k.kind == Kd::Integer) {
    const double step = k.kind == Kd::Integer ? 1.0 : 1e-3;
    if (lo) bad.push_back(num(k.lo_open ? k.lo : k.lo - step));
    if (hi) bad.push_back(num(k.hi_open ? k.hi : k.hi + step));
    if (k.kind == Kd::Integer) bad.push_back(num((lo ? k.lo : 0.0) + 0.5));
  } else if (k.kind == Kd::Vector) {
    std::string v = "[";
    for (int i = 0; i < k.n; ++i)
      v += std::string(i ? "," : "") + (lo && i == 0 ? num(k.lo_open ? k.lo : k.lo - 1) : "0.5");
    if (lo) bad.push_back(v + "]");
    bad.push_back("[1]");  // wrong length (every vector has 2 or 3 elements)
  } else if (k.kind == Kd::Choice || k.kind == Kd::Names) {
    bad.push_back(k.kind == Kd::Names ? "[\"bogus\"]" : "bogus");
  } else if (k.kind == Kd::String && k.non_empty) {
    bad.push_back("\"\"");
  } else if (k.kind == Kd::IntegerList) {
    bad.push_back("[" + num(lo ? k.lo - 1 : -1) + "]");
  } else if (k.kind == Kd::Strings) {
    bad.push_back("[]");
    bad.push_back("[1]");
  }
  return bad;
}

// Every value of bad_values for every key of a schema is refused by `parse` (key=value) with one
// line naming the key; returns how many were checked.
int expect_refused(const ConfigSchema& schema, const std::function<void(const std::string&)>& parse) {
  int checked = 0;
  for (const auto& k : schema) {
    for (const auto& v : bad_values(k)) {
      EXPECT_THROW(
          {
            try {
              parse(k.key + "=" + v);
            } catch (const InputError& e) {
              const std::string what = e.what();
              EXPECT_NE(what.find(k.key), std::string::npos) << k.key << "=" << v << ": " << what;
              EXPECT_EQ(what.find('\n'), std::string::npos) << what;
              throw;
            }
          },
          InputError)
          << k.key << "=" << v << " was accepted";
      ++checked;
    }
  }
  return checked;
}

// A value just outside each declared range is refused with one line naming the key: the parser
// reads every key with the range that the reference states.
TEST(ConfigKeys, AValueOutsideEachDeclaredRangeIsRefusedNamingTheKey) {
  EXPECT_GT(expect_refused(config_keys(), [](const std::string& o) { load_experiment_config("", {o}); }), 60);
}

// The same for train's and generate-data's configs, whose keys are declared beside their parsers.
TEST(ConfigKeys, TrainAndGenerateDataReadEveryKeyWithItsDeclaredRange) {
  EXPECT_GT(expect_refused(train_config_keys(),
                           [](const std::string& o) {
                             json doc = train_defaults();
                             apply_override(doc, train_defaults(), o);
                             train_options_from_json(doc, "t.json");
                           }),
            20);
  EXPECT_GT(expect_refused(datagen_config_keys(),
                           [](const std::string& o) {
                             json doc = datagen_defaults();
                             doc["examples"] = {{"random_walk", 5}, {"teleop", 5}};  // fast, should one be accepted
                             apply_override(doc, datagen_defaults(), o);
                             generate_data(doc, "d.json", nullptr);
                           }),
            30);
  // Each schema's defaults document has exactly its declared keys, each declared once.
  for (const ConfigSchema* schema : {&train_config_keys(), &datagen_config_keys()}) {
    std::set<std::string> declared, defaults;
    for (const auto& k : *schema) {
      EXPECT_TRUE(declared.insert(k.key).second) << k.key << " declared twice";
      EXPECT_FALSE(k.meaning.empty()) << k.key;
    }
    leaves(defaults_of(*schema), "", defaults);
    EXPECT_EQ(defaults, declared);
  }
  // The negative control: inside the ranges, accepted.
  json doc = train_defaults();
  apply_override(doc, train_defaults(), "test_fraction=0.999");
  EXPECT_NO_THROW(train_options_from_json(doc, "t.json"));
  apply_override(doc, train_defaults(), "dropout.sites=[0, 1]");
  EXPECT_EQ(train_options_from_json(doc, "t.json").dropout_sites, (std::vector<int>{0, 1}));
}

// The sweep file's declared keys are the ones load_sweep_spec accepts: a file with every one of them
// parses, and one more key is refused naming it.
TEST(ConfigKeys, TheSweepFileAcceptsExactlyItsDeclaredKeys) {
  const std::string dir = test::temp_dir("sweep_keys");
  std::filesystem::create_directories(dir);
  json f = {
      {"scenarios", {"configs/parking.json", {{"config", "configs/point_goal.json"}, {"set", {{"ensemble.M", 5}}}}}},
      {"grid", {{"ensemble.lambda", {0.5, 0.7}}}},
      {"seeds", "0-2"},
      {"set", {"scenario.max_time=1"}},
      {"out", dir + "/out"},
      {"jobs", 2}};
  std::set<std::string> given, declared;
  for (const auto& [k, v] : f.items()) given.insert(k);
  for (const auto& k : sweep_file_keys()) declared.insert(k.key);
  EXPECT_EQ(given, declared);
  test::write_text(dir + "/s.json", f.dump());
  const SweepSpec s = load_sweep_spec(dir + "/s.json");
  EXPECT_EQ(s.seeds, (std::vector<long long>{0, 1, 2}));
  EXPECT_EQ(s.jobs, 2);
  f["repeats"] = 3;
  test::write_text(dir + "/bad.json", f.dump());
  try {
    load_sweep_spec(dir + "/bad.json");
    ADD_FAILURE() << "an undeclared key was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/bad.json: repeats: unknown key");
  }
}

// The negative control: a declared range that the parser did not check would be caught. A key
// whose declaration says > 0 accepts 1e-9 (inside) and refuses 0 (outside).
TEST(ConfigKeys, ValuesInsideTheDeclaredRangeAreAccepted) {
  EXPECT_NO_THROW(load_experiment_config("", {"scenario.tolerance=1e-9"}));
  EXPECT_THROW(load_experiment_config("", {"scenario.tolerance=0"}), InputError);
  EXPECT_NO_THROW(load_experiment_config("", {"mpc.horizon=1000"}));
  EXPECT_THROW(load_experiment_config("", {"mpc.horizon=1001"}), InputError);
  EXPECT_EQ(type_text(config_key("mpc.solver.box_ddp.accept")), "number in (0, 1)");
  EXPECT_EQ(type_text(config_key("ensemble.dropout_p")), "number in [0, 1), or null");
  EXPECT_EQ(type_text(config_key("mpc.horizon")), "integer 1 to 1000");
  EXPECT_THROW(config_key("mpc.no_such_key"), std::logic_error);
}

}  // namespace
}  // namespace dmpc

namespace dmpc {
namespace {

// One declaration per key, bound to its member: the settings structs' own defaults are the
// declared ones, so a library user who builds an ExperimentConfig, MpcSettings or PlantParams by
// hand gets what `run` gets from an empty config.
TEST(ConfigKeys, EveryBoundKeysStructDefaultIsItsDeclaredDefault) {
  const ExperimentConfig parsed = experiment_config_from_json(run_defaults(), "(defaults)");
  const ExperimentConfig constructed;
  std::vector<std::string> differ;
  std::size_t bound = 0;
  for (const BoundKey<ExperimentConfig>& b : bound_config_keys()) {
    if (!b.read) continue;
    ++bound;
    ASSERT_TRUE(b.same) << b.key.key;
    if (!b.same(parsed, constructed)) differ.push_back(b.key.key);
  }
  EXPECT_EQ(differ, std::vector<std::string>{});
  EXPECT_GE(bound, 60u);
  // The same for the plant model's keys on their own struct, and the negative control: a changed
  // default is caught.
  for (const BoundKey<PlantParams>& b : plant_model_keys()) {
    PlantParams p;
    const ConfigReader r(run_defaults(), "(defaults)");
    b.read(KeyedReader(r, config_keys()), p);
    EXPECT_TRUE(b.same(p, PlantParams{})) << b.key.key;
    p.slip_v = 0.5;
    p.noise_std[2] = 0.5;
    p.u_limit[0] = 9.0;
    p.slip_omega = 0.1;
    p.time_constant[1] = 0.2;
    p.delay = 0.03;
    p.omega_bias = -0.05;
    EXPECT_FALSE(b.same(p, PlantParams{})) << b.key.key;
  }
}

// Every key is read through its one binding: a value set in the document arrives in the member.
TEST(ConfigKeys, EachBindingFillsTheMemberItNames) {
  json doc = run_defaults();
  doc["mpc"]["solver"]["slsqp"]["maxeval"] = 77;
  doc["mpc"]["solver"]["method"] = "slsqp";
  doc["mpc"]["solver"]["slsqp"]["blocking"]["free"] = 4;
  doc["mpc"]["integrator"] = "rk4";
  doc["mpc"]["solver"]["box_ddp"]["hessian"] = "gauss_newton";
  doc["plant"]["slip_omega"] = 0.8;
  doc["ensemble"]["cautious_k"] = 3.0;
  doc["mpc"]["initial_guess"] = {0.2, -0.1};
  const ExperimentConfig c = experiment_config_from_json(doc, "(test)");
  EXPECT_EQ(c.mpc.solver.slsqp.maxeval, 77);
  EXPECT_EQ(c.mpc.solver.method, SolverMethod::Slsqp);
  EXPECT_EQ(c.mpc.solver.slsqp.blocking.free, 4);
  EXPECT_EQ(c.mpc.integrator, Integrator::RK4);
  EXPECT_EQ(c.mpc.solver.box_ddp.hessian, BoxDdpOptions::Hessian::GaussNewton);
  EXPECT_EQ(c.plant.slip_omega, 0.8);
  EXPECT_EQ(c.ensemble.cautious_k, 3.0);
  EXPECT_EQ(c.ensemble.initial_guess, Vec2(0.2, -0.1));
  // Each enum's choices are its one table of names.
  EXPECT_EQ(config_key("mpc.solver.method").choices, (std::vector<std::string>{"box_ddp", "slsqp"}));
  EXPECT_EQ(config_key("mpc.integrator").choices, (std::vector<std::string>{"euler", "rk4"}));
  EXPECT_EQ(config_key("ensemble.warm_start").choices, (std::vector<std::string>{"own", "full_network", "feedback"}));
}

}  // namespace
}  // namespace dmpc

namespace dmpc {
namespace {

// An object override merges into the config's object (issue 47): `--set plant={"radius": 1}`
// keeps the config's robot and slips, as `run --plant` does; a wrong key inside it is named.
TEST(ConfigOverrides, AnObjectValueMergesKeyByKey) {
  const std::string path = test::source_dir() + "/configs/warthog_parking.json";
  const ExperimentConfig base = load_experiment_config(path, {});
  const ExperimentConfig c = load_experiment_config(path, {"plant={\"radius\": 1.0}"});
  EXPECT_EQ(c.resolved["plant"]["radius"], 1.0);
  EXPECT_EQ(c.robot, "warthog");
  EXPECT_EQ(c.plant.slip_omega, base.plant.slip_omega);
  EXPECT_EQ(c.resolved["plant"]["noise_std"], base.resolved["plant"]["noise_std"]);
  try {
    load_experiment_config(path, {"plant={\"radiuss\": 1.0}"}, "overrides");
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("overrides: plant.radiuss: unknown key"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace dmpc
