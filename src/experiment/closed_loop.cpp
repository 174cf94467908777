#include "dropout_mpc/experiment/closed_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>

#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/interrupt.hpp"

namespace dmpc {

PlantContact advance_plant_period(Plant& plant, const ExperimentConfig& cfg, long long step, const Vec2& u) {
  PlantContact contact;
  plant.advance(u, static_cast<std::uint64_t>(step) * cfg.plant_steps_per_period, cfg.plant_steps_per_period,
                cfg.plant_radius, cfg.obstacles, contact);
  return contact;
}

LoopResult run_closed_loop(const ExperimentConfig& cfg, Controller& ctrl, const UncertaintyReport& ureport,
                           const std::vector<LoopObserver*>& observers,
                           const std::function<void(long long step, double t, double dist, double ms)>& progress) {
  LoopResult res;
  Plant plant(cfg.plant, cfg.start);
  Vec3 x = cfg.start;
  const long long max_steps = static_cast<long long>(std::floor(cfg.max_time / cfg.period + 1e-9));
  long long step = 0;
  double min_clearance = clearance(x.head<2>(), cfg.plant_radius, cfg.obstacles);
  std::deque<NextStatePrediction> pending;  // made, not yet of the next state (control.delay)
  for (step = 0;; ++step) {
    const double t = static_cast<double>(step) * cfg.period;
    for (LoopObserver* o : observers) o->on_state(step, t, x);
    const double dist = pose_difference(x, cfg.goal).norm();
    if (dist <= cfg.tolerance) {
      res.reached = true;
      res.time_to_goal = t;
      break;
    }
    if (step >= max_steps) break;
    throw_if_interrupted();
    const bool keep = std::find(cfg.horizon_steps.begin(), cfg.horizon_steps.end(), step) != cfg.horizon_steps.end();
    const auto t0 = std::chrono::steady_clock::now();
    const StepOutcome out = ctrl.step(step, x, keep);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    res.step_ms.push_back(ms);
    StepRecord r;
    r.step = step;
    r.t = t;
    r.x = x;
    r.out = &out;
    // The prediction of x_{k+1}: this step's, or the one made control.delay periods before.
    pending.push_back({out.mean, out.std, Vec3::Constant(NAN), out.u, out.mean_velocity, out.std_velocity});
    NextStatePrediction prediction;
    if (pending.size() > static_cast<std::size_t>(cfg.delay_periods)) {
      prediction = pending.front();
      pending.pop_front();
      prediction.sd = reported_std(ureport, prediction.std, x[2], prediction.u[0], prediction.u[1]);
      r.prediction = &prediction;
    }
    const PlantContact contact = advance_plant_period(plant, cfg, step, out.u);
    r.x_next = plant.state();
    min_clearance = std::min(min_clearance, contact.min_clearance);
    r.keep_horizons = keep;
    for (LoopObserver* o : observers) o->on_step(r);
    x = r.x_next;
    if (progress) progress(step, t, dist, ms);
    if (contact.contact_substep > 0) {
      // The run ends at the first contact: the last state is the one in contact.
      res.collided = true;
      res.contact_time = t + contact.contact_substep * cfg.plant.dt;
      ++step;
      for (LoopObserver* o : observers) o->on_state(step, res.contact_time, x);
      break;
    }
  }
  res.min_clearance = cfg.obstacles.empty() ? NAN : min_clearance;
  res.steps = step;
  res.final_state = x;
  return res;
}

}  // namespace dmpc
