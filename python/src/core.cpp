// The Python package's core (pybind11): the controllers, the plant and the number format of the
// C++ library, in-process. Everything is the library's own code; this file only converts.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/mpc/solver.hpp"
#include "dropout_mpc/plant/jackal.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/angles.hpp"
#include "dropout_mpc/util/csv.hpp"

namespace py = pybind11;

namespace dmpc {
namespace {

/// A config file with overrides ("key=json value", as `run --set`), resolved as `run` resolves it.
ExperimentConfig resolved_config(const std::string& path, const std::vector<std::string>& overrides) {
  return load_experiment_config(path, overrides);
}

template <int N>
Eigen::Matrix<double, N, 1> finite_vector(const Eigen::VectorXd& v, const char* what) {
  if (v.size() != N)
    throw InputError(std::string(what) + ": expected " + std::to_string(N) + " numbers, got " + std::to_string(v.size()));
  if (!v.allFinite()) throw InputError(std::string(what) + ": not a finite number");
  return v;
}

/// A controller of the registry on a config, stepped by the caller: the config, its network and
/// the terminal cost live as long as the controller (which keeps references to them).
class PyController {
 public:
  PyController(const std::string& path, const std::vector<std::string>& overrides, const std::string& name)
      : cfg_(resolved_config(path, overrides)), mlp_(load_mlp(cfg_.weights)), name_(name) {
    apply_model_defaults(cfg_, mlp_);
    require_run_layout(cfg_, mlp_);
    controller_spec(name_);  // an unknown name: one line
    tc_ = std::make_unique<RunTerminalCost>(run_terminal_cost(cfg_, mlp_, name_));
    ctrl_ = make_controller(cfg_, mlp_, *tc_, name_);
  }
  PyController(const PyController&) = delete;
  PyController& operator=(const PyController&) = delete;

  py::dict step(const Eigen::VectorXd& x_in) {
    const Vec3 x = finite_vector<3>(x_in, "Controller.step: x");
    StepOutcome out;
    {
      py::gil_scoped_release release;
      out = ctrl_->step(step_, x, false);
    }
    ++step_;
    py::dict d;
    d["u"] = Eigen::Vector2d(out.u);
    d["u_nn"] = Eigen::Vector2d(out.u_nn);
    d["u_ens"] = Eigen::Vector2d(out.u_ens);
    d["mean"] = Eigen::Vector3d(out.mean);
    d["std"] = Eigen::Vector3d(out.std);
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
  void reset() {
    ctrl_->reset();
    step_ = 0;
  }
  const std::string& name() const { return name_; }
  long long steps() const { return step_; }
  double period() const { return cfg_.period; }
  Eigen::Vector3d goal() const { return cfg_.goal; }
  double tolerance() const { return cfg_.tolerance; }
  double max_time() const { return cfg_.max_time; }

 private:
  ExperimentConfig cfg_;
  Mlp mlp_;
  std::string name_;
  std::unique_ptr<RunTerminalCost> tc_;
  std::unique_ptr<Controller> ctrl_;
  long long step_ = 0;
};

/// The config's simulated plant, advanced one control period per step on `run`'s noise stream.
class PyPlant {
 public:
  PyPlant(const std::string& path, const std::vector<std::string>& overrides)
      : cfg_(resolved_config(path, overrides)), plant_(cfg_.plant, cfg_.start) {}
  Eigen::Vector3d step(const Eigen::VectorXd& u_in) {
    const Vec2 u = finite_vector<2>(u_in, "Plant.step: u");
    PlantContact contact;
    plant_.advance(u, static_cast<std::uint64_t>(k_) * cfg_.plant_steps_per_period, cfg_.plant_steps_per_period,
                   cfg_.plant_radius, cfg_.obstacles, contact);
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

}  // namespace
}  // namespace dmpc

PYBIND11_MODULE(_core, m) {
  using namespace dmpc;
  m.doc() = "dropout_mpc's C++ core: controllers, plant and number format";
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      input_error(e.what());
    }
  });
  py::class_<PyController>(m, "Controller")
      .def(py::init<const std::string&, const std::vector<std::string>&, const std::string&>(), py::arg("config"),
           py::arg("overrides") = std::vector<std::string>{}, py::arg("controller") = "dropout_mpc")
      .def("step", &PyController::step, py::arg("x"),
           "One control step from the measured pose x (3,): the applied input and its parts, the members' "
           "inputs, costs, weights and statuses, the predicted next state's mean and std")
      .def("reset", &PyController::reset)
      .def_property_readonly("name", &PyController::name)
      .def_property_readonly("steps", &PyController::steps)
      .def_property_readonly("period", &PyController::period)
      .def_property_readonly("goal", &PyController::goal)
      .def_property_readonly("tolerance", &PyController::tolerance)
      .def_property_readonly("max_time", &PyController::max_time);
  py::class_<PyPlant>(m, "Plant")
      .def(py::init<const std::string&, const std::vector<std::string>&>(), py::arg("config"),
           py::arg("overrides") = std::vector<std::string>{})
      .def("step", &PyPlant::step, py::arg("u"), "One control period under the command u (2,); the new pose")
      .def_property_readonly("state", &PyPlant::state)
      .def_property_readonly("collided", &PyPlant::collided)
      .def_property_readonly("steps", &PyPlant::steps);
  m.def("format_number", &format_double, py::arg("x"), "A number as the run directory's CSV files print it");
  m.def("controller_names", &controller_names);
  m.def(
      "pose_distance",
      [](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
        return pose_difference(finite_vector<3>(a, "pose_distance: a"), finite_vector<3>(b, "pose_distance: b")).norm();
      },
      py::arg("a"), py::arg("b"), "The closed loop's distance to the goal: |(dx, dy, wrapped dtheta)|");
}
