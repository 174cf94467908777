#include "dropout_mpc/plant/plant_keys.hpp"

namespace dmpc {

std::vector<ConfigKey> plant_model_keys() {
  using namespace keys;
  return {positive("plant.slip_v", "0.95", "fraction of the commanded v that the plant realises"),
          positive("plant.slip_omega", "0.9", "fraction of the commanded omega that the plant realises"),
          vec("plant.noise_std", "[0.01, 0.01, 0.02]", 3,
              "std of the additive noise on xdot, ydot, thetadot, resampled every plant step", 0.0),
          vec("plant.u_limit", "[2.0, 4.0]", 2, "the plant's input saturation [m/s, rad/s]", 0.0, true)};
}

void read_plant_model(const KeyedReader& k, PlantParams& p) {
  p.slip_v = k.number("plant.slip_v");
  p.slip_omega = k.number("plant.slip_omega");
  p.noise_std = k.vector("plant.noise_std");
  p.u_limit = k.vector("plant.u_limit");
}

}  // namespace dmpc
