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
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/enum_names.hpp"

namespace dmpc {

struct ConfigKey {
  enum class Kind {
    Number,
    Integer,
    Choice,
    String,
    Vector,
    BoundVector,
    IntegerList,
    Names,
    Strings,
    Obstacles,
    Custom
  };
  std::string key;  ///< dotted name, as in --set
  Kind kind = Kind::Number;
  std::string def;                       ///< the default, as JSON text
  double lo = -INFINITY, hi = INFINITY;  ///< numbers, integers, vector elements, list elements
  bool lo_open = false, hi_open = false;
  int n = 0;                         ///< vector length
  std::vector<std::string> choices;  ///< Choice, Names
  bool nullable = false;             ///< null is allowed (its meaning is in `meaning`)
  bool non_empty = false;            ///< String: "" is refused
  /// Custom: the type in words (a structure the other kinds do not describe; its parser checks it).
  std::string type;
  std::string meaning;
  /// Added after run directories were first written: a run's config.json without it is read with
  /// the default, which is what such a run did (with_added_keys in experiment/config.hpp).
  bool added_later = false;
};

/// The key marked added_later (a declaration's suffix).
inline ConfigKey added_later(ConfigKey k) {
  k.added_later = true;
  return k;
}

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
ConfigKey vec(std::string key, std::string def, int n, std::string meaning, double lo = -INFINITY,
              bool lo_open = false);
ConfigKey integer_list(std::string key, std::string def, double lo, std::string meaning, bool nullable = false);
ConfigKey strings(std::string key, std::string def, std::string meaning);
ConfigKey custom(std::string key, std::string def, std::string type, std::string meaning);
}  // namespace keys

/// The key named `key`; throws std::logic_error for a name that is not declared (a bug).
const ConfigKey& find_key(const ConfigSchema& schema, const std::string& key);
/// The dotted names of a schema's keys, in order.
std::vector<std::string> key_names(const ConfigSchema& schema);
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

/// A key bound to the member of a settings struct T that it fills: one declaration gives the
/// default, the type and range (the read checks them), the docs line and the member. `same`
/// compares that member of two T's, so a test can hold the struct's own defaults to the declared
/// ones.
template <class T>
struct BoundKey {
  ConfigKey key;
  std::function<void(const KeyedReader&, T&)> read;  ///< null: the parser reads it (it depends on another key)
  std::function<bool(const T&, const T&)> same;
};
template <class T>
using BoundSchema = std::vector<BoundKey<T>>;

/// The declarations of a bound schema.
template <class T>
ConfigSchema declarations(const BoundSchema<T>& bound) {
  ConfigSchema s;
  for (const auto& b : bound) s.push_back(b.key);
  return s;
}

/// The accessor of a member path of a settings struct, for keys::bind: DMPC_MEMBER(plant.dt).
#define DMPC_MEMBER(path) \
  [](auto& c) -> auto& { return c.path; }

namespace keys {

/// Binds k to the member that get returns (a generic lambda, so that it serves a T and a const T:
/// DMPC_MEMBER), read by the member's type: a floating-point number, an integer, an Eigen vector,
/// a string, a list of names or of integers.
template <class T, class Get>
BoundKey<T> bind(ConfigKey k, Get get) {
  BoundKey<T> b;
  b.key = std::move(k);
  const std::string key = b.key.key;
  const bool free_strings = b.key.kind == ConfigKey::Kind::Strings;  // else a list of declared names
  b.read = [key, get, free_strings](const KeyedReader& r, T& t) {
    (void)free_strings;  // read by one member type's branch only (clang warns for the others)
    auto& m = get(t);
    using M = std::remove_reference_t<decltype(m)>;
    if constexpr (std::is_floating_point_v<M>)
      m = r.number(key);
    else if constexpr (std::is_integral_v<M>)
      m = static_cast<M>(r.integer(key));
    else if constexpr (std::is_same_v<M, std::string>)
      m = r.string(key);
    else if constexpr (std::is_same_v<M, std::vector<std::string>>)
      m = free_strings ? r.strings(key) : r.names(key);
    else if constexpr (std::is_same_v<M, std::vector<long long>>)
      m = r.integer_list(key);
    else if constexpr (std::is_same_v<M, std::vector<int>>) {
      m.clear();
      for (long long x : r.integer_list(key)) m.push_back(static_cast<int>(x));  // the declared range fits an int
    } else
      m = r.vector(key);  // Eigen vectors
  };
  b.same = [get](const T& a, const T& c) {
    const auto& x = get(a);
    const auto& y = get(c);
    using M = std::remove_cv_t<std::remove_reference_t<decltype(x)>>;
    if constexpr (std::is_arithmetic_v<M> || std::is_same_v<M, std::string> ||
                  std::is_same_v<M, std::vector<std::string>> || std::is_same_v<M, std::vector<long long>> ||
                  std::is_same_v<M, std::vector<int>>)
      return x == y;
    else
      return x.size() == y.size() && (x.array() == y.array()).all();
  };
  return b;
}

/// Binds a choice key to an enum member through the enum's one table of names.
template <class T, class E, class Get>
BoundKey<T> bind_enum(ConfigKey k, const EnumNames<E>& names, Get get) {
  k.choices = enum_choices(names);
  BoundKey<T> b;
  b.key = std::move(k);
  const std::string key = b.key.key;
  b.read = [key, names, get](const KeyedReader& r, T& t) { get(t) = enum_value(names, r.choice(key)); };
  b.same = [get](const T& a, const T& c) { return get(a) == get(c); };
  return b;
}

/// A key of an inner struct U (get: the U inside a T) bound into T's schema.
template <class T, class U, class Get>
BoundKey<T> nested(const BoundKey<U>& b, Get get) {
  BoundKey<T> o;
  o.key = b.key;
  if (b.read) o.read = [r = b.read, get](const KeyedReader& k, T& t) { r(k, get(t)); };
  if (b.same) o.same = [s = b.same, get](const T& a, const T& c) { return s(get(a), get(c)); };
  return o;
}

/// A declaration the parser reads itself (its value depends on another key, or on the weights file).
template <class T>
BoundKey<T> unbound(ConfigKey k) {
  BoundKey<T> b;
  b.key = std::move(k);
  return b;
}

}  // namespace keys

}  // namespace dmpc
