#include "dropout_mpc/util/config_keys.hpp"
#include "dropout_mpc/util/text.hpp"

#include <algorithm>
#include <climits>
#include <sstream>
#include <stdexcept>

namespace dmpc {

namespace {

using K = ConfigKey::Kind;

std::string number_text(double x) {
  if (x == static_cast<double>(INT64_MAX)) return "2^63-1";
  std::ostringstream o;
  o << x;
  return o.str();
}

std::string bound_text(const ConfigKey& k) {
  const bool lo = std::isfinite(k.lo), hi = std::isfinite(k.hi);
  if (lo && hi) {
    if (!k.lo_open && !k.hi_open) return number_text(k.lo) + " to " + number_text(k.hi);
    return std::string("in ") + (k.lo_open ? "(" : "[") + number_text(k.lo) + ", " + number_text(k.hi) +
           (k.hi_open ? ")" : "]");
  }
  if (lo) return (k.lo_open ? "> " : ">= ") + number_text(k.lo);
  if (hi) return (k.hi_open ? "< " : "<= ") + number_text(k.hi);
  return "";
}

}  // namespace

namespace keys {

namespace {
ConfigKey declared(std::string key, K kind, std::string def, std::string meaning) {
  ConfigKey k;
  k.key = std::move(key);
  k.kind = kind;
  k.def = std::move(def);
  k.meaning = std::move(meaning);
  return k;
}
}  // namespace

ConfigKey number(std::string key, std::string def, double lo, bool lo_open, std::string meaning, double hi,
                 bool hi_open) {
  ConfigKey k = declared(std::move(key), K::Number, std::move(def), std::move(meaning));
  k.lo = lo;
  k.lo_open = lo_open;
  k.hi = hi;
  k.hi_open = hi_open;
  return k;
}
ConfigKey positive(std::string key, std::string def, std::string meaning) {
  return number(std::move(key), std::move(def), 0.0, true, std::move(meaning));
}
ConfigKey nonnegative(std::string key, std::string def, std::string meaning) {
  return number(std::move(key), std::move(def), 0.0, false, std::move(meaning));
}
ConfigKey integer(std::string key, std::string def, double lo, double hi, std::string meaning) {
  ConfigKey k = number(std::move(key), std::move(def), lo, false, std::move(meaning), hi);
  k.kind = K::Integer;
  return k;
}
ConfigKey choice(std::string key, std::string def, std::vector<std::string> choices, std::string meaning,
                 bool nullable) {
  ConfigKey k = declared(std::move(key), K::Choice, std::move(def), std::move(meaning));
  k.choices = std::move(choices);
  k.nullable = nullable;
  return k;
}
ConfigKey text(std::string key, std::string def, bool non_empty, std::string meaning) {
  ConfigKey k = declared(std::move(key), K::String, std::move(def), std::move(meaning));
  k.non_empty = non_empty;
  return k;
}
ConfigKey vec(std::string key, std::string def, int n, std::string meaning, double lo, bool lo_open) {
  ConfigKey k = number(std::move(key), std::move(def), lo, lo_open, std::move(meaning));
  k.kind = K::Vector;
  k.n = n;
  return k;
}
ConfigKey integer_list(std::string key, std::string def, double lo, std::string meaning, bool nullable) {
  ConfigKey k = declared(std::move(key), K::IntegerList, std::move(def), std::move(meaning));
  k.lo = lo;
  k.nullable = nullable;
  return k;
}
ConfigKey strings(std::string key, std::string def, std::string meaning) {
  return declared(std::move(key), K::Strings, std::move(def), std::move(meaning));
}
ConfigKey custom(std::string key, std::string def, std::string type, std::string meaning) {
  ConfigKey k = declared(std::move(key), K::Custom, std::move(def), std::move(meaning));
  k.type = std::move(type);
  return k;
}
}  // namespace keys

const ConfigKey& find_key(const ConfigSchema& schema, const std::string& key) {
  for (const auto& k : schema)
    if (k.key == key) return k;
  throw std::logic_error("config key not declared: " + key);
}

std::vector<std::string> key_names(const ConfigSchema& schema) {
  std::vector<std::string> n;
  for (const ConfigKey& k : schema) n.push_back(k.key);
  return n;
}

nlohmann::json defaults_of(const ConfigSchema& schema) {
  nlohmann::json doc = nlohmann::json::object();
  for (const auto& k : schema) {
    nlohmann::json* p = &doc;
    std::stringstream ss(k.key);
    std::string part;
    while (std::getline(ss, part, '.')) p = &(*p)[part];
    *p = nlohmann::json::parse(k.def);
  }
  return doc;
}

std::string type_text(const ConfigKey& k) {
  std::string t;
  const std::string b = bound_text(k);
  switch (k.kind) {
    case K::Number:
      t = "number" + (b.empty() ? "" : " " + b);
      break;
    case K::Integer:
      t = "integer" + (b.empty() ? "" : " " + b);
      break;
    case K::Choice:
      t = "one of " + join(k.choices, ", ");
      break;
    case K::String:
      t = k.non_empty ? "non-empty string" : "string";
      break;
    case K::Vector:
      t = std::to_string(k.n) + " numbers" + (b.empty() ? "" : " " + b);
      break;
    case K::BoundVector:
      t = std::to_string(k.n) + " numbers or null";
      break;
    case K::IntegerList:
      t = "list of integers" + (b.empty() ? "" : " " + b);
      break;
    case K::Names:
      t = "non-empty list of distinct names from " + join(k.choices, ", ");
      break;
    case K::Strings:
      t = "non-empty list of strings";
      break;
    case K::Custom:
      t = k.type;
      break;
    case K::Obstacles:
      t = "list of {center: 2 finite numbers, radius: number > 0}";
      break;
  }
  return k.nullable ? t + ", or null" : t;
}

std::string schema_text(const ConfigSchema& schema) {
  std::ostringstream o;
  for (const auto& k : schema)
    o << k.key << "\n    " << type_text(k) << "; default " << k.def << "\n    " << k.meaning << "\n";
  return o.str();
}

std::string schema_markdown_table(const ConfigSchema& schema) {
  std::ostringstream o;
  o << "| key | type and range | default | meaning |\n|---|---|---|---|\n";
  auto cell = [](const std::string& t) {  // a | inside a table cell must be escaped
    std::string out;
    for (const char ch : t) {
      if (ch == '|') out += '\\';
      out += ch;
    }
    return out;
  };
  for (const auto& k : schema)
    o << "| `" << k.key << "` | " << cell(type_text(k)) << " | `" << k.def << "` | " << cell(k.meaning) << " |\n";
  return o.str();
}

const ConfigKey& KeyedReader::spec(const std::string& key, ConfigKey::Kind kind) const {
  const ConfigKey& k = find_key(schema_, key);
  if (k.kind != kind) throw std::logic_error("config key " + key + " read as another type than declared");
  return k;
}

double KeyedReader::number(const std::string& key) const {
  const ConfigKey& k = spec(key, K::Number);
  return r_.number_in(key, k.lo, k.hi, k.lo_open, k.hi_open);
}

long long KeyedReader::integer(const std::string& key) const {
  const ConfigKey& k = spec(key, K::Integer);
  const long long hi = k.hi >= static_cast<double>(INT64_MAX) ? INT64_MAX : static_cast<long long>(k.hi);
  return r_.integer(key, static_cast<long long>(k.lo), hi);
}

std::string KeyedReader::choice(const std::string& key) const { return r_.choice(key, spec(key, K::Choice).choices); }

std::string KeyedReader::string(const std::string& key) const {
  const ConfigKey& k = spec(key, K::String);
  std::string s = r_.string(key);
  if (k.non_empty && s.empty()) r_.fail(key, "expected a non-empty string");
  return s;
}

Eigen::VectorXd KeyedReader::vector(const std::string& key) const {
  const ConfigKey& k = spec(key, K::Vector);
  return r_.vector(key, k.n, k.lo, k.lo_open);
}

Eigen::VectorXd KeyedReader::bound_vector(const std::string& key, double null_value) const {
  return r_.bound_vector(key, spec(key, K::BoundVector).n, null_value);
}

std::vector<long long> KeyedReader::integer_list(const std::string& key) const {
  const ConfigKey& k = spec(key, K::IntegerList);
  if (k.nullable && r_.at(key).is_null()) return {};
  return r_.integer_list(key, static_cast<long long>(k.lo));
}

std::vector<std::string> KeyedReader::names(const std::string& key) const {
  const ConfigKey& k = spec(key, K::Names);
  const nlohmann::json& a = r_.at(key);
  if (!a.is_array() || a.empty()) r_.fail(key, "expected a non-empty array of names from " + join(k.choices, ", "));
  std::vector<std::string> out;
  for (const auto& n : a) {
    if (!n.is_string() || std::find(k.choices.begin(), k.choices.end(), n.get<std::string>()) == k.choices.end())
      r_.fail(key, "expected names from " + join(k.choices, ", ") + ", got " + n.dump());
    if (std::find(out.begin(), out.end(), n.get<std::string>()) != out.end()) r_.fail(key, "duplicate " + n.dump());
    out.push_back(n.get<std::string>());
  }
  return out;
}

std::vector<std::string> KeyedReader::strings(const std::string& key) const {
  spec(key, K::Strings);
  const nlohmann::json& a = r_.at(key);
  if (!a.is_array() || a.empty()) r_.fail(key, "expected a non-empty array of strings");
  std::vector<std::string> out;
  for (const auto& n : a) {
    if (!n.is_string()) r_.fail(key, "expected strings, got " + n.dump());
    out.push_back(n.get<std::string>());
  }
  return out;
}

}  // namespace dmpc
