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

ConfigSchema build() {
  using namespace keys;
  ConfigSchema v;
  v.push_back(text("model.weights", "\"data/jackal_mlp.json\"", true, "weights file (relative to the working directory)"));
  v.push_back(text("scenario.name", "\"custom\"", false, "the scenario's name: a sweep's directory per scenario"));
  v.push_back(vec("scenario.start", "[0.0, 0.0, 0.0]", 3, "start pose (x [m], y [m], theta [rad]); inside mpc.x_min/x_max"));
  v.push_back(vec("scenario.goal", "[0.0, 1.0, 0.0]", 3, "goal pose x_ref (x [m], y [m], theta [rad])"));
  v.push_back(positive("scenario.tolerance", "0.05", "goal reached when ||x - x_ref|| <= tolerance (heading wrapped)"));
  v.push_back(positive("scenario.max_time", "20.0", "[s] time limit of the run"));
  ConfigKey ob;
  ob.key = "scenario.obstacles";
  ob.kind = K::Obstacles;
  ob.def = "[]";
  ob.meaning = "circular obstacles [{\"center\": [x, y], \"radius\": r}] [m]: the plant ends a run at the first "
               "contact (a failure), the MPCs keep their predicted footprints clear; start and goal must be clear";
  v.push_back(ob);
  v.push_back(positive("plant.dt", "0.01", "[s] RK4 step of the simulated plant"));
  for (ConfigKey& p : plant_model_keys()) v.push_back(std::move(p));  // shared with generate-data's config
  v.push_back(integer("plant.seed", "0", 0, static_cast<double>(INT64_MAX),
                      "seed of the plant noise (the same sequence for every controller)"));
  v.push_back(nonnegative("plant.radius", "0.333",
                          "[m] the robot's footprint radius: the circle around the Jackal's 508 x 430 mm base "
                          "(Clearpath's spec), half its diagonal; the MPCs use the same radius"));
  v.push_back(positive("control.period", "0.1", "[s] control period; an integer multiple of plant.dt"));
  v.push_back(integer("mpc.horizon", "20", 1, 1000, "N, the prediction horizon in steps"));
  v.push_back(positive("mpc.dt", "0.1", "[s] the prediction step"));
  v.push_back(choice("mpc.integrator", "\"euler\"", {"euler", "rk4"}, "the prediction's integrator (euler: the paper)"));
  v.push_back(vec("mpc.Q", "[10.0, 10.0, 1.0]", 3, "diagonal state weight", 0.0, true));
  v.push_back(vec("mpc.R", "[0.1, 0.1]", 2, "diagonal input weight", 0.0, true));
  v.push_back(choice("mpc.terminal_cost.type", "\"dare\"", {"dare", "scaled_Q"},
                     "dare: P from the DARE of the full network linearized at (x_ref, 0), falling back to scale Q; "
                     "scaled_Q: always P = scale Q"));
  v.push_back(positive("mpc.terminal_cost.scale", "50.0", "P = scale Q when the DARE is not used"));
  v.push_back(positive("mpc.terminal_cost.max_ratio", "100.0",
                       "a DARE P whose largest eigenvalue exceeds max_ratio x max(Q) is refused (fallback: scale Q)"));
  v.push_back(choice("mpc.terminal_constraint.type", "\"none\"", {"none", "equality", "ball"},
                     "none, equality (e_N = 0, eq. 7) or ball (||e_N|| <= radius); box_ddp supports none only"));
  v.push_back(positive("mpc.terminal_constraint.radius", "0.05", "[m] the ball's radius"));
  v.push_back(positive("mpc.terminal_constraint.tol", "0.0001", "SLSQP's constraint tolerance and the threshold of \"met\""));
  v.push_back(nonnegative("mpc.obstacle_margin", "0.05",
                          "[m] every controller's safety margin: predicted footprints keep this clear of obstacles "
                          "(the cautious controller adds k sigma to it)"));
  v.push_back(positive("mpc.obstacle_tol", "0.001",
                       "[m] a solve is feasible when no predicted footprint enters an obstacle by more (box_ddp's "
                       "augmented-Lagrangian stop; SLSQP gets a tenth of it as its constraint tolerance)"));
  v.push_back(vec("mpc.u_min", "[-1.0, -1.5]", 2, "lower input bound of the NLP [m/s, rad/s]; u_min < u_max"));
  v.push_back(vec("mpc.u_max", "[1.0, 1.5]", 2, "upper input bound of the NLP [m/s, rad/s]"));
  ConfigKey xmin = vec("mpc.x_min", "[null, null, null]", 3,
                       "lower state bound on x_1..x_N (null or \"-inf\": none; SLSQP only); x_min < x_max");
  xmin.kind = K::BoundVector;
  v.push_back(xmin);
  ConfigKey xmax = vec("mpc.x_max", "[null, null, null]", 3, "upper state bound on x_1..x_N (null or \"inf\": none)");
  xmax.kind = K::BoundVector;
  v.push_back(xmax);
  v.push_back(vec("mpc.initial_guess", "[0.3, 0.3]", 2,
                  "the first step's guess at every knot (breaks the u = 0 stationary point)"));
  v.push_back(choice("mpc.solver.method", "\"box_ddp\"", {"box_ddp", "slsqp"},
                     "the member solver: box_ddp (control-limited DDP, to convergence) or slsqp (NLopt LD_SLSQP, "
                     "options below); what a solver cannot solve is refused naming this key"));
  v.push_back(nonnegative("mpc.solver.slsqp.xtol_rel", "1e-06", "SLSQP's relative input tolerance (0 = unset)"));
  v.push_back(nonnegative("mpc.solver.slsqp.ftol_rel", "1e-08", "SLSQP's relative cost tolerance (0 = unset)"));
  v.push_back(integer("mpc.solver.slsqp.maxeval", "15", 0, 100000000,
                      "SLSQP's evaluation budget per solve (0 = unset; 1000: converged); one criterion must be set"));
  v.push_back(nonnegative("mpc.solver.slsqp.maxtime", "0.0",
                          "[s] SLSQP's time limit per solve (0 = unset; a limit makes results machine-dependent)"));
  v.push_back(positive("mpc.solver.slsqp.objective_scale", "1.0", "SLSQP minimizes scale x J"));
  v.push_back(integer("mpc.solver.slsqp.blocking.free", "8", 0, 1000000, "move blocking: knots 0..free-1 have their own input"));
  v.push_back(integer("mpc.solver.slsqp.blocking.length", "3", 1, 1000000,
                      "move blocking: the later knots share one input per length knots (1: DESIGN.md's unblocked NLP)"));
  v.push_back(choice("mpc.solver.box_ddp.hessian", "\"exact\"", {"exact", "gauss_newton"},
                     "exact (Newton, with the network's second derivatives; euler only) or gauss_newton"));
  v.push_back(integer("mpc.solver.box_ddp.max_iter", "100", 1, 100000000, "iteration cap per solve"));
  v.push_back(nonnegative("mpc.solver.box_ddp.grad_tol", "1e-06", "converged when the projected gradient <= grad_tol max(1, J)"));
  v.push_back(nonnegative("mpc.solver.box_ddp.ftol_rel", "1e-09",
                          "or when a full unregularized step's first-order gain <= ftol_rel max(1, J)"));
  v.push_back(number("mpc.solver.box_ddp.accept", "0.1", 0.0, true, "Armijo fraction of the predicted decrease", 1.0, true));
  v.push_back(integer("mpc.solver.box_ddp.line_search_steps", "10", 1, 60, "step lengths tried: alpha = 1, 1/2, ..."));
  v.push_back(positive("mpc.solver.box_ddp.reg_min", "0.001", "Levenberg-Marquardt mu's floor; reg_min < reg_max"));
  v.push_back(positive("mpc.solver.box_ddp.reg_max", "100000000.0", "mu's cap: a solve whose mu exceeds it stops (stalled)"));
  v.push_back(positive("mpc.solver.box_ddp.al.rho", "100.0", "obstacles: the augmented Lagrangian's first penalty rho"));
  v.push_back(number("mpc.solver.box_ddp.al.growth", "10.0", 1.0, true,
                  "rho's factor after an outer iteration that did not quarter the violation"));
  v.push_back(positive("mpc.solver.box_ddp.al.rho_max", "1000000.0",
                       "rho's cap (>= al.rho): an infeasible problem ends as a finite penalty problem"));
  v.push_back(integer("mpc.solver.box_ddp.al.max_outer", "10", 1, 1000,
                      "outer iterations cap (multiplier updates); a solve still infeasible after it ends maxeval"));
  v.push_back(integer("ensemble.M", "10", 0, 10000, "Monte-Carlo-dropout members (0: neural MPC only)"));
  ConfigKey p = number("ensemble.dropout_p", "null", 0.0, false,
                    "the members' dropout probability at the weights file's sites; null: the file's dropout.p", 1.0, true);
  p.nullable = true;
  v.push_back(p);
  v.push_back(positive("ensemble.kappa", "1.0", "vote temperature: w_i = exp(-z_i / kappa)"));
  v.push_back(nonnegative("ensemble.lambda", "0.7", "blend u = sat(lambda u_nn + xi u_ens); <= 1 when xi is null"));
  ConfigKey xi = nonnegative("ensemble.xi", "null", "the ensemble input's weight; null: 1 - lambda");
  xi.nullable = true;
  v.push_back(xi);
  v.push_back(integer("ensemble.seed", "0", 0, static_cast<double>(INT64_MAX), "dropout masks are drawn from (seed, step, member)"));
  v.push_back(integer("ensemble.threads", "0", 0, 1024, "solver threads (0: all cores); results do not depend on it"));
  v.push_back(choice("ensemble.warm_start", "null", {"own", "full_network", "feedback"},
                     "own (each solve's previous solution, shifted), full_network (members start at this step's "
                     "full-network solution) or feedback (the full network's previous solution rolled out through "
                     "its feedback gains; needs a solver that gives them: box_ddp); null: feedback where the solver "
                     "gives gains, else own",
                     true));
  v.push_back(nonnegative("ensemble.cautious_k", "2.0",
                          "cautious_dropout_mpc: obstacle margin at knot k = cautious_k x the members' largest "
                          "position std there (2: about 97.7 % one-sided, 95 % two-sided, under a Gaussian reading)"));
  ConfigKey c;
  c.key = "controllers";
  c.kind = K::Names;
  c.def = "[\"neural_mpc\", \"dropout_mpc\"]";
  c.choices = controller_names();
  c.meaning = "the controllers a run drives, in order, on the same noise (oracle_mpc: the plant's own noise-free "
              "model; cautious_dropout_mpc: obstacle margins k sigma; scenario_mpc: one input against all members, SLSQP)";
  v.push_back(c);
  v.push_back(choice("uncertainty.model", "null", {"epistemic", "predictive", "calibrated"},
                     "what std_* reports; null: the best the weights file supports. The closed loop does not depend on it",
                     true));
  v.push_back(text("output.dir", "\"results/run\"", true, "the run directory"));
  v.push_back(integer_list("output.horizons", "[]", 0, "steps whose predicted horizons go to horizons.csv"));
  return v;
}

}  // namespace

const ConfigSchema& config_keys() {
  static const ConfigSchema keys = build();
  return keys;
}

const ConfigKey& config_key(const std::string& key) { return find_key(config_keys(), key); }

std::string config_keys_text() {
  std::ostringstream o;
  o << schema_text(config_keys()) << "\n# train --config (configs/train.json)\n" << schema_text(train_config_keys())
    << "\n# generate-data --config (configs/datagen.json)\n" << schema_text(datagen_config_keys())
    << "\n# sweep --config (configs/sweep_M_lambda.json)\n" << schema_text(sweep_file_keys());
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
       "`--set key=value` overrides one key (the value is JSON, or a bare string). A moved key "
       "(`mpc.blocking`, the flat SLSQP options) is refused naming the key that replaced it. Each run directory's "
       "`config.json` is the resolved config: every default filled in, exactly what ran.\n\n"
    << schema_markdown_table(config_keys())
    << "\n## `train --config`\n\n" << schema_markdown_table(train_config_keys())
    << "\n## `generate-data --config`\n\n" << schema_markdown_table(datagen_config_keys())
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
