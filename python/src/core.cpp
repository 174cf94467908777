// The Python package's core (pybind11): the controllers, the plant, the network, the closed loop,
// the run directory's names and the sweep's table, all the C++ library's own code; this file
// only converts. The pure-Python side (python/dropout_mpc/*.py) builds DataFrames and statistics.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/control/calibration.hpp"
#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/data/kinematic_fit.hpp"
#include "dropout_mpc/experiment/closed_loop.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/predict.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/experiment/run_directory.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/model/kinematics_map.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/dynamics.hpp"
#include "dropout_mpc/mpc/solver.hpp"
#include "dropout_mpc/plant/plant.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include "dropout_mpc/util/text.hpp"

namespace py = pybind11;

namespace dmpc {
namespace {

using ConstVec = Eigen::Ref<const Eigen::VectorXd>;  // a float64 numpy vector, read in place
/// A state or an input as Python gives it: a one-dimensional array or a sequence of numbers. A
/// (3, 1) or (1, 3) array is refused rather than flattened (pybind11's Eigen caster would take it).
using PyVector = py::array_t<double, py::array::forcecast>;
Eigen::VectorXd one_dimensional(const PyVector& a, const char* what) {
  if (a.ndim() != 1) {
    std::string shape;
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
    throw InputError(std::string(what) + ": expected a one-dimensional array or sequence of numbers, got shape (" +
                     shape + (a.ndim() == 1 ? ",)" : ")"));
  }
  Eigen::VectorXd v(a.shape(0));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v[i] = a.at(i);
  return v;
}

template <int N>
Eigen::Matrix<double, N, 1> finite_vector(const ConstVec& v, const char* what) {
  if (v.size() != N)
    throw InputError(std::string(what) + ": expected " + std::to_string(N) + " numbers, got " +
                     std::to_string(v.size()));
  if (!v.allFinite()) throw InputError(std::string(what) + ": not a finite number");
  return v;
}

/// A config as Python gives it: a path (str or os.PathLike) or a dict (a config document as a
/// JSON file holds it), with `run --set`'s overrides, a list of "key=value" (the package's
/// from_config turns dicts and keyword arguments into that list), and `extra` applied last.
ExperimentConfig config_of(const py::object& config, const py::object& overrides,
                           const std::vector<std::string>& extra = {}) {
  std::vector<std::string> ov;
  if (!overrides.is_none()) {
    if (!py::isinstance<py::list>(overrides) && !py::isinstance<py::tuple>(overrides))
      throw InputError("overrides: expected a list of key=value, got a " +
                       py::str(overrides.get_type().attr("__name__")).cast<std::string>());
    ov = overrides.cast<std::vector<std::string>>();
  }
  ov.insert(ov.end(), extra.begin(), extra.end());
  if (py::isinstance<py::dict>(config)) {
    const std::string text = py::module_::import("json").attr("dumps")(config).cast<std::string>();
    return load_experiment_config(nlohmann::json::parse(text), "(config dict)", ov, "overrides");
  }
  if (config.is_none()) return load_experiment_config(std::string(), ov, "overrides");
  return load_experiment_config(py::module_::import("os").attr("fspath")(config).cast<std::string>(), ov, "overrides");
}

/// A controller of the registry on a config, stepped by the caller: the config, its network and
/// the terminal cost live as long as the controller (which keeps references to them).
class PyController {
 public:
  PyController(const py::object& config, const py::object& overrides, const std::string& name)
      : setup_(setup_run(config_of(config, overrides))), name_(name) {
    controller_spec(name_);  // an unknown name: one line
    ureport_ = resolve_uncertainty(cfg_, mlp_);
    tc_ = std::make_unique<RunTerminalCost>(run_terminal_cost(cfg_, mlp_, name_));
    ctrl_ = make_controller(cfg_, mlp_, *tc_, name_);
  }
  PyController(const PyController&) = delete;
  PyController& operator=(const PyController&) = delete;

  py::dict step(const PyVector& x_in) {
    double ms = 0.0;
    const Vec3 x = finite_vector<3>(one_dimensional(x_in, "Controller.step: x"), "Controller.step: x");
    const StepOutcome out = advance(x, &ms);
    py::dict d;
    d["step_ms"] = ms;
    d["u"] = Eigen::Vector2d(out.u);
    d["u_nn"] = Eigen::Vector2d(out.u_nn);
    d["u_ens"] = Eigen::Vector2d(out.u_ens);
    d["mean"] = Eigen::Vector3d(out.mean);
    d["std"] = Eigen::Vector3d(out.std);
    // What uncertainty.csv's std_* and interval columns report for this prediction (the run's
    // uncertainty model, at the measured heading and the applied input).
    const Vec3 sd = reported_std(ureport_, out.std, x[2], out.u[0], out.u[1]);
    d["reported_std"] = Eigen::Vector3d(sd);
    d["uncertainty_model"] = uncertainty_model_name(ureport_.model);
    py::dict intervals;
    for (std::size_t l = 0; l < ureport_.interval_levels.size(); ++l) {
      const Vec3 half = ureport_.interval_q[l].cwiseProduct(sd);
      intervals[py::float_(ureport_.interval_levels[l])] =
          py::make_tuple(Eigen::Vector3d(out.mean - half), Eigen::Vector3d(out.mean + half));
    }
    d["intervals"] = intervals;
    d["mean_velocity"] = Eigen::Vector2d(out.mean_velocity);
    d["std_velocity"] = Eigen::Vector2d(out.std_velocity);
    d["solved_pose"] = Eigen::Vector3d(out.solved_pose);
    d["velocity"] = Eigen::Vector2d(out.velocity);
    d["nn_cost"] = out.nn.cost;
    d["nn_status"] = status_name(out.nn.status);
    const Eigen::Index M = static_cast<Eigen::Index>(out.members.size());
    Eigen::MatrixXd u0(M, 2);
    Eigen::VectorXd cost(M), weight(M);
    py::list status;
    for (Eigen::Index i = 0; i < M; ++i) {
      const MemberOutcome& m = out.members[static_cast<std::size_t>(i)];
      u0.row(i) = m.u0.transpose();
      cost[i] = m.cost;
      weight[i] = m.weight;
      status.append(status_name(m.status));
    }
    d["members_u0"] = u0;
    d["members_cost"] = cost;
    d["members_weight"] = weight;
    d["members_status"] = status;
    return d;
  }
  /// The step alone, for the per-call overhead benchmark: the applied input only.
  Eigen::Vector2d step_input(const PyVector& x_in) {
    const char* what = "Controller.step_input: x";
    return advance(finite_vector<3>(one_dimensional(x_in, what), what), nullptr).u;
  }
  void reset() {
    ctrl_->reset();
    step_ = 0;
  }
  const std::string& name() const { return name_; }
  long long steps() const { return step_; }
  double period() const { return cfg_.period; }
  Eigen::Vector3d goal() const { return cfg_.goal; }
  Eigen::Vector3d start() const { return cfg_.start; }
  double tolerance() const { return cfg_.tolerance; }
  double max_time() const { return cfg_.max_time; }
  int delay_periods() const { return cfg_.delay_periods; }
  py::object config() const { return py::module_::import("json").attr("loads")(cfg_.resolved.dump()); }

 private:
  /// One step of the controller from x without the GIL, timed as run_closed_loop times a step
  /// (metrics.json's step_time_ms) into *ms when given.
  StepOutcome advance(const Vec3& x, double* ms) {
    StepOutcome out;
    {
      py::gil_scoped_release release;
      const auto t0 = std::chrono::steady_clock::now();
      out = ctrl_->step(step_, x, false);
      if (ms) *ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    ++step_;
    return out;
  }

  RunSetup setup_;  // run's setup (setup_run): the controller keeps references to its config and network
  ExperimentConfig& cfg_ = setup_.cfg;
  Mlp& mlp_ = setup_.mlp;
  std::string name_;
  UncertaintyReport ureport_;
  std::unique_ptr<RunTerminalCost> tc_;
  std::unique_ptr<Controller> ctrl_;
  long long step_ = 0;
};

/// The config's simulated plant, advanced one control period per step on `run`'s noise stream.
class PyPlant {
 public:
  PyPlant(const py::object& config, const py::object& overrides)
      : cfg_(config_of(config, overrides)), plant_(cfg_.plant, cfg_.start) {}
  Eigen::Vector3d step(const PyVector& u_in) {
    const Vec2 u = finite_vector<2>(one_dimensional(u_in, "Plant.step: u"), "Plant.step: u");
    const PlantContact contact = advance_plant_period(plant_, cfg_, k_, u);
    ++k_;
    collided_ = collided_ || contact.contact_substep > 0;
    return plant_.state();
  }
  Eigen::Vector3d state() const { return plant_.state(); }
  bool collided() const { return collided_; }
  long long steps() const { return k_; }

 private:
  ExperimentConfig cfg_;
  Plant plant_;
  long long k_ = 0;
  bool collided_ = false;
};

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Rows = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// A weights file: `predict`'s rows, and the dynamics' rates and Jacobian as the MPC sees them.
class PyModel {
 public:
  explicit PyModel(const std::string& path)
      : path_(path), mlp_(load_mlp(path)), predictor_(std::make_unique<Predictor>(mlp_)) {
    if (const auto map = KinematicsMap::try_of(mlp_)) state_dim_ = map->has_velocity() ? 5 : 3;
    if (state_dim_ == 3) dyn3_ = std::make_unique<NetworkDynamics>(mlp_);
    if (state_dim_ == 5) dyn5_ = std::make_unique<VelocityNetworkDynamics>(mlp_, path_);
  }
  /// X: (N, columns) or one row (columns,). forward: the full network; predict: MC dropout.
  RowMajor forward(const Rows& X) { return run(X, 0, 0, "Model.forward").full; }
  py::tuple predict(const Rows& X, int samples, std::uint64_t seed) {
    if (samples < 1)
      throw InputError("Model.predict: samples: expected K >= 1, got " + std::to_string(samples) +
                       " (Model.forward gives the full network)");
    Out o = run(X, samples, seed, "Model.predict");
    return py::make_tuple(std::move(o.mean), std::move(o.std));
  }
  /// The rates f(x, u) of the controller's dynamics, and df/dx, df/du.
  py::tuple jacobian(const PyVector& x_in, const PyVector& u_in_py) {
    const Eigen::VectorXd x = one_dimensional(x_in, "Model.jacobian: x"),
                          u_in = one_dimensional(u_in_py, "Model.jacobian: u");
    if (state_dim_ == 0)
      throw InputError(path_ + ": Model.jacobian: not a kinematics model (its inputs are not a kinematics map's)");
    const Vec2 u = finite_vector<2>(u_in, "Model.jacobian: u");
    if (dyn3_) {
      Mat3 Fx;
      Mat32 Fu;
      const Vec3 f = dyn3_->f(finite_vector<3>(x, "Model.jacobian: x (x, y, theta)"), u, Fx, Fu);
      return py::make_tuple(Eigen::VectorXd(f), Eigen::MatrixXd(Fx), Eigen::MatrixXd(Fu));
    }
    MatN<5, 5> Fx;
    MatN<5, 2> Fu;
    const Vec5 f = dyn5_->f(finite_vector<5>(x, "Model.jacobian: x (x, y, theta, v_b, omega_b)"), u, Fx, Fu);
    return py::make_tuple(Eigen::VectorXd(f), Eigen::MatrixXd(Fx), Eigen::MatrixXd(Fu));
  }
  const std::vector<std::string>& columns() const { return predictor_->columns(); }
  const std::vector<std::string>& outputs() const { return predictor_->outputs(); }
  int state_dim() const { return state_dim_; }
  double dropout_p() const { return mlp_.dropout_p; }
  std::string sha256() const { return network_sha256(mlp_); }
  const std::string& path() const { return path_; }

 private:
  struct Out {
    RowMajor full, mean, std;
  };
  Out run(const Rows& X, int samples, std::uint64_t seed, const char* who) {
    const std::size_t cols = predictor_->columns().size(), n_out = predictor_->outputs().size();
    if (X.ndim() != 1 && X.ndim() != 2)
      throw InputError(std::string(who) + ": X: expected (N, " + std::to_string(cols) + ") numbers, got " +
                       std::to_string(X.ndim()) + " dimensions");
    const std::size_t n = X.ndim() == 1 ? 1 : static_cast<std::size_t>(X.shape(0));
    const std::size_t c = static_cast<std::size_t>(X.ndim() == 1 ? X.shape(0) : X.shape(1));
    if (c != cols)
      throw InputError(std::string(who) + ": X: expected " + std::to_string(cols) + " columns (" +
                       join(columns(), ",") + "), got " + std::to_string(c));
    const double* data = X.data();
    for (std::size_t i = 0; i < n * cols; ++i)
      if (!std::isfinite(data[i]))
        throw InputError(std::string(who) + ": X: row " + std::to_string(i / cols) + ": not a finite number");
    Out o{RowMajor(n, n_out), RowMajor(samples > 0 ? n : 0, n_out), RowMajor(samples > 0 ? n : 0, n_out)};
    {
      py::gil_scoped_release release;
      for (std::size_t r = 0; r < n; ++r)
        predictor_->predict(data + r * cols, r, samples, seed, o.full.data() + r * n_out,
                            samples > 0 ? o.mean.data() + r * n_out : nullptr,
                            samples > 0 ? o.std.data() + r * n_out : nullptr);
    }
    return o;
  }
  std::string path_;
  Mlp mlp_;
  std::unique_ptr<Predictor> predictor_;
  int state_dim_ = 0;
  std::unique_ptr<NetworkDynamics> dyn3_;  ///< the controller's dynamics, for jacobian
  std::unique_ptr<VelocityNetworkDynamics> dyn5_;
};

/// True when a Python signal handler raised (its exception is then set); called without the GIL.
bool python_signal_pending() {
  py::gil_scoped_acquire gil;
  return PyErr_CheckSignals() != 0;
}

/// `run` in-process: the config's controllers in closed loop, the run directory written as the
/// CLI writes it. Returns the run directory.
std::string run_in_process(const py::object& config, const py::object& overrides, const py::object& out, bool force) {
  // out: as `run --out`, output.dir set last, through the config's own validation.
  std::vector<std::string> extra;
  if (!out.is_none())
    extra.push_back("output.dir=" +
                    nlohmann::json(py::module_::import("os").attr("fspath")(out).cast<std::string>()).dump());
  const ExperimentConfig cfg = config_of(config, overrides, extra);
  // Ctrl-C: the interpreter's SIGINT handler only sets a flag, run by PyErr_CheckSignals on the
  // main thread. The closed loop polls it every 50 ms (taking the GIL for a moment); a
  // KeyboardInterrupt then stops the run, which removes its partial directory, and propagates.
  const py::module_ threading = py::module_::import("threading");
  const bool main_thread = threading.attr("current_thread")().is(threading.attr("main_thread")());
  try {
    py::gil_scoped_release release;
    const InterruptPoll poll(main_thread ? &python_signal_pending : nullptr, 50.0);
    run_experiment(cfg, force, nullptr, "force=True");
  } catch (const Interrupted&) {
    if (PyErr_Occurred()) throw py::error_already_set();  // the handler's exception, KeyboardInterrupt
    throw;
  }
  return cfg.out_dir;
}

py::dict run_dir_names() {
  // Everything from the table of run files (run_directory.hpp); Python spells no file or column.
  py::dict files, columns;
  py::list table;
  for (const run_dir::RunFile& f : run_dir::run_files()) {
    files[f.key] = f.name;
    if (f.columns) columns[f.name] = f.columns();
    py::dict row;
    row["key"] = f.key;
    row["name"] = f.name;
    row["scope"] = f.scope == run_dir::Scope::Run ? "run" : "controller";
    row["required_since"] = f.required_since >= 0 ? py::object(py::int_(f.required_since)) : py::object(py::none());
    row["written_by"] = f.written_by;
    table.append(row);
  }
  py::dict d;
  d["files"] = files;
  d["columns"] = columns;
  d["run_files"] = table;
  d["format_version"] = run_dir::kFormatVersion;
  d["uncertainty_velocity_columns"] = run_dir::uncertainty_velocity_columns();
  d["controller_files"] = run_dir::controller_files();
  return d;
}

py::dict sweep_table(const std::string& dir) {
  const SweepTable t = gather_sweep(dir);
  py::list rows;
  for (const SweepRow& r : t.rows) {
    py::dict row;
    row["scenario"] = r.scenario;
    row["job"] = r.job;
    row["seed"] = r.seed;
    row["params"] = r.params;
    row["ran"] = r.ran;
    row["warnings"] = r.warnings;
    row["value"] = r.value;
    rows.append(row);
  }
  py::dict d;
  d["keys"] = t.keys;
  d["controllers"] = t.controllers;
  d["metrics"] = t.metrics;
  d["rows"] = rows;
  return d;
}

/// The unicycle with slip fitted by least squares (data/kinematic_fit.hpp), on equal-length arrays.
py::tuple fit_slip(const ConstVec& theta, const ConstVec& v, const ConstVec& omega, const ConstVec& xdot,
                   const ConstVec& ydot, const ConstVec& thetadot) {
  const Eigen::Index n = theta.size();
  for (const ConstVec* a : {&v, &omega, &xdot, &ydot, &thetadot})
    if (a->size() != n) throw InputError("fit_unicycle_slip: the arrays differ in length");
  std::vector<Example> data(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    Example& e = data[static_cast<std::size_t>(i)];
    e.x = e.y = 0.0;
    e.theta = theta[i];
    e.v = v[i];
    e.omega = omega[i];
    e.xdot = xdot[i];
    e.ydot = ydot[i];
    e.thetadot = thetadot[i];
  }
  const SlipFit f = fit_unicycle_slip(data);
  return py::make_tuple(f.slip_v, f.slip_omega);
}

}  // namespace
}  // namespace dmpc

PYBIND11_MODULE(_core, m) {
  using namespace dmpc;
  m.doc() = "dropout_mpc's C++ core: controllers, plant, network, closed loop and run directory";
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    }
  });
  py::class_<PyController>(m, "Controller")
      .def(py::init<const py::object&, const py::object&, const std::string&>(), py::arg("config"),
           py::arg("overrides") = py::none(), py::arg("controller") = "dropout_mpc")
      .def("step", &PyController::step, py::arg("x"),
           "One control step from the measured pose x (3,): the applied input and its parts, the members' "
           "inputs, costs, weights and statuses, the predicted next state's mean, std and intervals")
      .def("step_input", &PyController::step_input, py::arg("x"), "step(x)'s applied input u only")
      .def("reset", &PyController::reset)
      .def_property_readonly("name", &PyController::name)
      .def_property_readonly("steps", &PyController::steps)
      .def_property_readonly("period", &PyController::period)
      .def_property_readonly("goal", &PyController::goal)
      .def_property_readonly("start", &PyController::start)
      .def_property_readonly("tolerance", &PyController::tolerance)
      .def_property_readonly("max_time", &PyController::max_time)
      .def_property_readonly("delay_periods", &PyController::delay_periods)
      .def_property_readonly("config", &PyController::config, "the resolved config (as config.json holds it)");
  py::class_<PyPlant>(m, "Plant")
      .def(py::init<const py::object&, const py::object&>(), py::arg("config"), py::arg("overrides") = py::none())
      .def("step", &PyPlant::step, py::arg("u"), "One control period under the command u (2,); the new pose")
      .def_property_readonly("state", &PyPlant::state)
      .def_property_readonly("collided", &PyPlant::collided)
      .def_property_readonly("steps", &PyPlant::steps);
  py::class_<PyModel>(m, "Model")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def("forward", &PyModel::forward, py::arg("X"), "The full network's outputs for rows X (N, columns)")
      .def("predict", &PyModel::predict, py::arg("X"), py::arg("samples"), py::arg("seed") = 0,
           "(mean, std) over K MC-dropout masks for rows X (N, columns); mask k of row r from (seed, r, k), as "
           "`dropout_mpc predict`")
      .def("jacobian", &PyModel::jacobian, py::arg("x"), py::arg("u"),
           "(f, df/dx, df/du) of the controller's dynamics at state x (3 or 5) and input u (2)")
      .def_property_readonly("columns", &PyModel::columns)
      .def_property_readonly("outputs", &PyModel::outputs)
      .def_property_readonly("state_dim", &PyModel::state_dim, "3 or 5 for a kinematics model, 0 otherwise")
      .def_property_readonly("dropout_p", &PyModel::dropout_p)
      .def_property_readonly("network_sha256", &PyModel::sha256)
      .def_property_readonly("path", &PyModel::path);
  m.def("run", &run_in_process, py::arg("config"), py::arg("overrides") = py::none(), py::arg("out") = py::none(),
        py::arg("force") = false);
  m.def("run_dir_names", &run_dir_names);
  m.def("check_complete", [](const std::string& run) {
    const run_dir::Completeness c = run_dir::check_complete(run);
    return py::make_tuple(c.complete, c.reason);
  });
  m.def("sweep_table", &sweep_table, py::arg("dir"));
  m.def("fit_unicycle_slip", &fit_slip, py::arg("theta"), py::arg("v"), py::arg("omega"), py::arg("xdot"),
        py::arg("ydot"), py::arg("thetadot"));
  m.def("excess_kurtosis", &excess_kurtosis, py::arg("values"),
        "m4 / m2^2 - 3 of the finite values (control/calibration.hpp), NaN for fewer than 2 or m2 = 0");
  m.def("format_number", &format_double, py::arg("x"), "A number as the run directory's CSV files print it");
  m.def("controller_names", &controller_names);
  m.def(
      "pose_distance",
      [](const ConstVec& a, const ConstVec& b) {
        return pose_difference(finite_vector<3>(a, "pose_distance: a"), finite_vector<3>(b, "pose_distance: b")).norm();
      },
      py::arg("a"), py::arg("b"), "The closed loop's distance to the goal: |(dx, dy, wrapped dtheta)|");
}
