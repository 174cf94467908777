#include "dropout_mpc/util/config_json.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

#include "dropout_mpc/util/error.hpp"

namespace dmpc {

using nlohmann::json;

namespace {

std::string kind(const json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return "integer";
  if (v.is_number_float()) return "number";
  return v.type_name();
}

std::string expected_kind(const json& d) {
  if (d.is_null()) return "a value or null";
  if (d.is_number_integer() || d.is_number_unsigned()) return "an integer";
  if (d.is_number()) return "a number";
  if (d.is_boolean()) return "true or false";
  if (d.is_string()) return "a string";
  if (d.is_array()) return "an array";
  return "an object";
}

bool compatible(const json& d, const json& u) {
  if (d.is_null()) return true;  // optional value: the typed reader checks it
  if (d.is_number_integer() || d.is_number_unsigned()) return u.is_number_integer() || u.is_number_unsigned();
  if (d.is_number()) return u.is_number();
  if (d.is_boolean()) return u.is_boolean();
  if (d.is_string()) return u.is_string();
  if (d.is_array()) return u.is_array();
  if (d.is_object()) return u.is_object();
  return false;
}

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of neighbours.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

}  // namespace

std::string closest_name(const std::string& given, const std::vector<std::string>& names) {
  const std::size_t limit = given.size() <= 4 ? 1 : 2;
  std::string best;
  std::size_t best_d = limit + 1;
  bool tie = false;
  for (const std::string& n : names) {
    const std::size_t d = edit_distance(given, n);
    if (d < best_d) {
      best = n;
      best_d = d;
      tie = false;
    } else if (d == best_d) {
      tie = true;
    }
  }
  return best_d > limit || tie ? "" : best;
}

std::string did_you_mean(const std::string& given, const std::vector<std::string>& names) {
  const std::string best = closest_name(given, names);
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

std::string did_you_mean_key(const std::string& given, const json& object, const std::string& prefix) {
  if (!object.is_object()) return "";
  std::vector<std::string> names;
  for (auto it = object.begin(); it != object.end(); ++it) names.push_back(it.key());
  const std::string best = closest_name(given, names);
  if (best.empty()) return "";
  return " (did you mean '" + (prefix.empty() ? best : prefix + "." + best) + "'?)";
}

json merge_strict(const json& defaults, const json& user, const std::string& origin, const std::string& prefix) {
  if (!user.is_object())
    throw InputError(origin + ": " + (prefix.empty() ? std::string("(top level)") : prefix) +
                     ": expected an object, got " + user.type_name());
  json out = defaults;
  for (auto it = user.begin(); it != user.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + "." + it.key();
    const auto d = defaults.find(it.key());
    if (d == defaults.end())
      throw InputError(origin + ": " + key + ": unknown key" + did_you_mean_key(it.key(), defaults, prefix));
    if (!compatible(*d, *it))
      throw InputError(origin + ": " + key + ": expected " + expected_kind(*d) + ", got " + kind(*it) + " " +
                       it->dump());
    if (d->is_object())
      out[it.key()] = merge_strict(*d, *it, origin, key);
    else
      out[it.key()] = *it;
  }
  return out;
}

bool valid_utf8(const std::string& text) {
  try {
    (void)json(text).dump();
  } catch (const json::type_error&) {
    return false;
  }
  return true;
}

void require_utf8(const std::string& text, const std::string& what) {
  if (!valid_utf8(text)) throw InputError(what + ": not valid UTF-8");
}

void apply_override(json& doc, const json& defaults, const std::string& assignment, const std::string& flag) {
  require_utf8(assignment, flag);
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(flag + " " + assignment + ": expected key=value with a dotted key, e.g. ensemble.M=20");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  const json* d = &defaults;
  json* target = &doc;
  std::stringstream ss(key);
  std::string part, walked;
  std::vector<std::string> parts;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string above = walked;
    walked += (walked.empty() ? "" : ".") + parts[i];
    if (!d->is_object() || !d->contains(parts[i]))
      throw InputError(flag + ": " + walked + ": unknown key" + did_you_mean_key(parts[i], *d, above));
    d = &(*d)[parts[i]];
    target = &(*target)[parts[i]];
  }
  json value;
  try {
    value = json::parse(text);
  } catch (const json::exception&) {  // a syntax error, or a number out of range (3e999)
    // A bare word is a string where a string (or an optional value, checked by its typed reader) goes.
    if (!d->is_string() && !d->is_null())
      throw InputError(flag + ": " + key + ": expected " + expected_kind(*d) + ", got '" + text + "'");
    value = text;
  }
  if (d->is_string() && !value.is_string()) value = text;  // e.g. --set output.dir=123
  if (!compatible(*d, value))
    throw InputError(flag + ": " + key + ": expected " + expected_kind(*d) + ", got " + kind(value) + " " +
                     value.dump());
  if (d->is_object()) {
    // An object merges into what the document holds, key by key (as `run --plant` does): the
    // keys it does not name keep their values instead of falling back to the defaults.
    merge_strict(*d, value, flag, key);  // the checks: known keys, their types
    const std::function<void(json&, const json&)> merge = [&merge](json& into, const json& from) {
      for (auto it = from.begin(); it != from.end(); ++it) {
        if (it->is_object() && into.contains(it.key()) && into[it.key()].is_object())
          merge(into[it.key()], *it);
        else
          into[it.key()] = *it;
      }
    };
    if (!target->is_object()) *target = merge_strict(*d, json::object(), flag, key);
    merge(*target, value);
  } else {
    *target = value;
  }
}

const json* json_at(const json& j, const std::string& dotted) {
  const json* p = &j;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!p->is_object() || !p->contains(part)) return nullptr;
    p = &(*p)[part];
  }
  return p;
}

const json& ConfigReader::at(const std::string& key) const {
  const json* j = json_at(doc_, key);
  if (!j) fail(key, "missing");
  return *j;
}

void ConfigReader::fail(const std::string& key, const std::string& what) const {
  throw InputError(origin_ + ": " + key + ": " + what);
}

double ConfigReader::number(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_number()) fail(key, "expected a number, got " + v.dump());
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(key, "expected a finite number");
  return d;
}

namespace {
std::string fmt(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

double ConfigReader::number_in(const std::string& key, double lo, double hi, bool lo_open, bool hi_open) const {
  const double v = number(key);
  const bool ok_lo = lo_open ? v > lo : v >= lo;
  const bool ok_hi = hi_open ? v < hi : v <= hi;
  if (!ok_lo || !ok_hi) {
    std::string range;
    if (std::isinf(hi))
      range = std::string(lo_open ? "> " : ">= ") + fmt(lo);
    else
      range = "in " + std::string(lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + (hi_open ? ")" : "]");
    fail(key, "expected a number " + range + ", got " + at(key).dump());
  }
  return v;
}

long long ConfigReader::integer(const std::string& key, long long lo, long long hi) const {
  const json& v = at(key);
  if (!(v.is_number_integer() || v.is_number_unsigned())) fail(key, "expected an integer, got " + v.dump());
  const long long i = v.get<long long>();
  if (i < lo || i > hi)
    fail(key, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + v.dump());
  return i;
}

bool ConfigReader::boolean(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_boolean()) fail(key, "expected true or false, got " + v.dump());
  return v.get<bool>();
}

std::string ConfigReader::string(const std::string& key) const {
  const json& v = at(key);
  if (!v.is_string()) fail(key, "expected a string, got " + v.dump());
  return v.get<std::string>();
}

std::string ConfigReader::choice(const std::string& key, const std::vector<std::string>& options) const {
  const std::string s = string(key);
  std::string list;
  for (const auto& o : options) {
    if (o == s) return s;
    list += (list.empty() ? "\"" : ", \"") + o + "\"";
  }
  fail(key, "expected one of " + list + ", got \"" + s + "\"");
}

Eigen::VectorXd ConfigReader::vector(const std::string& key, int n, double lo, bool lo_open) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "expected an array of numbers, got " + v.dump());
  if (n >= 0 && static_cast<int>(v.size()) != n)
    fail(key, "expected " + std::to_string(n) + " numbers, got " + std::to_string(v.size()));
  Eigen::VectorXd out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
      fail(key + "[" + std::to_string(i) + "]", "expected a finite number, got " + v[i].dump());
    out[i] = v[i].get<double>();
    if (lo_open ? !(out[i] > lo) : !(out[i] >= lo))
      fail(key + "[" + std::to_string(i) + "]",
           std::string("expected a number ") + (lo_open ? "> " : ">= ") + fmt(lo) + ", got " + v[i].dump());
  }
  return out;
}

Eigen::VectorXd ConfigReader::bound_vector(const std::string& key, int n, double null_value) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "expected an array, got " + v.dump());
  if (static_cast<int>(v.size()) != n)
    fail(key, "expected " + std::to_string(n) + " entries, got " + std::to_string(v.size()));
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) {
    const json& e = v[i];
    if (e.is_null())
      out[i] = null_value;
    else if (e.is_number() && !std::isnan(e.get<double>()))
      out[i] = e.get<double>();
    else
      fail(key + "[" + std::to_string(i) + "]", "expected a number or null (no bound), got " + e.dump());
  }
  return out;
}

std::vector<long long> ConfigReader::integer_list(const std::string& key, long long lo) const {
  const json& v = at(key);
  if (!v.is_array()) fail(key, "expected an array of integers, got " + v.dump());
  std::vector<long long> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!(v[i].is_number_integer() || v[i].is_number_unsigned()) || v[i].get<long long>() < lo)
      fail(key + "[" + std::to_string(i) + "]",
           "expected an integer >= " + std::to_string(lo) + ", got " + v[i].dump());
    out.push_back(v[i].get<long long>());
  }
  return out;
}

}  // namespace dmpc
