// The printed view of an audit: audit.json's figures per controller, one row per figure.
#include <iomanip>
#include <sstream>

#include "dropout_mpc/experiment/audit.hpp"

namespace dmpc {

using nlohmann::json;

std::string format_audit(const json& audit) {
  std::ostringstream o;
  auto num = [](const json& v) {
    if (v.is_null()) return std::string("-");
    std::ostringstream t;
    t << std::setprecision(3) << v.get<double>();
    return t.str();
  };
  o << std::left << std::setw(30) << "";
  for (const auto& [name, a] : audit.items()) o << std::setw(22) << name;
  o << "\n";
  for (const char* k :
       {"solves_audited", "median_rel_gap", "p95_rel_gap", "max_rel_gap", "median_rel_gap_polish", "p95_rel_gap_polish",
        "max_rel_gap_polish", "median_rel_gap_multistart", "p95_rel_gap_multistart", "share_lower_minimum_elsewhere",
        "median_spearman", "median_weight_l1", "discordant_pairs", "discordant_same_basin", "discordant_another_basin",
        "max_obstacle_violation", "solves_beyond_obstacle_tol"}) {
    o << std::left << std::setw(30) << k;
    for (const auto& [name, a] : audit.items()) o << std::setw(22) << num(a[k]);
    o << "\n";
  }
  return o.str();
}

}  // namespace dmpc
