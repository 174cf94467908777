#include "dropout_mpc/plant/plant_keys.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/csv.hpp"

namespace dmpc {

const BoundSchema<PlantParams>& plant_model_keys() {
  using namespace keys;
  static const BoundSchema<PlantParams> k = {
      bind<PlantParams>(positive("plant.slip_v", "0.95", "fraction of the commanded v that the plant realises"),
                        DMPC_MEMBER(slip_v)),
      bind<PlantParams>(positive("plant.slip_omega", "0.9", "fraction of the commanded omega that the plant realises"),
                        DMPC_MEMBER(slip_omega)),
      bind<PlantParams>(added_later(number("plant.omega_bias", "0.0", -INFINITY, false,
                                           "[rad/s] a yaw rate the plant adds whatever the command (a skid-steer's "
                                           "turn asymmetry; fit-plant's bias plant)")),
                        DMPC_MEMBER(omega_bias)),
      bind<PlantParams>(vec("plant.noise_std", "[0.01, 0.01, 0.02]", 3,
                            "std of the additive noise on xdot, ydot, thetadot, resampled every plant step", 0.0),
                        DMPC_MEMBER(noise_std)),
      bind<PlantParams>(vec("plant.u_limit", "[2.0, 4.0]", 2, "the plant's input saturation [m/s, rad/s]", 0.0, true),
                        DMPC_MEMBER(u_limit)),
      bind<PlantParams>(added_later(vec("plant.time_constant", "[0.0, 0.0]", 2,
                                        "[s] the actuators' first-order lag per channel (v, omega) after the "
                                        "saturation (0: none)",
                                        0.0)),
                        DMPC_MEMBER(time_constant)),
      bind<PlantParams>(added_later(nonnegative("plant.delay", "0.0",
                                                "[s] the actuators' pure delay before the lag: a whole number of "
                                                "plant steps (0: none)")),
                        DMPC_MEMBER(delay))};
  return k;
}

void read_plant_model(const KeyedReader& k, PlantParams& p) {
  for (const BoundKey<PlantParams>& b : plant_model_keys()) b.read(k, p);
}

void check_plant_model(const ConfigReader& r, const PlantParams& p) {
  const double steps = p.delay / p.dt;
  if (std::abs(steps - std::round(steps)) > 1e-9 * std::max(1.0, steps))
    r.fail("plant.delay", "expected a whole number of plant steps (" + format_double(p.dt) + " s each), got " +
                              format_double(p.delay) + " s");
}

}  // namespace dmpc
