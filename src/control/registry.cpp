// The controllers a config can name: each one's factory (src/control/<name>.cpp) and traits.
#include <stdexcept>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/util/error.hpp"

namespace dmpc {

std::unique_ptr<Controller> make_neural_mpc(const ControllerContext&);
std::unique_ptr<Controller> make_dropout_mpc(const ControllerContext&);
std::unique_ptr<Controller> make_oracle_mpc(const ControllerContext&);
std::unique_ptr<Controller> make_cautious_dropout_mpc(const ControllerContext&);
std::unique_ptr<Controller> make_scenario_mpc(const ControllerContext&);
std::unique_ptr<Controller> make_mean_vote_mpc(const ControllerContext&);

const std::vector<ControllerSpec>& controller_registry() {
  // traits: solves_members, audited, calibrates, on_plant_model, split_votes, solve_name, slsqp_own_solve
  static const std::vector<ControllerSpec> r = {
      {"neural_mpc", {false, true, true, false, false, "nn"}, make_neural_mpc},
      {"dropout_mpc", {true, true, true, false, true, "nn"}, make_dropout_mpc},
      {"oracle_mpc", {false, false, false, true, false, "plant"}, make_oracle_mpc},
      {"cautious_dropout_mpc", {true, true, false, false, false, "nn"}, make_cautious_dropout_mpc},
      {"scenario_mpc", {false, false, false, false, false, "scenario", true}, make_scenario_mpc},
      {"mean_vote_mpc", {true, true, false, false, false, "nn"}, make_mean_vote_mpc},
  };
  return r;
}

bool ControllerContext::velocity_state() const { return KinematicsMap::velocity_state(mlp, "the weights file"); }

std::vector<std::string> controller_names() {
  std::vector<std::string> n;
  for (const ControllerSpec& s : controller_registry()) n.push_back(s.name);
  return n;
}

const ControllerSpec& controller_spec(const std::string& name) {
  std::string known;
  for (const ControllerSpec& s : controller_registry()) {
    if (s.name == name) return s;
    known += (known.empty() ? "" : ", ") + s.name;
  }
  throw InputError("not a controller: " + name + " (known: " + known + ")");
}

}  // namespace dmpc
