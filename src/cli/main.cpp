// dropout_mpc: the command-line front end. It only parses the command line and calls the
// library; exit codes: 0 success, 1 runtime failure, 2 bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <cmath>
#include <memory>
#include <sstream>

#include "dropout_mpc/experiment/audit.hpp"
#include "dropout_mpc/experiment/calibrate.hpp"
#include "dropout_mpc/experiment/config_keys.hpp"
#include "dropout_mpc/experiment/data_commands.hpp"
#include "dropout_mpc/experiment/predict.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/experiment/sweep.hpp"
#include "dropout_mpc/experiment/sweep_lock.hpp"
#include "dropout_mpc/experiment/sweep_status.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/interrupt.hpp"
#include <filesystem>
#include <vector>
#include <unistd.h>
#include <iomanip>
#include "dropout_mpc/util/error.hpp"

namespace {

void setup_predict(CLI::App& app) {
  auto opt = std::make_shared<dmpc::PredictOptions>();
  auto* sub = app.add_subcommand("predict", "Evaluate a weights file on a CSV of inputs (optionally with MC dropout)");
  sub->add_option("--weights", opt->weights, "weights file (dropout-mpc-mlp/1)")->required();
  sub->add_option("--input", opt->input, "CSV whose columns include the model's inputs")->required();
  sub->add_option("--out", opt->out, "output CSV")->required();
  sub->add_option("--samples", opt->samples, "K: add MC-dropout mean_/std_ columns over K masks")->default_val(0);
  sub->add_option("--seed", opt->seed, "seed of the dropout masks")->default_val(0);
  sub->callback([opt] {
    const std::size_t n = dmpc::run_predict(*opt);
    std::cout << "predict: wrote " << n << " rows to " << opt->out << "\n";
  });
}

void setup_generate_data(CLI::App& app) {
  auto opt = std::make_shared<dmpc::GenerateDataOptions>();
  auto* sub = app.add_subcommand("generate-data", "Simulate the plant at the logging rate and write training examples");
  sub->add_option("--config", opt->config, "datagen config JSON")->required();
  sub->add_option("--out", opt->out, "output CSV x,y,theta,v,omega,xdot,ydot,thetadot")->required();
  sub->callback([opt] { std::cout << dmpc::run_generate_data(*opt) << "\n"; });
}

void add_segmentation_options(CLI::App* sub, dmpc::DatasetSettings& st) {
  sub->add_option("--max-gap", st.max_gap,
                  "a longer step [s] starts a new segment (default: --gap-factor x median step)");
  sub->add_option("--gap-factor", st.gap_factor,
                  "default gap threshold as a multiple of the median step (default 2.5)");
  sub->add_option("--max-speed", st.max_speed, "outlier bound on the implied speed [m/s] (default: largest |v| + 0.5)");
  sub->add_option("--max-turn", st.max_turn,
                  "outlier bound on the implied turn rate [rad/s] (default: largest |omega| + 1)");
  sub->add_option("--max-spike", st.max_spike, "longest run of poses dropped as one spike (default 3)");
  sub->add_option("--min-examples", st.min_examples, "fewer usable examples is an error (default 50)");
  sub->add_option("--session-gap", st.session_gap,
                  "a longer step [s] starts a new logging session: writes a session column (default 0: none)");
}

void setup_dataset(CLI::App& app) {
  auto opt = std::make_shared<dmpc::DatasetOptions>();
  auto* sub = app.add_subcommand("dataset", "Turn robot logs t,x,y,theta,v,omega into training examples");
  sub->add_option("--log", opt->logs, "pose log CSV; repeat it for several logs, each labelled a session")
      ->required()
      ->take_all();
  sub->add_option("--out", opt->out, "output CSV")->required();
  add_segmentation_options(sub, opt->settings);
  sub->add_option("--window", opt->settings.window,
                  "poses per target: 2 = difference quotient (default), 4, 6, ... local quadratic fit");
  sub->add_option("--settle", opt->settings.settle,
                  "no example within this time [s] after a command change (default 0)");
  sub->add_flag("--previous-rates", opt->settings.previous_rates,
                "also write each example's previous measured body rates (prev_known, prev_xdot_body, prev_ydot_body, "
                "prev_thetadot), from the same segment only");
  sub->callback([opt] { std::cout << dmpc::run_dataset(*opt) << "\n"; });
}

void setup_fit_plant(CLI::App& app) {
  auto opt = std::make_shared<dmpc::FitPlantOptions>();
  auto* sub = app.add_subcommand(
      "fit-plant", "Fit the unicycle with slip and its noise to a robot log; write a plant config fragment");
  sub->add_option("--log", opt->log, "pose log CSV t,x,y,theta,v,omega")->required();
  sub->add_option("--out", opt->out, "output JSON fragment {\"plant\": {...}}")->required();
  sub->add_option("--plant-dt", opt->plant_dt, "plant step the noise std is stated for (default 0.01 s)");
  sub->add_option("--settle", opt->settle, "fit on rows at least this long [s] after a command change (default 1)");
  sub->add_option("--lag-horizon", opt->lag_horizon,
                  "choose the lag's delay and estimator by held-out rollouts this long [s] (default 3)");
  sub->add_option(
         "--form", opt->form,
         "plant written: best (default: the bias or lag plant when identified and replaying better, else slip), "
         "slip, bias, lag")
      ->check(CLI::IsMember({"best", "slip", "bias", "lag"}));
  sub->add_flag_callback(
      "--lag", [opt] { opt->form = "lag"; },
      "the same as --form lag: write the fitted first-order lag and delay (refused when not identified)");
  sub->add_option("--report", opt->report, "also write the intervals, replay and choice as JSON");
  sub->add_option("--replay", opt->replay,
                  "also write the held-out replay windows' paths as CSV (tool.py plot_replay)");
  sub->add_flag("--force", opt->force,
                "with --lag or --form bias: write it even when it is not identified (the output says so)");
  sub->add_option("--bootstrap", opt->bootstrap, "segment-bootstrap draws for the intervals (default 200)");
  sub->add_option("--seed", opt->seed, "seed of the bootstrap draws (default 0)");
  add_segmentation_options(sub, opt->settings);
  sub->callback([opt] { std::cout << dmpc::run_fit_plant(*opt) << "\n"; });
}

void setup_evaluate(CLI::App& app) {
  auto opt = std::make_shared<dmpc::EvaluateOptions>();
  auto* sub = app.add_subcommand("evaluate",
                                 "World-frame MSE of a network on any dataset against the zero and unicycle-with-slip "
                                 "baselines");
  sub->add_option("--weights", opt->weights, "weights file")->required();
  sub->add_option("--data", opt->data,
                  "dataset CSV to score (the network's own training data: its test split, unless a subset is named)")
      ->required();
  sub->add_option("--fit-data", opt->fit_data,
                  "dataset CSV the baselines are fitted on (default: the network's training split when --data is its "
                  "training data, else the scored rows, in-sample)");
  sub->add_option("--sessions", opt->sessions, "score only these sessions of --data: 0,2 or 1-3");
  sub->add_option("--rows", opt->rows, "score only rows FIRST:LAST of --data (0-based, LAST excluded: a time range)");
  sub->add_option("--out", opt->out, "JSON report");
  sub->callback([opt] { std::cout << dmpc::run_evaluate(*opt) << "\n"; });
}

void setup_train(CLI::App& app) {
  auto opt = std::make_shared<dmpc::TrainCommandOptions>();
  auto* sub = app.add_subcommand("train", "Train the MLP with dropout (Adam, MSE) and write a weights file");
  sub->add_option("--data", opt->data, "dataset CSV")->required();
  sub->add_option("--config", opt->config, "train config JSON (default: the paper's recipe)");
  sub->add_option("--out", opt->out, "output weights file")->required();
  sub->add_option("--epochs", opt->epochs, "override the config's epochs");
  auto* seed = sub->add_option("--seed", opt->seed, "override the config's seed");
  sub->callback([opt, seed] {
    opt->seed_set = seed->count() > 0;
    std::cout << dmpc::run_train(*opt, std::cerr) << "\n";  // the epochs' progress on stderr
  });
}

void setup_run(CLI::App& app) {
  auto opt = std::make_shared<dmpc::RunOptions>();
  auto* sub = app.add_subcommand(
      "run", "Run the config's controllers (neural MPC, Dropout MPC, ...) in closed loop and write a run directory");
  sub->add_option("--config", opt->config, "experiment config JSON")->required();
  sub->add_option("--weights", opt->weights, "weights file (overrides model.weights)");
  sub->add_option("--plant", opt->plant, "plant fragment from fit-plant (overrides plant.*)");
  sub->add_option("--out", opt->out, "run directory (overrides output.dir)");
  sub->add_option("--seed", opt->seed, "sets plant.seed and ensemble.seed");
  sub->add_option("--set", opt->overrides, "override a config key: --set ensemble.M=20 (repeatable)");
  sub->add_flag("--force", opt->force, "replace an existing run directory");
  sub->callback([opt] {
    const dmpc::ExperimentConfig cfg = dmpc::resolve_run_config(*opt);
    const bool tty = ::isatty(2) == 1;
    auto progress = [tty](const dmpc::Progress& p) {
      if (!tty) return;
      std::cerr << "\r" << std::left << std::setw(12) << p.controller << " step " << std::setw(4) << p.step << " t "
                << std::fixed << std::setprecision(1) << std::setw(5) << p.t << " s  |e| " << std::setprecision(3)
                << std::setw(6) << p.distance << "  solve " << std::setprecision(1) << p.step_ms << " ms   "
                << std::defaultfloat << std::flush;
    };
    const auto summary = dmpc::run_experiment(cfg, opt->force, progress);
    if (tty) std::cerr << "\r" << std::string(72, ' ') << "\r";
    std::cout << dmpc::format_summary(summary) << "run directory: " << cfg.out_dir << "\n";
    for (const auto& w : summary["warnings"]) std::cerr << "warning: " << w.get<std::string>() << "\n";
  });
}

std::string self_exe() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw dmpc::RuntimeFailure("cannot locate the dropout_mpc executable (/proc/self/exe)");
  return p.string();
}

std::string format_eta(double s) {
  if (!std::isfinite(s)) return "?";
  const long long t = static_cast<long long>(s + 0.5);
  std::ostringstream o;
  if (t >= 3600)
    o << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60)
    o << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else
    o << t << "s";
  return o.str();
}

struct SweepCli : dmpc::SweepArgs {
  std::string emit;
  bool dry_run = false;
};

/// Takes the sweep directory's lock for `cmd` and reports a holder that was gone.
std::unique_ptr<dmpc::SweepLock> lock_sweep(const std::string& dir, const std::string& cmd) {
  auto lock = std::make_unique<dmpc::SweepLock>(dir, cmd);
  if (!lock->taken_over().empty())
    std::cerr << cmd << ": took over the lock of " << dir << " from " << lock->taken_over() << ", which is gone\n";
  return lock;
}

/// Writes SWEEP_DIR/status.json and prints the counts (stdout), then each job that is not done
/// with its reason and log (the first 20; stderr).
dmpc::SweepStatus report_status(const std::string& cmd, const std::string& dir) {
  const auto st = dmpc::write_sweep_status(dir);
  std::cout << cmd << ": " << st.counts() << " (" << dir << "/status.json)\n";
  if (st.with_warnings)
    std::cerr << cmd << ": " << st.with_warnings << " done job(s) with warnings (status.json's warnings; each job's "
              << "summary.json names them)\n";
  std::size_t shown = 0;
  for (const auto& j : st.jobs) {
    if (j.state == "done" || j.state == "not run") continue;
    if (shown++ == 20) {
      std::cerr << cmd << ": ... and more, see " << dir << "/status.json\n";
      break;
    }
    std::cerr << cmd << ": " << j.state << ": " << j.scenario << "/" << j.job << ": " << j.reason << " (" << j.log
              << ")\n";
  }
  return st;
}

void setup_sweep(CLI::App& app) {
  auto opt = std::make_shared<SweepCli>();
  auto* sub = app.add_subcommand("sweep", "Run (or emit) the cartesian product of config keys x seeds x scenarios");
  auto* cfg = sub->add_option("--config", opt->config, "sweep config JSON (scenarios, grid, seeds, set, out, jobs)");
  auto* base = sub->add_option("--base", opt->bases, "base experiment config (repeatable: one per scenario)");
  cfg->excludes(base);
  sub->add_option("--grid", opt->grids,
                  "key=v1,v2,... (repeatable; with --config added to its grid), e.g. ensemble.M=1,5,10");
  sub->add_option("--seeds", opt->seeds, "seeds, e.g. 0-19 or 0,3,7 (default 0)");
  sub->add_option("--set", opt->sets, "fixed override for every job (repeatable)");
  sub->add_option("--out", opt->out, "sweep directory (default: the config's out, else results/sweep)");
  sub->add_option("--jobs", opt->jobs, "worker processes (default: the config's jobs, else all cores)");
  sub->add_option("--emit-jobs", opt->emit,
                  "write one self-contained run command per pending job to this file, run nothing");
  sub->add_flag("--dry-run", opt->dry_run,
                "check the sweep, print its directory (stdout) and job counts (stderr), write nothing");
  sub->callback([opt] {
    const dmpc::SweepSpec spec = dmpc::resolve_sweep_spec(*opt);
    const auto jobs = dmpc::expand_jobs(spec);
    if (opt->dry_run) {
      std::size_t done = 0;
      for (const auto& j : jobs) done += dmpc::job_done(j);
      std::cout << spec.out << "\n";
      std::cerr << "sweep: " << jobs.size() << " jobs, " << done << " done, " << jobs.size() - done
                << " to run; nothing written (--dry-run)\n";
      return;
    }
    const std::string exe = self_exe();
    const auto lock = lock_sweep(spec.out, "sweep");
    if (!opt->emit.empty()) {
      const std::size_t n = dmpc::emit_jobs(spec, jobs, exe, opt->emit);
      std::cerr << "sweep: wrote " << n << " job commands (" << jobs.size() - n << " already done) to " << opt->emit
                << "; gather results with: dropout_mpc summarize " << spec.out << "\n";
      return;
    }
    const bool tty = ::isatty(2) == 1;
    std::size_t last_decile = 0;
    auto progress = [&](const dmpc::SweepProgress& p) {
      const std::size_t todo = p.total - p.skipped;
      const std::size_t finished = p.done + p.failed;
      const double eta = finished ? p.elapsed_s / finished * (todo - finished) : NAN;
      std::ostringstream line;
      const int width = 30;
      const int filled = todo ? static_cast<int>(width * finished / todo) : width;
      line << "[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << finished << "/" << todo
           << " jobs, " << p.failed << " failed, " << p.running << " running, " << p.skipped
           << " skipped (done before), ETA " << format_eta(eta);
      if (tty) {
        std::cerr << "\r" << line.str() << "   " << std::flush;
      } else {
        const std::size_t decile = todo ? 10 * finished / todo : 10;
        if (decile != last_decile || finished == todo) std::cerr << line.str() << "\n";
        last_decile = decile;
      }
    };
    const auto res = dmpc::run_sweep(spec, jobs, exe, spec.jobs, progress);
    if (tty) std::cerr << "\n";
    std::cout << dmpc::summarize_sweep(spec.out);
    std::cout << "sweep: " << res.progress.done << " jobs run, " << res.progress.skipped << " skipped, "
              << res.progress.failed << " failed in " << std::fixed << std::setprecision(1) << res.progress.elapsed_s
              << " s; " << spec.out << "/summary.csv\n";
    report_status("sweep", spec.out);
    if (!res.failed_jobs.empty()) throw dmpc::RuntimeFailure(std::to_string(res.failed_jobs.size()) + " job(s) failed");
  });
}

void setup_audit(CLI::App& app) {
  auto opt = std::make_shared<dmpc::AuditOptions>();
  auto* sub =
      app.add_subcommand("audit", "Re-solve a finished run's member NLPs tightly and report the optimality gaps");
  sub->add_option("dir", opt->run_dir, "run directory (written by run)")->required();
  sub->add_option("--every", opt->every, "audit every K-th step (default 1: all)");
  sub->add_option("--restarts", opt->restarts, "seeded constant guesses of the multistart reference (default 4)");
  sub->add_option("--threads", opt->threads, "worker threads (default: all cores)");
  sub->callback([opt] {
    const auto audit = dmpc::run_audit(*opt);
    std::cout << dmpc::format_audit(audit) << "audit: wrote audit.csv and audit.json under " << opt->run_dir
              << "/<controller>/\n";
  });
}

void setup_calibrate(CLI::App& app) {
  auto opt = std::make_shared<dmpc::CalibrateOptions>();
  auto* sub = app.add_subcommand("calibrate",
                                 "Fit the predictive std's residual (held-out rows) and a per-component scale "
                                 "(calibration runs); store them in a weights file");
  sub->add_option("--config", opt->config, "experiment config (ensemble M, dropout_p, seed; model.weights)")
      ->required();
  sub->add_option("--weights", opt->weights, "weights file (overrides model.weights)");
  sub->add_option("--data", opt->data, "dataset CSV: held-out rows for the residual");
  sub->add_option("--runs", opt->runs,
                  "calibration run directories for the scale (seeds and goals kept from evaluation)");
  sub->add_option("--controller", opt->controller, "whose steps fit the scale (default dropout_mpc)");
  sub->add_option("--min-rows", opt->min_rows, "fewest held-out rows / calibration steps accepted (default 200)");
  sub->add_option("--levels", opt->levels, "conformal interval levels in (0, 1), increasing (default 0.68 0.95)")
      ->expected(1, 9);
  sub->add_option("--set", opt->overrides, "override a config key (repeatable)");
  sub->add_option("--out", opt->out, "calibrated weights file (may be the input)")->required();
  sub->callback([opt] { std::cout << dmpc::run_calibrate(*opt) << "\n"; });
}

void setup_config(CLI::App& app) {
  auto markdown = std::make_shared<bool>(false);
  auto listed = std::make_shared<bool>(false);
  auto* sub = app.add_subcommand(
      "config", "List every config key (experiment, train, generate-data, sweep file): type, range, default, meaning");
  sub->add_flag("--list", *listed, "print the keys (the reference in docs/config.md)")->required();
  sub->add_flag("--markdown", *markdown, "as the Markdown table of docs/config.md");
  sub->callback([markdown, listed] {
    (void)listed;
    std::cout << (*markdown ? dmpc::config_keys_markdown() : dmpc::config_keys_text());
  });
}

void setup_summarize(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto* sub = app.add_subcommand("summarize", "Gather the finished jobs of a sweep into SWEEP_DIR/summary.csv");
  sub->add_option("dir", *dir, "sweep directory")->required();
  sub->callback([dir] {
    if (!std::filesystem::is_directory(*dir))
      throw dmpc::InputError(*dir + (std::filesystem::exists(*dir) ? ": not a directory" : ": does not exist"));
    const auto lock = lock_sweep(*dir, "summarize");
    std::cout << dmpc::summarize_sweep(*dir);
    std::cout << "summarize: wrote " << *dir << "/summary.csv\n";
    const auto st = report_status("summarize", *dir);
    if (!st.complete()) throw dmpc::RuntimeFailure("sweep " + *dir + " is not complete: " + st.counts());
  });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dropout_mpc: Dropout MPC (Syntakas & Vlachos) experiment runner"};
  app.require_subcommand(1);
  // One line per error, as for every other bad input.
  app.failure_message([](const CLI::App*, const CLI::Error& e) { return std::string(e.what()) + " (see --help)\n"; });
  setup_predict(app);
  setup_generate_data(app);
  setup_dataset(app);
  setup_train(app);
  setup_run(app);
  setup_sweep(app);
  setup_summarize(app);
  setup_config(app);
  setup_audit(app);
  setup_calibrate(app);
  setup_fit_plant(app);
  setup_evaluate(app);
  // Every command-line value may end up in a JSON file (configs, metadata, summaries), which must
  // be UTF-8: one check for all options names the option, before any subcommand runs.
  const CLI::Validator utf8(
      [](std::string& v) { return dmpc::valid_utf8(v) ? std::string() : std::string("not valid UTF-8"); }, "UTF-8");
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    for (CLI::Option* o : sub->get_options([](CLI::Option* o) { return o->get_expected_max() > 0; })) o->check(utf8);
  dmpc::install_interrupt_handlers();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  } catch (const dmpc::Interrupted& e) {
    std::cerr << "\ninterrupted (signal " << dmpc::interrupt_signal() << "): partial results removed\n";
    return 130;
  } catch (const dmpc::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const dmpc::RuntimeFailure& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
