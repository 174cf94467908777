#pragma once
/// @file plant_keys.hpp
/// The simulated plant's model keys, declared once and bound to PlantParams for every config that
/// reads them: the run config, generate-data's config, and the fragment that fit-plant writes
/// (`run --plant`).
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/config_keys.hpp"

namespace dmpc {

/// plant.slip_v, plant.slip_omega, plant.noise_std, plant.u_limit, plant.time_constant,
/// plant.delay, in the reference's order.
const BoundSchema<PlantParams>& plant_model_keys();
/// Reads those keys into p (their types and ranges from the declarations).
void read_plant_model(const KeyedReader& k, PlantParams& p);
/// The checks that relate two keys (p.dt set): the delay a whole number of plant steps.
void check_plant_model(const ConfigReader& r, const PlantParams& p);

}  // namespace dmpc
