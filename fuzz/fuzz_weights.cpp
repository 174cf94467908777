// libFuzzer target: the weights loader, then a forward pass and Jacobian of what it accepted.
#include <cstdint>
#include <string>

#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/fileio.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const dmpc::Mlp m = dmpc::mlp_from_json(
        dmpc::parse_json_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json"), "fuzz.json");
    if (m.n_in() > 64 || m.n_out() > 64) return 0;
    dmpc::MlpWorkspace ws(m);
    Eigen::VectorXd in = Eigen::VectorXd::Constant(m.n_in(), 0.5), out(m.n_out());
    Eigen::MatrixXd J(m.n_out(), m.n_in());
    dmpc::mlp_jacobian(m, nullptr, in, ws, out, J);
    dmpc::DropoutMask mask;
    dmpc::Rng rng(1);
    dmpc::draw_mask(m, m.dropout_p, rng, mask);
    dmpc::mlp_forward(m, &mask, in, ws, out);
  } catch (const dmpc::InputError&) {
  }
  return 0;
}
