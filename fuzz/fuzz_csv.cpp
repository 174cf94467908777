// libFuzzer target: the CSV reader, the pose-log reader and the dataset construction.
#include <cstdint>
#include <string>

#include "dropout_mpc/data/dataset.hpp"
#include "dropout_mpc/util/csv.hpp"
#include "dropout_mpc/util/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const dmpc::CsvTable t = dmpc::parse_csv(std::string(reinterpret_cast<const char*>(data), size), "fuzz.csv");
    const auto log = dmpc::pose_log_from_table(t);
    std::vector<dmpc::Example> ex;
    dmpc::difference_quotients(log, 0.1, ex);
  } catch (const dmpc::InputError&) {
  }
  return 0;
}
