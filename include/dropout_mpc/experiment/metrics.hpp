#pragma once
/// @file metrics.hpp
/// The per-controller metrics of a run's summary.json, named once: the printed run table
/// (format_summary), the sweep's summary.csv columns and its headline table read them by name
/// through these descriptors, never by position.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/util/config_json.hpp"  // json_at

namespace dmpc {

struct MetricField {
  std::string column;  ///< summary.csv column suffix: <controller>_<column>
  std::string path;    ///< dotted path in summary.json's controllers.<name> entry
  std::string label;   ///< the printed run table's row label ("" = not printed)
  int precision = 0;   ///< decimals in the printed table
  bool in_csv = true;  ///< a summary.csv column
};

/// In the order of summary.csv's columns (then the three mean_std_* columns) and of the table.
const std::vector<MetricField>& metric_fields();
/// The field with this column name; throws std::logic_error for an unknown one (a bug).
const MetricField& metric_field(const std::string& column);
/// The field's value in a controller's summary entry as a number (true/false as 1/0); NaN when
/// absent or null.
double metric_value(const nlohmann::json& controller_summary, const MetricField& f);

}  // namespace dmpc
