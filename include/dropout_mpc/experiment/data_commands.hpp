#pragma once
/// @file data_commands.hpp
/// `generate-data`, `dataset` and `train`: the learning pipeline behind the shipped model.
#include <iosfwd>
#include <string>

namespace dmpc {

struct GenerateDataOptions {
  std::string config;  ///< datagen JSON (strict; see datagen_defaults())
  std::string out;
};
/// Returns a one-line summary for the user.
std::string run_generate_data(const GenerateDataOptions& opt);

struct DatasetOptions {
  std::string log;  ///< CSV t,x,y,theta,v,omega
  std::string out;
  double max_gap = 0.1;  ///< [s] a longer step starts a new segment
};
std::string run_dataset(const DatasetOptions& opt);

struct TrainCommandOptions {
  std::string data;
  std::string config;  ///< empty: the paper's defaults
  std::string out;
  int epochs = -1;     ///< > 0 overrides the config
  std::uint64_t seed = 0;
  bool seed_set = false;
};
/// Progress lines (at most one every few seconds) go to `log`.
std::string run_train(const TrainCommandOptions& opt, std::ostream& log);

}  // namespace dmpc
