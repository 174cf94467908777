#include "dropout_mpc/plant/plant_keys.hpp"

namespace dmpc {

const BoundSchema<PlantParams>& plant_model_keys() {
  using namespace keys;
  static const BoundSchema<PlantParams> k = {
      bind<PlantParams>(positive("plant.slip_v", "0.95", "fraction of the commanded v that the plant realises"),
                        DMPC_MEMBER(slip_v)),
      bind<PlantParams>(positive("plant.slip_omega", "0.9", "fraction of the commanded omega that the plant realises"),
                        DMPC_MEMBER(slip_omega)),
      bind<PlantParams>(vec("plant.noise_std", "[0.01, 0.01, 0.02]", 3,
                            "std of the additive noise on xdot, ydot, thetadot, resampled every plant step", 0.0),
                        DMPC_MEMBER(noise_std)),
      bind<PlantParams>(vec("plant.u_limit", "[2.0, 4.0]", 2, "the plant's input saturation [m/s, rad/s]", 0.0, true),
                        DMPC_MEMBER(u_limit))};
  return k;
}

void read_plant_model(const KeyedReader& k, PlantParams& p) {
  for (const BoundKey<PlantParams>& b : plant_model_keys()) b.read(k, p);
}

}  // namespace dmpc
