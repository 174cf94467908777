#pragma once
/// @file config_keys.hpp
/// A config schema declared once: each key's dotted `--set` name, its type, its default, its
/// allowed range and one line of meaning. A schema's defaults document (defaults_of), its typed
/// reads (KeyedReader), `dropout_mpc config --list` and docs/config.md all come from the same
/// declaration. Each config declares its keys beside its parser: the experiment config
/// (experiment/config_keys.hpp), `train`'s (model/trainer.hpp) and `generate-data`'s
/// (data/datagen.hpp). Checks that relate two keys stay in the parsers; the meaning states them.
#include <Eigen/Core>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dropout_mpc/util/config_json.hpp"

namespace dmpc {

struct ConfigKey {
  enum class Kind { Number, Integer, Choice, String, Vector, BoundVector, IntegerList, Names, Strings, Obstacles, Custom };
  std::string key;   ///< dotted name, as in --set
  Kind kind = Kind::Number;
  std::string def;   ///< the default, as JSON text
  double lo = -INFINITY, hi = INFINITY;  ///< numbers, integers, vector elements, list elements
  bool lo_open = false, hi_open = false;
  int n = 0;                         ///< vector length
  std::vector<std::string> choices;  ///< Choice, Names
  bool nullable = false;             ///< null is allowed (its meaning is in `meaning`)
  bool non_empty = false;            ///< String: "" is refused
  /// Custom: the type in words (a structure the other kinds do not describe; its parser checks it).
  std::string type;
  std::string meaning;
};

/// One config's keys, in the order of its reference.
using ConfigSchema = std::vector<ConfigKey>;

/// Declarations (the `meaning` last, so that a list reads as a table).
namespace keys {
ConfigKey number(std::string key, std::string def, double lo, bool lo_open, std::string meaning, double hi = INFINITY,
                 bool hi_open = false);
ConfigKey positive(std::string key, std::string def, std::string meaning);
ConfigKey nonnegative(std::string key, std::string def, std::string meaning);
ConfigKey integer(std::string key, std::string def, double lo, double hi, std::string meaning);
ConfigKey choice(std::string key, std::string def, std::vector<std::string> choices, std::string meaning,
                 bool nullable = false);
ConfigKey text(std::string key, std::string def, bool non_empty, std::string meaning);
ConfigKey vec(std::string key, std::string def, int n, std::string meaning, double lo = -INFINITY, bool lo_open = false);
ConfigKey integer_list(std::string key, std::string def, double lo, std::string meaning, bool nullable = false);
ConfigKey strings(std::string key, std::string def, std::string meaning);
ConfigKey custom(std::string key, std::string def, std::string type, std::string meaning);
}  // namespace keys

/// The key named `key`; throws std::logic_error for a name that is not declared (a bug).
const ConfigKey& find_key(const ConfigSchema& schema, const std::string& key);
/// The defaults document: every key at its dotted place with its default.
nlohmann::json defaults_of(const ConfigSchema& schema);
/// "number > 0", "integer 1 to 1000", "one of euler, rk4", "3 numbers >= 0", ...
std::string type_text(const ConfigKey& k);
/// The keys as aligned text (`config --list`) or as the rows of a Markdown table (docs/config.md).
std::string schema_text(const ConfigSchema& schema);
std::string schema_markdown_table(const ConfigSchema& schema);

/// Typed reads whose type and range come from the key's declaration in `schema`.
class KeyedReader {
 public:
  KeyedReader(const ConfigReader& r, const ConfigSchema& schema) : r_(r), schema_(schema) {}
  double number(const std::string& key) const;
  long long integer(const std::string& key) const;
  std::string choice(const std::string& key) const;
  std::string string(const std::string& key) const;
  Eigen::VectorXd vector(const std::string& key) const;
  Eigen::VectorXd bound_vector(const std::string& key, double null_value) const;
  /// A nullable list reads null as empty.
  std::vector<long long> integer_list(const std::string& key) const;
  std::vector<std::string> names(const std::string& key) const;
  /// A non-empty list of strings (what they may be is the parser's to check).
  std::vector<std::string> strings(const std::string& key) const;
  /// Whether the key holds null (for a nullable key).
  bool is_null(const std::string& key) const { return r_.at(key).is_null(); }
  const ConfigReader& reader() const { return r_; }
  /// The declaration of `key`, which must be of `kind` (std::logic_error otherwise: a bug).
  const ConfigKey& spec(const std::string& key, ConfigKey::Kind kind) const;

 private:
  const ConfigReader& r_;
  const ConfigSchema& schema_;
};

}  // namespace dmpc
