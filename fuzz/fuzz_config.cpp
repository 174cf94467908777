// libFuzzer target: the experiment config parser. Input: first line a `--set` assignment, the
// rest a JSON config. Bad input must end in InputError; anything else is a bug.
#include <cstdint>
#include <string>

#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/util/config_json.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto nl = text.find('\n');
  const std::string assignment = nl == std::string::npos ? text : text.substr(0, nl);
  const std::string body = nl == std::string::npos ? std::string("{}") : text.substr(nl + 1);
  try {
    nlohmann::json doc =
        dmpc::merge_strict(dmpc::run_defaults(), dmpc::parse_json_text(body, "fuzz.json"), "fuzz.json");
    try {
      dmpc::apply_override(doc, dmpc::run_defaults(), assignment);
    } catch (const dmpc::InputError&) {
    }
    (void)dmpc::experiment_config_from_json(doc, "fuzz.json");
  } catch (const dmpc::InputError&) {
  }
  return 0;
}
