#include "dropout_mpc/data/datagen.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/plant/plant_keys.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/config_keys.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

using nlohmann::json;

namespace {

using D = DatagenOptions;

// The one table of generate-data's keys, each bound to its DatagenOptions member.
BoundSchema<D> build_datagen_keys() {
  using namespace keys;
  BoundSchema<D> v;
  auto add = [&](ConfigKey k, auto get) { v.push_back(bind<D>(std::move(k), get)); };
  add(integer("seed", "0", 0, static_cast<double>(INT64_MAX), "seed of every episode (episode e draws from (seed, e))"),
      DMPC_MEMBER(seed));
  add(positive("rate_hz", "53.0", "[Hz] the logging rate (the paper's 53 Hz); the plant steps at 1 / rate_hz"),
      DMPC_MEMBER(rate_hz));
  for (const BoundKey<PlantParams>& p : plant_model_keys())  // declared once, with the run config's
    v.push_back(keys::nested<D>(p, DMPC_MEMBER(plant)));
  add(vec("workspace.x", "[-1.0, 2.0]", 2, "[m] the x range that episodes start in and keep to; min < max"),
      DMPC_MEMBER(workspace_x));
  add(vec("workspace.y", "[-1.0, 3.0]", 2, "[m] the y range; min < max"), DMPC_MEMBER(workspace_y));
  add(nonnegative("workspace.margin", "0.5", "[m] how far beyond the workspace an episode may go before it ends"),
      DMPC_MEMBER(workspace_margin));
  add(positive("inputs.v_max", "1.2", "[m/s] the largest commanded |v|"), DMPC_MEMBER(v_max));
  add(positive("inputs.omega_max", "2.0", "[rad/s] the largest commanded |omega|"), DMPC_MEMBER(omega_max));
  add(positive("episode_seconds", "8.0", "[s] the length of an episode (at least two samples)"),
      DMPC_MEMBER(episode_seconds));
  add(integer("examples.random_walk", "22000", 0, 100000000, "examples from random-walk command episodes"),
      DMPC_MEMBER(examples_random_walk));
  add(integer("examples.teleop", "22000", 0, 100000000,
              "examples from teleoperation-like episodes (ramps to drive, reverse, arc, turn, stop); the two "
              "counts may not both be 0"),
      DMPC_MEMBER(examples_teleop));
  add(integer("previous_rates", "0", 0, 1,
              "1: each example also gets the body rates of the step before (a velocity-state model's v_b, omega_b, "
              "as `dataset --previous-rates` gives them; unknown at an episode's first step) and its step dt"),
      DMPC_MEMBER(previous_rates));
  add(vec("pose_noise_std", "[0.0, 0.0, 0.0]", 3, "std of the noise on the logged poses (x, y, theta)", 0.0),
      DMPC_MEMBER(pose_noise_std));
  add(vec("random_walk.step_std", "[0.08, 0.2]", 2, "std of the random walk's command steps (v, omega) per sample",
          0.0),
      DMPC_MEMBER(random_walk_step_std));
  add(number("random_walk.jump_probability", "0.01", 0.0, false, "per sample: the command jumps to a new random one",
             1.0),
      DMPC_MEMBER(random_walk_jump_probability));
  add(vec("teleop.segment_seconds", "[0.5, 2.5]", 2, "[s] a teleop segment's length range; min <= max", 0.0, true),
      DMPC_MEMBER(teleop_segment_seconds));
  add(vec("teleop.accel", "[1.5, 4.0]", 2, "the operator's ramp rates towards a target (v [m/s^2], omega [rad/s^2])",
          0.0, true),
      DMPC_MEMBER(teleop_accel));
  return v;
}

}  // namespace

const BoundSchema<DatagenOptions>& datagen_bound_keys() {
  static const BoundSchema<DatagenOptions> b = build_datagen_keys();
  return b;
}

const ConfigSchema& datagen_config_keys() {
  static const ConfigSchema k = declarations(datagen_bound_keys());
  return k;
}

DatagenOptions datagen_options_from_json(const json& config, const std::string& origin) {
  const ConfigReader r(config, origin);
  const KeyedReader k(r, datagen_config_keys());  // types and ranges as declared above
  DatagenOptions o;
  for (const BoundKey<DatagenOptions>& b : datagen_bound_keys()) b.read(k, o);
  o.plant.dt = 1.0 / o.rate_hz;
  check_plant_model(r, o.plant);
  if (!(o.workspace_x[0] < o.workspace_x[1])) r.fail("workspace.x", "expected [min, max] with min < max");
  if (!(o.workspace_y[0] < o.workspace_y[1])) r.fail("workspace.y", "expected [min, max] with min < max");
  if (o.episode_seconds < 2 * o.plant.dt) r.fail("episode_seconds", "expected at least two samples per episode");
  if (!(o.teleop_segment_seconds[0] <= o.teleop_segment_seconds[1]))
    r.fail("teleop.segment_seconds", "expected [min, max] with min <= max");
  if (o.examples_random_walk + o.examples_teleop == 0) r.fail("examples", "expected at least one example");
  return o;
}

const json& datagen_defaults() {
  static const json d = defaults_of(datagen_config_keys());
  return d;
}

namespace {

struct Gen {
  double h;
  PlantParams plant;
  double x_lo, x_hi, y_lo, y_hi;
  double v_max, w_max;
  double episode_s;
  Eigen::Vector3d pose_noise;
  Eigen::Vector2d rw_step;
  double rw_jump;
  double seg_lo, seg_hi;
  Eigen::Vector2d accel;
  bool previous_rates = false;
};

// A teleoperation mode: a target command that the operator ramps towards.
Vec2 teleop_target(Rng& rng, double v_max, double w_max) {
  switch (rng.below(7)) {
    case 0:
      return Vec2(rng.uniform(0.2, 1.0) * v_max, 0.0);  // drive forward
    case 1:
      return Vec2(-rng.uniform(0.2, 1.0) * v_max, 0.0);  // reverse
    case 2:
      return Vec2(rng.uniform(0.1, 1.0) * v_max, rng.uniform(-1.0, 1.0) * w_max);  // arc forward
    case 3:
      return Vec2(-rng.uniform(0.1, 1.0) * v_max, rng.uniform(-1.0, 1.0) * w_max);  // arc backward
    case 4:
      return Vec2(0.0, rng.uniform(-1.0, 1.0) * w_max);  // turn in place
    case 5:
      return Vec2(0.0, 0.0);  // stop
    default:
      return Vec2(rng.uniform(-1.0, 1.0) * v_max, rng.uniform(-1.0, 1.0) * w_max);  // anything
  }
}

// Runs one episode of the given kind; returns its examples.
void episode(const Gen& g, bool teleop, std::uint64_t seed, std::uint64_t index, std::vector<Example>& out) {
  Rng rng(seed, static_cast<std::uint64_t>(Stream::DataGen), index, teleop ? 1 : 0);
  PlantParams plant = g.plant;
  plant.seed = splitmix64(seed ^ (index * 2 + (teleop ? 1 : 0)));
  Vec3 x(rng.uniform(g.x_lo, g.x_hi), rng.uniform(g.y_lo, g.y_hi), rng.uniform(-M_PI, M_PI));
  Plant sim(plant, x);  // at rest: with actuator dynamics, the first command takes time to act
  Vec2 u(rng.uniform(-g.v_max, g.v_max) * (teleop ? 0.0 : 1.0), rng.uniform(-g.w_max, g.w_max) * (teleop ? 0.0 : 1.0));
  Vec2 target = teleop_target(rng, g.v_max, g.w_max);
  double seg_left = rng.uniform(g.seg_lo, g.seg_hi);
  const Vec2 lim(g.v_max, g.w_max);
  std::vector<PoseSample> log;
  const int steps = static_cast<int>(std::floor(g.episode_s / g.h));
  for (int k = 0; k <= steps; ++k) {
    // Log the (optionally noisy, EKF-like) pose and the command about to be held.
    PoseSample s{k * g.h, x[0], x[1], x[2], u[0], u[1]};
    s.x += g.pose_noise[0] * rng.normal();
    s.y += g.pose_noise[1] * rng.normal();
    s.theta += g.pose_noise[2] * rng.normal();
    log.push_back(s);
    const bool outside = x[0] < g.x_lo || x[0] > g.x_hi || x[1] < g.y_lo || x[1] > g.y_hi;
    if (outside || k == steps) break;
    sim.advance(u, static_cast<std::uint64_t>(k), 1);
    x = sim.state();
    // Next command.
    if (teleop) {
      seg_left -= g.h;
      if (seg_left <= 0) {
        target = teleop_target(rng, g.v_max, g.w_max);
        seg_left = rng.uniform(g.seg_lo, g.seg_hi);
      }
      for (int i = 0; i < 2; ++i) u[i] += std::clamp(target[i] - u[i], -g.accel[i] * g.h, g.accel[i] * g.h);
    } else if (rng.uniform() < g.rw_jump) {
      u = Vec2(rng.uniform(-g.v_max, g.v_max), rng.uniform(-g.w_max, g.w_max));
    } else {
      u = (u + Vec2(g.rw_step[0] * rng.normal(), g.rw_step[1] * rng.normal())).cwiseMax(-lim).cwiseMin(lim);
    }
  }
  difference_quotients(log, 1.5 * g.h, out, g.previous_rates);
}

}  // namespace

std::vector<Example> generate_data(const json& config, const std::string& origin, DatagenSummary* summary) {
  const DatagenOptions o = datagen_options_from_json(config, origin);
  Gen g;
  g.h = o.plant.dt;
  g.plant = o.plant;
  g.x_lo = o.workspace_x[0] - o.workspace_margin;
  g.x_hi = o.workspace_x[1] + o.workspace_margin;
  g.y_lo = o.workspace_y[0] - o.workspace_margin;
  g.y_hi = o.workspace_y[1] + o.workspace_margin;
  g.v_max = o.v_max;
  g.w_max = o.omega_max;
  g.episode_s = o.episode_seconds;
  g.pose_noise = o.pose_noise_std;
  g.previous_rates = o.previous_rates != 0;
  g.rw_step = o.random_walk_step_std;
  g.rw_jump = o.random_walk_jump_probability;
  g.seg_lo = o.teleop_segment_seconds[0];
  g.seg_hi = o.teleop_segment_seconds[1];
  g.accel = o.teleop_accel;
  const std::uint64_t seed = o.seed;
  const long long n_rw = o.examples_random_walk;
  const long long n_tel = o.examples_teleop;

  std::vector<Example> all;
  DatagenSummary sum;
  for (int kind = 0; kind < 2; ++kind) {
    const bool teleop = kind == 1;
    const std::size_t want = static_cast<std::size_t>(teleop ? n_tel : n_rw);
    std::vector<Example> part;
    for (std::uint64_t ep = 0; part.size() < want; ++ep) {
      throw_if_interrupted();
      episode(g, teleop, seed, ep, part);
      ++sum.episodes;
    }
    part.resize(want);
    (teleop ? sum.teleop : sum.random_walk) = part.size();
    all.insert(all.end(), part.begin(), part.end());
  }
  if (summary) *summary = sum;
  return all;
}

}  // namespace dmpc
