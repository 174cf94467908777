#include "dropout_mpc/experiment/config_keys.hpp"

#include <climits>
#include <sstream>
#include <stdexcept>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/data/datagen.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/model/trainer.hpp"
#include "dropout_mpc/plant/plant_keys.hpp"

namespace dmpc {

namespace {

using K = ConfigKey::Kind;
using C = ExperimentConfig;
using B = BoundKey<C>;

// The one table of the run config's keys: one declaration per key, in the reference's order. It
// is longer than a function should be because it is a table, not logic (each entry is a key's
// default, range, docs line and member).
BoundSchema<C> build() {
  using namespace keys;
  BoundSchema<C> v;
  auto add = [&](ConfigKey k, auto get) { v.push_back(bind<C>(std::move(k), get)); };
  add(text("model.weights", "\"data/jackal_mlp.json\"", true, "weights file (relative to the working directory)"),
      DMPC_MEMBER(weights));
  add(text("scenario.name", "\"custom\"", false, "the scenario's name: a sweep's directory per scenario"),
      DMPC_MEMBER(scenario));
  add(vec("scenario.start", "[0.0, 0.0, 0.0]", 3, "start pose (x [m], y [m], theta [rad]); inside mpc.x_min/x_max"),
      DMPC_MEMBER(start));
  add(vec("scenario.goal", "[0.0, 1.0, 0.0]", 3, "goal pose x_ref (x [m], y [m], theta [rad])"), DMPC_MEMBER(goal));
  add(added_later(vec("scenario.goal_velocity", "[0.0, 0.0]", 2,
                      "a velocity-state model's goal velocity state (v_b [m/s], omega_b [rad/s]): 0 stops at the goal; "
                      "read only for such a model")),
      DMPC_MEMBER(goal_velocity));
  add(positive("scenario.tolerance", "0.05", "goal reached when ||x - x_ref|| <= tolerance (heading wrapped)"),
      DMPC_MEMBER(tolerance));
  add(positive("scenario.max_time", "20.0", "[s] time limit of the run"), DMPC_MEMBER(max_time));
  ConfigKey ob;
  ob.key = "scenario.obstacles";
  ob.kind = K::Obstacles;
  ob.def = "[]";
  ob.meaning =
      "circular obstacles [{\"center\": [x, y], \"radius\": r}] [m]: the plant ends a run at the first "
      "contact (a failure), the MPCs keep their predicted footprints clear; start and goal must be clear";
  B obstacles = unbound<C>(ob);
  obstacles.read = [](const KeyedReader& k, C& c) { c.obstacles = read_obstacles(k, "scenario.obstacles"); };
  obstacles.same = [](const C& a, const C& b) { return a.obstacles.size() == b.obstacles.size(); };
  v.push_back(obstacles);
  add(positive("plant.dt", "0.01", "[s] RK4 step of the simulated plant"), DMPC_MEMBER(plant.dt));
  for (const BoundKey<PlantParams>& p : plant_model_keys()) v.push_back(nested<C>(p, DMPC_MEMBER(plant)));
  add(integer("plant.seed", "0", 0, static_cast<double>(INT64_MAX),
              "seed of the plant noise (the same sequence for every controller)"),
      DMPC_MEMBER(plant.seed));
  add(nonnegative("plant.radius", "0.333",
                  "[m] the robot's footprint radius: the circle around the Jackal's 508 x 430 mm base "
                  "(Clearpath's spec), half its diagonal; the MPCs use the same radius"),
      DMPC_MEMBER(plant_radius));
  add(text("plant.robot", "\"jackal\"", true,
           "the robot simulated: `run` warns when the weights file's training.robot names another"),
      DMPC_MEMBER(robot));
  add(positive("control.period", "0.1", "[s] control period; an integer multiple of plant.dt"), DMPC_MEMBER(period));
  add(added_later(
          nonnegative("control.delay", "0.0",
                      "[s] the actuation delay the controllers compensate: each predicts the measured state forward "
                      "over it with its own model and the commands already sent, and solves from there; a whole number "
                      "of control periods (0: none; the simulated plant's own delay is plant.delay)")),
      DMPC_MEMBER(control_delay));
  add(integer("mpc.horizon", "20", 1, 1000, "N, the prediction horizon in steps"), DMPC_MEMBER(mpc.N));
  add(positive("mpc.dt", "0.1", "[s] the prediction step"), DMPC_MEMBER(mpc.dt));
  v.push_back(bind_enum<C>(choice("mpc.integrator", "\"euler\"", {}, "the prediction's integrator (euler: the paper)"),
                           integrator_names(), DMPC_MEMBER(mpc.integrator)));
  add(vec("mpc.Q", "[10.0, 10.0, 1.0]", 3, "diagonal state weight", 0.0, true), DMPC_MEMBER(mpc.Q));
  add(added_later(vec("mpc.Q_velocity", "[0.0, 0.0]", 2,
                      "diagonal weight of the velocity state (v_b, omega_b) of a velocity-state model, its Q being "
                      "(mpc.Q, mpc.Q_velocity) (0: the velocity is free, as a kinematic model's)",
                      0.0)),
      DMPC_MEMBER(mpc.Q_velocity));
  add(vec("mpc.R", "[0.1, 0.1]", 2, "diagonal input weight", 0.0, true), DMPC_MEMBER(mpc.R));
  add(vec("mpc.R_delta", "[0.0, 0.0]", 2,
          "diagonal input-rate weight D: each knot adds (u_k - u_{k-1})' D (u_k - u_{k-1}), u_{-1} the input applied "
          "at the previous step (0: none)",
          0.0),
      DMPC_MEMBER(mpc.R_delta));
  {
    ConfigKey d = vec("mpc.du_max", "[null, null]", 2,
                      "rate limits [m/s^2, rad/s^2]: |u_k - u_{k-1}| <= du_max x mpc.dt per input (null or \"inf\": "
                      "none; the robot's acceleration limits)");
    d.kind = K::BoundVector;
    B b = unbound<C>(d);
    b.read = [](const KeyedReader& k, C& c) { c.mpc.du_max = k.bound_vector("mpc.du_max", INFINITY); };
    b.same = [](const C& a, const C& c) { return (a.mpc.du_max.array() == c.mpc.du_max.array()).all(); };
    v.push_back(b);
  }
  v.push_back(bind_enum<C>(choice("mpc.terminal_cost.type", "\"dare\"", {},
                                  "dare: P from the DARE of the full network linearized at (x_ref, 0), falling back "
                                  "to scale Q; scaled_Q: always P = scale Q"),
                           terminal_cost_names(), DMPC_MEMBER(terminal_cost.type)));
  add(positive("mpc.terminal_cost.scale", "50.0", "P = scale Q when the DARE is not used"),
      DMPC_MEMBER(terminal_cost.scale));
  add(positive("mpc.terminal_cost.max_ratio", "100.0",
               "a DARE P whose largest eigenvalue exceeds max_ratio x max(Q) is refused (fallback: scale Q)"),
      DMPC_MEMBER(terminal_cost.max_ratio));
  v.push_back(bind_enum<C>(choice("mpc.terminal_constraint.type", "\"none\"", {},
                                  "none, equality (e_N = 0, eq. 7) or ball (||e_N|| <= radius); box_ddp supports none "
                                  "only"),
                           terminal_constraint_names(), DMPC_MEMBER(mpc.terminal)));
  add(positive("mpc.terminal_constraint.radius", "0.05", "[m] the ball's radius"), DMPC_MEMBER(mpc.ball_radius));
  add(positive("mpc.terminal_constraint.tol", "0.0001", "SLSQP's constraint tolerance and the threshold of \"met\""),
      DMPC_MEMBER(mpc.terminal_tol));
  add(nonnegative("mpc.obstacle_margin", "0.05",
                  "[m] every controller's safety margin: predicted footprints keep this clear of obstacles "
                  "(the cautious controller adds k sigma to it)"),
      DMPC_MEMBER(mpc.obstacle_margin));
  add(positive("mpc.obstacle_tol", "0.001",
               "[m] a solve is feasible when no predicted footprint enters an obstacle by more (box_ddp's "
               "augmented-Lagrangian stop; SLSQP gets a tenth of it as its constraint tolerance)"),
      DMPC_MEMBER(mpc.obstacle_tol));
  add(vec("mpc.u_min", "[-1.0, -1.5]", 2, "lower input bound of the NLP [m/s, rad/s]; u_min < u_max"),
      DMPC_MEMBER(mpc.u_min));
  add(vec("mpc.u_max", "[1.0, 1.5]", 2, "upper input bound of the NLP [m/s, rad/s]"), DMPC_MEMBER(mpc.u_max));
  v.push_back(bind_enum<C>(choice("mpc.input_bounds", "\"config\"", {},
                                  "config: the NLP's input box is u_min/u_max; model_range: u_min/u_max cut to the "
                                  "commands the network was trained on (the weights file's training.ranges)"),
                           input_bounds_names(), DMPC_MEMBER(input_bounds)));
  for (const bool upper : {false, true}) {
    ConfigKey x =
        upper ? vec("mpc.x_max", "[null, null, null]", 3, "upper state bound on x_1..x_N (null or \"inf\": none)")
              : vec("mpc.x_min", "[null, null, null]", 3,
                    "lower state bound on x_1..x_N (null or \"-inf\": none; SLSQP only); x_min < x_max");
    x.kind = K::BoundVector;
    B b = unbound<C>(x);
    b.read = [upper](const KeyedReader& k, C& c) {
      (upper ? c.mpc.x_max : c.mpc.x_min) =
          k.bound_vector(upper ? "mpc.x_max" : "mpc.x_min", upper ? INFINITY : -INFINITY);
    };
    b.same = [upper](const C& a, const C& c) {
      return upper ? (a.mpc.x_max.array() == c.mpc.x_max.array()).all()
                   : (a.mpc.x_min.array() == c.mpc.x_min.array()).all();
    };
    v.push_back(b);
  }
  add(vec("mpc.initial_guess", "[0.3, 0.3]", 2,
          "the first step's guess at every knot (breaks the u = 0 stationary point)"),
      DMPC_MEMBER(ensemble.initial_guess));
  v.push_back(bind_enum<C>(choice("mpc.solver.method", "\"box_ddp\"", {},
                                  "the member solver: box_ddp (control-limited DDP, to convergence) or slsqp (NLopt "
                                  "LD_SLSQP, options below); what a solver cannot solve is refused naming this key"),
                           solver_method_names(), DMPC_MEMBER(mpc.solver.method)));
  add(nonnegative("mpc.solver.slsqp.xtol_rel", "1e-06", "SLSQP's relative input tolerance (0 = unset)"),
      DMPC_MEMBER(mpc.solver.slsqp.xtol_rel));
  add(nonnegative("mpc.solver.slsqp.ftol_rel", "1e-08", "SLSQP's relative cost tolerance (0 = unset)"),
      DMPC_MEMBER(mpc.solver.slsqp.ftol_rel));
  add(integer("mpc.solver.slsqp.maxeval", "15", 0, 100000000,
              "SLSQP's evaluation budget per solve (0 = unset; 1000: converged); one criterion must be set"),
      DMPC_MEMBER(mpc.solver.slsqp.maxeval));
  add(nonnegative("mpc.solver.slsqp.maxtime", "0.0",
                  "[s] SLSQP's time limit per solve (0 = unset; a limit makes results machine-dependent)"),
      DMPC_MEMBER(mpc.solver.slsqp.maxtime));
  add(positive("mpc.solver.slsqp.objective_scale", "1.0", "SLSQP minimizes scale x J"),
      DMPC_MEMBER(mpc.solver.slsqp.objective_scale));
  add(integer("mpc.solver.slsqp.blocking.free", "8", 0, 1000000, "move blocking: knots 0..free-1 have their own input"),
      DMPC_MEMBER(mpc.solver.slsqp.blocking.free));
  add(integer("mpc.solver.slsqp.blocking.length", "3", 1, 1000000,
              "move blocking: the later knots share one input per length knots (1: design.md's unblocked NLP)"),
      DMPC_MEMBER(mpc.solver.slsqp.blocking.length));
  v.push_back(bind_enum<C>(choice("mpc.solver.box_ddp.hessian", "\"exact\"", {},
                                  "exact (Newton, with the network's second derivatives; euler only) or gauss_newton"),
                           hessian_names(), DMPC_MEMBER(mpc.solver.box_ddp.hessian)));
  add(integer("mpc.solver.box_ddp.max_iter", "100", 1, 100000000, "iteration cap per solve"),
      DMPC_MEMBER(mpc.solver.box_ddp.max_iter));
  add(nonnegative("mpc.solver.box_ddp.grad_tol", "1e-06",
                  "converged when the projected gradient <= grad_tol max(1, J)"),
      DMPC_MEMBER(mpc.solver.box_ddp.grad_tol));
  add(nonnegative("mpc.solver.box_ddp.ftol_rel", "1e-09",
                  "or when a full unregularized step's first-order gain <= ftol_rel max(1, J)"),
      DMPC_MEMBER(mpc.solver.box_ddp.ftol_rel));
  add(number("mpc.solver.box_ddp.accept", "0.1", 0.0, true, "Armijo fraction of the predicted decrease", 1.0, true),
      DMPC_MEMBER(mpc.solver.box_ddp.accept));
  add(integer("mpc.solver.box_ddp.line_search_steps", "10", 1, 60, "step lengths tried: alpha = 1, 1/2, ..."),
      DMPC_MEMBER(mpc.solver.box_ddp.line_search_steps));
  add(positive("mpc.solver.box_ddp.reg_min", "0.001", "Levenberg-Marquardt mu's floor; reg_min < reg_max"),
      DMPC_MEMBER(mpc.solver.box_ddp.reg_min));
  add(positive("mpc.solver.box_ddp.reg_max", "100000000.0", "mu's cap: a solve whose mu exceeds it stops (stalled)"),
      DMPC_MEMBER(mpc.solver.box_ddp.reg_max));
  add(positive("mpc.solver.box_ddp.polish_mu", "0.01",
               "with the rate terms, a failed step at mu >= polish_mu starts the SQP polish (once per solve)"),
      DMPC_MEMBER(mpc.solver.box_ddp.polish_mu));
  add(positive("mpc.solver.box_ddp.al.rho", "100.0", "obstacles: the augmented Lagrangian's first penalty rho"),
      DMPC_MEMBER(mpc.solver.box_ddp.al_rho));
  add(number("mpc.solver.box_ddp.al.growth", "10.0", 1.0, true,
             "rho's factor after an outer iteration that did not quarter the violation"),
      DMPC_MEMBER(mpc.solver.box_ddp.al_growth));
  add(positive("mpc.solver.box_ddp.al.rho_max", "1000000.0",
               "rho's cap (>= al.rho): an infeasible problem ends as a finite penalty problem"),
      DMPC_MEMBER(mpc.solver.box_ddp.al_rho_max));
  add(integer("mpc.solver.box_ddp.al.max_outer", "10", 1, 1000,
              "outer iterations cap (multiplier updates); a solve still infeasible after it ends maxeval"),
      DMPC_MEMBER(mpc.solver.box_ddp.al_max_outer));
  add(integer("ensemble.M", "10", 0, 10000, "Monte-Carlo-dropout members (0: neural MPC only)"),
      DMPC_MEMBER(ensemble.M));
  ConfigKey p =
      number("ensemble.dropout_p", "null", 0.0, false,
             "the members' dropout probability at the weights file's sites; null: the file's dropout.p", 1.0, true);
  p.nullable = true;
  v.push_back(unbound<C>(p));
  add(positive("ensemble.kappa", "1.0", "vote temperature: w_i = exp(-z_i / kappa)"), DMPC_MEMBER(ensemble.kappa));
  add(nonnegative("ensemble.lambda", "0.7", "blend u = sat(lambda u_nn + xi u_ens); <= 1 when xi is null"),
      DMPC_MEMBER(ensemble.lambda));
  ConfigKey xi = nonnegative("ensemble.xi", "null", "the ensemble input's weight; null: 1 - lambda");
  xi.nullable = true;
  v.push_back(unbound<C>(xi));
  add(integer("ensemble.seed", "0", 0, static_cast<double>(INT64_MAX),
              "dropout masks are drawn from (seed, step, member)"),
      DMPC_MEMBER(ensemble.seed));
  add(integer("ensemble.threads", "0", 0, 1024, "solver threads (0: all cores); results do not depend on it"),
      DMPC_MEMBER(ensemble.threads));
  v.push_back(
      unbound<C>(choice("ensemble.warm_start", "null", enum_choices(warm_start_names()),
                        "own (each solve's previous solution, shifted), full_network (members start at this "
                        "step's full-network solution) or feedback (the full network's previous solution rolled "
                        "out through its feedback gains; needs a solver that gives them: box_ddp); null: "
                        "feedback where the solver gives gains, else own",
                        true)));
  add(nonnegative("ensemble.cautious_k", "2.0",
                  "cautious_dropout_mpc: obstacle margin at knot k = cautious_k x the members' largest "
                  "position std there (2: about 97.7 % one-sided, 95 % two-sided, under a Gaussian reading)"),
      DMPC_MEMBER(ensemble.cautious_k));
  ConfigKey c;
  c.key = "controllers";
  c.kind = K::Names;
  c.def = "[\"neural_mpc\", \"dropout_mpc\"]";
  c.choices = controller_names();
  c.meaning =
      "the controllers a run drives, in order, on the same noise (oracle_mpc: the plant's own noise-free "
      "model; cautious_dropout_mpc: obstacle margins k sigma; scenario_mpc: one input against all members, SLSQP; "
      "mean_vote_mpc: Dropout MPC with every voting member weighed the same)";
  add(c, DMPC_MEMBER(controllers));
  v.push_back(
      unbound<C>(choice("uncertainty.model", "null", {"epistemic", "predictive", "calibrated"},
                        "what std_* reports; null: the best the weights file supports. The closed loop does not "
                        "depend on it",
                        true)));
  add(text("output.dir", "\"results/run\"", true, "the run directory"), DMPC_MEMBER(out_dir));
  add(integer_list("output.horizons", "[]", 0, "steps whose predicted horizons go to horizons.csv"),
      DMPC_MEMBER(horizon_steps));
  return v;
}

}  // namespace

const BoundSchema<ExperimentConfig>& bound_config_keys() {
  static const BoundSchema<ExperimentConfig> keys = build();
  return keys;
}

const ConfigSchema& config_keys() {
  static const ConfigSchema keys = declarations(bound_config_keys());
  return keys;
}

const ConfigKey& config_key(const std::string& key) { return find_key(config_keys(), key); }

std::string config_keys_text() {
  std::ostringstream o;
  o << schema_text(config_keys()) << "\n# train --config (configs/train.json)\n"
    << schema_text(train_config_keys()) << "\n# generate-data --config (configs/datagen.json)\n"
    << schema_text(datagen_config_keys()) << "\n# sweep --config (configs/sweep_M_lambda.json)\n"
    << schema_text(sweep_file_keys());
  return o.str();
}

std::string config_keys_markdown() {
  std::ostringstream o;
  o << "# Config keys\n\n"
       "Generated by `dropout_mpc config --list --markdown` from the declarations (`src/experiment/config_keys.cpp` "
       "for the experiment config, `src/model/trainer.cpp` for `train`'s, `src/data/datagen.cpp` for "
       "`generate-data`'s), where each key is declared once; a test checks that this file is that output. A config "
       "file (JSON) gives only what differs from the defaults, nested by the dotted name's parts. Unknown keys, "
       "wrong types and out-of-range values are refused with one line naming the file and the key, and exit 2.\n\n"
       "## Experiment config (`run`, `sweep`, `audit`, `calibrate`)\n\n"
       "`--set key=value` overrides one key (the value is JSON, or a bare string); an object value merges into "
       "the config's object key by key (`--set 'plant={\"radius\": 1.0}'` keeps the other plant keys). A moved key "
       "(`mpc.blocking`, the flat SLSQP options) is refused naming the key that replaced it. Each run directory's "
       "`config.json` is the resolved config: every default filled in, exactly what ran.\n\n"
    << schema_markdown_table(config_keys()) << "\n## `train --config`\n\n"
    << schema_markdown_table(train_config_keys()) << "\n## `generate-data --config`\n\n"
    << schema_markdown_table(datagen_config_keys())
    << "\n## `sweep --config`: the sweep file\n\n"
       "A key left out takes the default shown. On the command line `--seeds`, `--out` and `--jobs` replace the "
       "file's, `--grid` adds axes and `--set` adds overrides.\n\n"
    << schema_markdown_table(sweep_file_keys());
  return o.str();
}

std::vector<Obstacle> read_obstacles(const KeyedReader& k, const std::string& key) {
  k.spec(key, K::Obstacles);
  const ConfigReader& r_ = k.reader();
  const nlohmann::json& a = r_.at(key);
  if (!a.is_array()) r_.fail(key, "expected an array of {\"center\": [x, y], \"radius\": r}, got " + a.dump());
  std::vector<Obstacle> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string at = key + "[" + std::to_string(i) + "]";
    const nlohmann::json& o = a[i];
    if (!o.is_object()) r_.fail(at, "expected {\"center\": [x, y], \"radius\": r}, got " + o.dump());
    for (auto it = o.begin(); it != o.end(); ++it)
      if (it.key() != "center" && it.key() != "radius") r_.fail(at + "." + it.key(), "unknown key (center, radius)");
    if (!o.contains("center") || !o["center"].is_array() || o["center"].size() != 2 || !o["center"][0].is_number() ||
        !o["center"][1].is_number())
      r_.fail(at + ".center", "expected 2 numbers [x, y]");
    Obstacle ob;
    ob.center = Eigen::Vector2d(o["center"][0].get<double>(), o["center"][1].get<double>());
    if (!ob.center.allFinite()) r_.fail(at + ".center", "expected finite numbers");
    if (!o.contains("radius") || !o["radius"].is_number()) r_.fail(at + ".radius", "expected a number > 0");
    ob.radius = o["radius"].get<double>();
    if (!std::isfinite(ob.radius) || !(ob.radius > 0.0))
      r_.fail(at + ".radius", "expected a finite number > 0, got " + o["radius"].dump());
    out.push_back(ob);
  }
  return out;
}

}  // namespace dmpc
