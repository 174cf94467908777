// dropout_mpc: the command-line front end. It only parses the command line and calls the
// library; exit codes: 0 success, 1 runtime failure, 2 bad input.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>

#include "dropout_mpc/experiment/data_commands.hpp"
#include "dropout_mpc/experiment/predict.hpp"
#include "dropout_mpc/experiment/run.hpp"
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
    std::cerr << "predict: wrote " << n << " rows to " << opt->out << "\n";
  });
}

void setup_generate_data(CLI::App& app) {
  auto opt = std::make_shared<dmpc::GenerateDataOptions>();
  auto* sub = app.add_subcommand("generate-data", "Simulate the plant at the logging rate and write training examples");
  sub->add_option("--config", opt->config, "datagen config JSON")->required();
  sub->add_option("--out", opt->out, "output CSV x,y,theta,v,omega,xdot,ydot,thetadot")->required();
  sub->callback([opt] { std::cerr << dmpc::run_generate_data(*opt) << "\n"; });
}

void setup_dataset(CLI::App& app) {
  auto opt = std::make_shared<dmpc::DatasetOptions>();
  auto* sub = app.add_subcommand("dataset", "Turn a robot log t,x,y,theta,v,omega into training examples");
  sub->add_option("--log", opt->log, "pose log CSV")->required();
  sub->add_option("--out", opt->out, "output CSV")->required();
  sub->add_option("--max-gap", opt->max_gap, "a longer time step [s] starts a new segment")->default_val(0.1);
  sub->callback([opt] { std::cerr << dmpc::run_dataset(*opt) << "\n"; });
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
    std::cerr << dmpc::run_train(*opt, std::cerr) << "\n";
  });
}

void setup_run(CLI::App& app) {
  auto opt = std::make_shared<dmpc::RunOptions>();
  auto* sub = app.add_subcommand("run", "Run neural MPC and Dropout MPC in closed loop and write a run directory");
  sub->add_option("--config", opt->config, "experiment config JSON")->required();
  sub->add_option("--weights", opt->weights, "weights file (overrides model.weights)");
  sub->add_option("--out", opt->out, "run directory (overrides output.dir)");
  sub->add_option("--seed", opt->seed, "sets plant.seed and ensemble.seed");
  sub->add_option("--set", opt->overrides, "override a config key: --set ensemble.M=20 (repeatable)");
  sub->add_flag("--force", opt->force, "replace an existing run directory");
  sub->callback([opt] {
    const dmpc::ExperimentConfig cfg = dmpc::resolve_run_config(*opt);
    const bool tty = ::isatty(2) == 1;
    auto progress = [tty](const dmpc::Progress& p) {
      if (!tty) return;
      std::cerr << "\r" << std::left << std::setw(12) << p.controller << " step " << std::setw(4) << p.step
                << " t " << std::fixed << std::setprecision(1) << std::setw(5) << p.t << " s  |e| "
                << std::setprecision(3) << std::setw(6) << p.distance << "  solve " << std::setprecision(1)
                << p.step_ms << " ms   " << std::defaultfloat << std::flush;
    };
    const auto summary = dmpc::run_experiment(cfg, opt->force, progress);
    if (tty) std::cerr << "\r" << std::string(72, ' ') << "\r";
    std::cout << dmpc::format_summary(summary) << "run directory: " << cfg.out_dir << "\n";
  });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dropout_mpc: Dropout MPC (Syntakas & Vlachos) experiment runner"};
  app.require_subcommand(1);
  setup_predict(app);
  setup_generate_data(app);
  setup_dataset(app);
  setup_train(app);
  setup_run(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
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
