#include "dropout_mpc/experiment/metrics.hpp"

#include <cmath>
#include <stdexcept>

namespace dmpc {

using nlohmann::json;

const std::vector<MetricField>& metric_fields() {
  static const std::vector<MetricField> f = {
      {"reached", "reached_goal", "reached goal", 0, true},
      {"time_to_goal", "time_to_goal", "time to goal [s]", 2, true},
      {"collided", "collided", "collided", 0, true},
      {"contact_time", "contact_time", "first contact [s]", 2, true},
      {"min_clearance", "min_clearance", "min clearance [m]", 3, true},
      {"final_position_error", "final_error.position", "final position error [m]", 4, true},
      {"final_heading_error", "final_error.heading", "final heading error [rad]", 4, true},
      {"final_error_norm", "final_error.norm", "", 0, true},
      {"path_length", "path_length", "path length [m]", 3, true},
      {"control_effort", "control_effort", "control effort", 3, true},
      {"step_median_ms", "step_time_ms.median", "step time median [ms]", 2, true},
      {"step_p95_ms", "step_time_ms.p95", "step time p95 [ms]", 2, true},
      {"real_time_factor", "real_time_factor", "real-time factor", 1, false},
      {"solver_failures", "solver_failures", "solver failures", 0, true},
      {"max_obstacle_violation", "max_obstacle_violation", "", 0, true},
  };
  return f;
}

const MetricField& metric_field(const std::string& column) {
  for (const auto& f : metric_fields())
    if (f.column == column) return f;
  throw std::logic_error("no metric named " + column);
}

double metric_value(const json& controller_summary, const MetricField& f) {
  const json* v = json_at(controller_summary, f.path);
  if (!v) return NAN;
  if (v->is_boolean()) return v->get<bool>() ? 1.0 : 0.0;
  if (v->is_number()) return v->get<double>();
  return NAN;
}

}  // namespace dmpc
