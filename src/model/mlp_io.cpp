#include "dropout_mpc/model/mlp_io.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"
#include "dropout_mpc/util/sha256.hpp"

namespace dmpc {

namespace {

using nlohmann::json;

struct Ctx {
  const std::string& origin;
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(origin + ": " + field + ": " + what);
  }
};

const json& require(const Ctx& c, const json& obj, const std::string& key, const std::string& prefix = "") {
  const auto it = obj.find(key);
  if (it == obj.end()) c.fail(prefix + key, "missing");
  return *it;
}

std::string type_name(const json& v) { return v.type_name(); }

double number(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_number()) c.fail(field, std::string("expected a number, got ") + type_name(v));
  const double d = v.get<double>();
  if (!std::isfinite(d)) c.fail(field, "not a finite number");
  return d;
}

Eigen::VectorXd vector_of(const Ctx& c, const json& v, const std::string& field, Eigen::Index n) {
  if (!v.is_array()) c.fail(field, std::string("expected an array, got ") + type_name(v));
  if (n >= 0 && static_cast<Eigen::Index>(v.size()) != n)
    c.fail(field, "expected " + std::to_string(n) + " numbers, got " + std::to_string(v.size()));
  Eigen::VectorXd out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    // JSON has no NaN or Infinity; a number too large for a double (1e999) parses as inf.
    if (v[i].is_null()) c.fail(field + "[" + std::to_string(i) + "]", "not a finite number (null)");
    out[static_cast<Eigen::Index>(i)] = number(c, v[i], field + "[" + std::to_string(i) + "]");
  }
  return out;
}

std::vector<std::string> names_of(const Ctx& c, const json& v, const std::string& field) {
  if (!v.is_array() || v.empty()) c.fail(field, "expected a non-empty array of names");
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string() || v[i].get<std::string>().empty())
      c.fail(field + "[" + std::to_string(i) + "]", "expected a non-empty string");
    out.push_back(v[i].get<std::string>());
    if (!seen.insert(out.back()).second) c.fail(field, "duplicate name '" + out.back() + "'");
  }
  return out;
}

UncertaintyCalibration calibration_from_json(const Ctx& c, const json& j, const Mlp& m) {
  if (!j.is_object()) c.fail("calibration", "expected an object");
  static const std::set<std::string> known = {"network_sha256", "inputs",       "outputs",   "residual", "residual_fit",
                                              "scale",          "scale_period", "scale_fit", "intervals"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) c.fail("calibration." + it.key(), "unknown key");
  UncertaintyCalibration cal;
  const Eigen::Index n_out = static_cast<Eigen::Index>(m.output_names.size());
  if (names_of(c, require(c, j, "outputs", "calibration."), "calibration.outputs") != m.output_names)
    c.fail("calibration.outputs",
           "fitted for outputs " + j["outputs"].dump() + ", the network has " + json(m.output_names).dump());
  if (n_out != 3) c.fail("calibration", "a calibration needs the kinematics model's 3 outputs");
  if (names_of(c, require(c, j, "inputs", "calibration."), "calibration.inputs") != m.input_names)
    c.fail("calibration.inputs",
           "fitted for inputs " + j["inputs"].dump() + ", the network has " + json(m.input_names).dump());
  const json& h = require(c, j, "network_sha256", "calibration.");
  if (!h.is_string()) c.fail("calibration.network_sha256", "expected a hex string");
  cal.network_sha256 = h.get<std::string>();
  if (cal.network_sha256 != network_sha256(m))
    c.fail("calibration.network_sha256", "fitted for another network (" + cal.network_sha256 + "), this one is " +
                                             network_sha256(m) + ": rerun `dropout_mpc calibrate`");
  const json& res = require(c, j, "residual", "calibration.");
  if (!res.is_object()) c.fail("calibration.residual", "expected an object with a, b_v2, c_omega2");
  for (auto it = res.begin(); it != res.end(); ++it)
    if (it.key() != "a" && it.key() != "b_v2" && it.key() != "c_omega2" && it.key() != "frame")
      c.fail("calibration.residual." + it.key(), "unknown key");
  auto coeffs = [&](const char* key, Eigen::Vector3d& out) {
    const std::string f = std::string("calibration.residual.") + key;
    out = vector_of(c, require(c, res, key, "calibration.residual."), f, 3);
    if (!(out.array() >= 0.0).all()) c.fail(f, "expected variances >= 0");
  };
  coeffs("a", cal.residual.a);
  coeffs("b_v2", cal.residual.b);
  coeffs("c_omega2", cal.residual.c);
  cal.residual_fit = j.value("residual_fit", json::object());
  if (j.contains("scale")) {
    cal.scale = vector_of(c, j["scale"], "calibration.scale", 3);
    if (!(cal.scale.array() > 0.0).all()) c.fail("calibration.scale", "expected positive numbers");
    cal.scale_period = number(c, require(c, j, "scale_period", "calibration."), "calibration.scale_period");
    if (!(cal.scale_period > 0.0)) c.fail("calibration.scale_period", "expected a positive period [s]");
    cal.scale_fit = j.value("scale_fit", json::object());
  } else if (j.contains("scale_period")) {
    c.fail("calibration.scale_period", "given without calibration.scale");
  }
  if (j.contains("intervals")) {
    if (!cal.has_scale()) c.fail("calibration.intervals", "given without calibration.scale");
    const json& iv = j["intervals"];
    if (!iv.is_object()) c.fail("calibration.intervals", "expected an object with levels and q");
    for (auto it = iv.begin(); it != iv.end(); ++it)
      if (it.key() != "levels" && it.key() != "q" && it.key() != "method")
        c.fail("calibration.intervals." + it.key(), "unknown key");
    const Eigen::VectorXd levels =
        vector_of(c, require(c, iv, "levels", "calibration.intervals."), "calibration.intervals.levels", -1);
    const json& q = require(c, iv, "q", "calibration.intervals.");
    if (!q.is_array() || q.size() != static_cast<std::size_t>(levels.size()))
      c.fail("calibration.intervals.q",
             "expected one row of 3 numbers per level (" + std::to_string(levels.size()) + ")");
    for (Eigen::Index l = 0; l < levels.size(); ++l) {
      const std::string f = "calibration.intervals.q[" + std::to_string(l) + "]";
      if (!(levels[l] > 0.0 && levels[l] < 1.0)) c.fail("calibration.intervals.levels", "expected levels in (0, 1)");
      if (l > 0 && !(levels[l] > levels[l - 1])) c.fail("calibration.intervals.levels", "expected increasing levels");
      const Eigen::VectorXd ql = vector_of(c, q[static_cast<std::size_t>(l)], f, 3);
      if (!(ql.array() > 0.0).all()) c.fail(f, "expected positive multiples of the std");
      cal.interval_levels.push_back(levels[l]);
      cal.interval_q.emplace_back(ql);
    }
  }
  return cal;
}

/// The layers of a weights file: each [out][in] weight and its bias, chained from the inputs to
/// one row per output.
void read_layers(const Ctx& c, const json& j, Mlp& m) {
  const json& layers = require(c, j, "layers");
  if (!layers.is_array() || layers.empty()) c.fail("layers", "expected a non-empty array of layers");
  Eigen::Index expected_in = static_cast<Eigen::Index>(m.input_names.size());
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const std::string pre = "layers[" + std::to_string(l) + "]";
    const json& L = layers[l];
    if (!L.is_object()) c.fail(pre, "expected an object with weight and bias");
    for (auto it = L.begin(); it != L.end(); ++it)
      if (it.key() != "weight" && it.key() != "bias") c.fail(pre + "." + it.key(), "unknown key");
    const json& W = require(c, L, "weight", pre + ".");
    const json& b = require(c, L, "bias", pre + ".");
    if (!W.is_array() || W.empty()) c.fail(pre + ".weight", "expected a non-empty array of rows");
    const bool last = (l + 1 == layers.size());
    const Eigen::Index rows = static_cast<Eigen::Index>(W.size());
    if (last && rows != static_cast<Eigen::Index>(m.output_names.size()))
      c.fail(pre + ".weight", "expected " + std::to_string(m.output_names.size()) + " rows (one per output), got " +
                                  std::to_string(rows));
    Layer layer;
    layer.W.resize(rows, expected_in);
    for (Eigen::Index r = 0; r < rows; ++r) {
      const json& row = W[static_cast<std::size_t>(r)];
      if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != expected_in)
        c.fail(pre + ".weight", "expected " + std::to_string(rows) + " rows of " + std::to_string(expected_in) +
                                    ", got row " + std::to_string(r) + " with " +
                                    (row.is_array() ? std::to_string(row.size()) + " numbers" : type_name(row)));
      layer.W.row(r) = vector_of(c, row, pre + ".weight[" + std::to_string(r) + "]", expected_in).transpose();
    }
    layer.b = vector_of(c, b, pre + ".bias", rows);
    m.layers.push_back(std::move(layer));
    expected_in = rows;
  }
}

/// dropout.p in [0, 1) and its sites: distinct layer indices.
void read_dropout(const Ctx& c, const json& j, Mlp& m) {
  const json& dr = require(c, j, "dropout");
  if (!dr.is_object()) c.fail("dropout", "expected an object with p and sites");
  for (auto it = dr.begin(); it != dr.end(); ++it)
    if (it.key() != "p" && it.key() != "sites") c.fail("dropout." + it.key(), "unknown key");
  m.dropout_p = number(c, require(c, dr, "p", "dropout."), "dropout.p");
  if (!(m.dropout_p >= 0.0 && m.dropout_p < 1.0)) c.fail("dropout.p", "expected 0 <= p < 1, got " + dr["p"].dump());
  const json& sites = require(c, dr, "sites", "dropout.");
  if (!sites.is_array()) c.fail("dropout.sites", "expected an array of layer indices");
  for (std::size_t i = 0; i < sites.size(); ++i) {
    const std::string f = "dropout.sites[" + std::to_string(i) + "]";
    if (!sites[i].is_number_integer()) c.fail(f, "expected an integer layer index");
    const long long s = sites[i].get<long long>();
    if (s < 0 || s >= static_cast<long long>(m.layers.size()))
      c.fail(f, "layer index " + std::to_string(s) + " out of range [0, " + std::to_string(m.layers.size() - 1) + "]");
    if (m.is_site(static_cast<int>(s))) c.fail(f, "duplicate site " + std::to_string(s));
    m.dropout_sites.push_back(static_cast<int>(s));
  }
}

/// The optional linear prior: {type, weight (one row of n_in per output), bias, fit}.
void read_prior(const Ctx& c, const json& p, Mlp& m) {
  if (!p.is_object()) c.fail("prior", "expected an object with type, weight, bias and fit");
  for (auto it = p.begin(); it != p.end(); ++it)
    if (it.key() != "type" && it.key() != "weight" && it.key() != "bias" && it.key() != "fit")
      c.fail("prior." + it.key(), "unknown key");
  const json& t = require(c, p, "type", "prior.");
  if (!t.is_string() || t.get<std::string>() != "lag_line")
    c.fail("prior.type", "expected \"lag_line\", got " + t.dump());
  m.prior.type = t.get<std::string>();
  const Eigen::Index n_in = static_cast<Eigen::Index>(m.input_names.size());
  const Eigen::Index n_out = static_cast<Eigen::Index>(m.output_names.size());
  const json& W = require(c, p, "weight", "prior.");
  if (!W.is_array() || static_cast<Eigen::Index>(W.size()) != n_out)
    c.fail("prior.weight", "expected " + std::to_string(n_out) + " rows (one per output)");
  m.prior.W.resize(n_out, n_in);
  for (Eigen::Index r = 0; r < n_out; ++r)
    m.prior.W.row(r) =
        vector_of(c, W[static_cast<std::size_t>(r)], "prior.weight[" + std::to_string(r) + "]", n_in).transpose();
  m.prior.b = vector_of(c, require(c, p, "bias", "prior."), "prior.bias", n_out);
  if (p.contains("fit")) m.prior.fit = p["fit"];
}

}  // namespace

Mlp mlp_from_json(const json& j, const std::string& origin) {
  const Ctx c{origin};
  if (!j.is_object()) c.fail("(top level)", "expected a JSON object");
  static const std::set<std::string> known = {"format",   "inputs",        "outputs",        "activation",
                                              "dropout",  "input_scaling", "output_scaling", "layers",
                                              "training", "calibration",   "prior"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) c.fail(it.key(), "unknown key");

  const json& fmt = require(c, j, "format");
  if (!fmt.is_string() || fmt.get<std::string>() != kWeightsFormat)
    c.fail("format", std::string("expected \"") + kWeightsFormat + "\", got " + fmt.dump());

  Mlp m;
  m.input_names = names_of(c, require(c, j, "inputs"), "inputs");
  m.output_names = names_of(c, require(c, j, "outputs"), "outputs");
  const json& act = require(c, j, "activation");
  if (!act.is_string() || !parse_activation(act.get<std::string>(), m.activation))
    c.fail("activation", "expected \"sigmoid\", \"tanh\", \"relu\" or \"softplus\", got " + act.dump());

  read_layers(c, j, m);
  read_dropout(c, j, m);

  auto scaling = [&](const char* key, Eigen::Index n, Eigen::VectorXd& mean, Eigen::VectorXd& std) {
    const std::string k = key;
    const json& s = require(c, j, k);
    if (!s.is_object()) c.fail(k, "expected an object with mean and std");
    for (auto it = s.begin(); it != s.end(); ++it)
      if (it.key() != "mean" && it.key() != "std") c.fail(k + "." + it.key(), "unknown key");
    mean = vector_of(c, require(c, s, "mean", k + "."), k + ".mean", n);
    std = vector_of(c, require(c, s, "std", k + "."), k + ".std", n);
    for (Eigen::Index i = 0; i < n; ++i)
      if (!(std[i] > 0.0)) c.fail(k + ".std[" + std::to_string(i) + "]", "expected a positive number");
  };
  scaling("input_scaling", static_cast<Eigen::Index>(m.input_names.size()), m.in_mean, m.in_std);
  scaling("output_scaling", static_cast<Eigen::Index>(m.output_names.size()), m.out_mean, m.out_std);

  if (j.contains("training")) {
    if (!j["training"].is_object()) c.fail("training", "expected an object");
    m.training = j["training"];
  }
  if (j.contains("prior")) read_prior(c, j["prior"], m);
  if (j.contains("calibration")) m.calibration = calibration_from_json(c, j["calibration"], m);
  return m;
}

Mlp load_mlp(const std::string& path) { return mlp_from_json(read_json_file(path), path); }

namespace {
json network_json(const Mlp& m) {
  json j;
  j["format"] = kWeightsFormat;
  j["inputs"] = m.input_names;
  j["outputs"] = m.output_names;
  j["activation"] = activation_name(m.activation);
  j["dropout"] = {{"p", m.dropout_p}, {"sites", m.dropout_sites}};
  j["input_scaling"] = {{"mean", json_array(m.in_mean)}, {"std", json_array(m.in_std)}};
  j["output_scaling"] = {{"mean", json_array(m.out_mean)}, {"std", json_array(m.out_std)}};
  json layers = json::array();
  for (const auto& L : m.layers) {
    json W = json::array();
    for (Eigen::Index r = 0; r < L.W.rows(); ++r) {
      std::vector<double> row(L.W.cols());
      for (Eigen::Index k = 0; k < L.W.cols(); ++k) row[k] = L.W(r, k);
      W.push_back(row);
    }
    layers.push_back({{"weight", W}, {"bias", json_array(L.b)}});
  }
  j["layers"] = layers;
  if (!m.prior.empty()) {
    json W = json::array();
    for (Eigen::Index r = 0; r < m.prior.W.rows(); ++r) W.push_back(json_array(m.prior.W.row(r).transpose()));
    j["prior"] = {{"type", m.prior.type}, {"weight", W}, {"bias", json_array(m.prior.b)}};
  }
  return j;
}
}  // namespace

std::string network_sha256(const Mlp& m) { return sha256_hex(network_json(m).dump()); }

json mlp_to_json(const Mlp& m) {
  json j = network_json(m);
  if (!m.prior.empty()) j["prior"]["fit"] = m.prior.fit;
  if (!m.training.empty()) j["training"] = m.training;
  if (m.calibration) {
    const UncertaintyCalibration& c = *m.calibration;
    json cj = {{"network_sha256", c.network_sha256},
               {"inputs", m.input_names},
               {"outputs", m.output_names},
               {"residual",
                {{"frame", "body: along-track, cross-track, heading rate"},
                 {"a", json_array(c.residual.a)},
                 {"b_v2", json_array(c.residual.b)},
                 {"c_omega2", json_array(c.residual.c)}}},
               {"residual_fit", c.residual_fit}};
    if (c.has_scale()) {
      cj["scale"] = json_array(c.scale);
      cj["scale_period"] = c.scale_period;
      cj["scale_fit"] = c.scale_fit;
    }
    if (c.has_intervals()) {
      json q = json::array();
      for (const auto& ql : c.interval_q) q.push_back(std::vector<double>(ql.data(), ql.data() + 3));
      cj["intervals"] = {{"method",
                          "split conformal: q = the ceil((n+1) a)-th smallest |e| / s over the n "
                          "calibration steps, per component (s the calibrated std, heading error wrapped)"},
                         {"levels", c.interval_levels},
                         {"q", q}};
    }
    j["calibration"] = cj;
  }
  return j;
}

void save_mlp(const Mlp& m, const std::string& path) { write_file_atomic(path, mlp_to_json(m).dump(1) + "\n"); }

namespace {

/// training.ranges.<group>.<name> (group "" for training.ranges itself) as [a, b] with a <= b (a
/// pair of counts for rows_near_bound).
Eigen::Vector2d range_pair(const json& t, const std::string& group, const char* name, const std::string& origin) {
  const json& g = group.empty() ? t : t[group];
  const std::string key = "training.ranges." + (group.empty() ? "" : group + ".") + name;
  const json* b = g.is_object() && g.contains(name) ? &g[name] : nullptr;
  const bool counts = group == "rows_near_bound";
  if (!b || !b->is_array() || b->size() != 2 || !(*b)[0].is_number() || !(*b)[1].is_number() ||
      (!counts && !((*b)[0].get<double>() <= (*b)[1].get<double>())) ||
      (counts && !((*b)[0].get<double>() >= 0.0 && (*b)[1].get<double>() >= 0.0)))
    throw InputError(origin + ": " + key + ": expected " +
                     (counts ? "[rows near min, rows near max]" : "[min, max] with min <= max"));
  return {(*b)[0].get<double>(), (*b)[1].get<double>()};
}

}  // namespace

std::optional<CommandRange> trained_command_range(const Mlp& mlp, const std::string& origin) {
  const json& t = mlp.training;
  if (!t.is_object() || !t.contains("ranges")) return std::nullopt;
  const json& g = t["ranges"];
  CommandRange r;
  const char* names[2] = {"v", "omega"};
  r.known_support = g.is_object() && g.contains("rows_near_bound") && g.contains("all_examples");
  for (int i = 0; i < 2; ++i) {
    const Eigen::Vector2d b = range_pair(g, "", names[i], origin);
    r.lo[i] = b[0];
    r.hi[i] = b[1];
    if (!r.known_support) continue;
    const Eigen::Vector2d n = range_pair(g, "rows_near_bound", names[i], origin),
                          a = range_pair(g, "all_examples", names[i], origin);
    r.near_lo[i] = n[0];
    r.near_hi[i] = n[1];
    r.all_lo[i] = a[0];
    r.all_hi[i] = a[1];
  }
  return r;
}

std::string trained_robot(const Mlp& mlp) {
  const json& t = mlp.training;
  return t.is_object() && t.contains("robot") && t["robot"].is_string() ? t["robot"].get<std::string>() : "";
}

}  // namespace dmpc
