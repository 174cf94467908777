#pragma once
/// @file config_json.hpp
/// Strict JSON configs: a document of defaults defines every key and its type; a user file and
/// `--set key=value` overrides may only use those keys with those types. The typed reader then
/// checks ranges. Every error is one line naming the origin (file or "--set") and the dotted key.
#include <Eigen/Core>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace dmpc {

/// A number for a JSON output: the value, or null when it is not finite (JSON has no NaN or inf).
inline nlohmann::json finite_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

/// An Eigen vector as a JSON array (through std::vector<double>): the form every report writes.
inline std::vector<double> json_array(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

/// Merges `user` over `defaults`. Unknown keys and type mismatches throw InputError
/// "<origin>: <dotted.key>: ...". A default of null marks an optional value of any type, which
/// the typed reader (ConfigReader) then checks.
nlohmann::json merge_strict(const nlohmann::json& defaults, const nlohmann::json& user, const std::string& origin,
                            const std::string& prefix = "");

/// Applies "dotted.key=value" to `doc` (already merged over `defaults`). The value is parsed as
/// JSON; if that fails and the key holds a string, the raw text is taken as the string. An object
/// value merges into the object the document holds, key by key (the keys it does not name keep
/// their values). Errors start with `flag`, the option that gave the assignment ("--set",
/// "--grid"; from Python, "overrides").
void apply_override(nlohmann::json& doc, const nlohmann::json& defaults, const std::string& assignment,
                    const std::string& flag = "--set");

/// The one name in `names` closest to `given` within a small edit distance (two edits, one for
/// names of up to four letters; a swap of neighbours is one), or "" when none or a tie.
std::string closest_name(const std::string& given, const std::vector<std::string>& names);
/// " (did you mean 'name'?)" for the one name in `names` closest to `given` within a small edit
/// distance (two edits, one for names of up to four letters; a swap of neighbours is one), else "".
std::string did_you_mean(const std::string& given, const std::vector<std::string>& names);
/// The same over the keys of a JSON object, each given with `prefix.` before it.
std::string did_you_mean_key(const std::string& given, const nlohmann::json& object, const std::string& prefix);

/// Whether `text` is valid UTF-8: command-line text that becomes a JSON string must be, or
/// writing it (configs, error messages) would throw later.
bool valid_utf8(const std::string& text);
/// Throws InputError("<what>: not valid UTF-8") unless valid_utf8(text).
void require_utf8(const std::string& text, const std::string& what);

/// The value at a dotted path ("mpc.solver.method") of a JSON document, or nullptr when a part is
/// missing or the path runs through a non-object.
const nlohmann::json* json_at(const nlohmann::json& j, const std::string& dotted);

/// Typed, range-checked access to a merged document.
class ConfigReader {
 public:
  ConfigReader(const nlohmann::json& doc, std::string origin) : doc_(doc), origin_(std::move(origin)) {}
  const nlohmann::json& at(const std::string& key) const;
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  double number(const std::string& key) const;
  /// Number with lo <(=) value <(=) hi checks, stated in the error message.
  double number_in(const std::string& key, double lo, double hi, bool lo_open = false, bool hi_open = false) const;
  double positive(const std::string& key) const { return number_in(key, 0.0, INFINITY, true, false); }
  double nonnegative(const std::string& key) const { return number_in(key, 0.0, INFINITY); }
  long long integer(const std::string& key, long long lo, long long hi) const;
  bool boolean(const std::string& key) const;
  std::string string(const std::string& key) const;
  std::string choice(const std::string& key, const std::vector<std::string>& options) const;
  /// Array of exactly n finite numbers (n < 0: any length), each >= lo.
  Eigen::VectorXd vector(const std::string& key, int n, double lo = -INFINITY, bool lo_open = false) const;
  /// Array of numbers where null or "inf"/"-inf" strings are allowed and mean infinity (for boxes).
  Eigen::VectorXd bound_vector(const std::string& key, int n, double null_value) const;
  std::vector<long long> integer_list(const std::string& key, long long lo) const;
  const std::string& origin() const { return origin_; }

 private:
  const nlohmann::json& doc_;
  std::string origin_;
};

}  // namespace dmpc
