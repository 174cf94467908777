// neural_mpc: the full network's MPC alone, u = u_nn. It still draws the members' masks and
// reports their spread of the next state under its own input, so both controllers' uncertainty
// can be compared. oracle_mpc is the same controller on the plant's own model.
#include "dropout_mpc/control/member_solves.hpp"

namespace dmpc {

namespace {

class NeuralMpc final : public MemberSolvesController {
 public:
  NeuralMpc(const ControllerContext& c, const MemberSolves::ModelFactory& model) : MemberSolvesController(c, model) {}

  StepOutcome decide(long long step, const Vec3& x, bool keep_horizons) override {
    StepOutcome out;
    solves_.draw_masks(step);
    out.nn = solves_.solve(1, x, keep_horizons, nullptr)[0];
    out.u_nn = out.u_ens = out.nn.u0;
    out.u = out.u_nn.cwiseMax(u_min_).cwiseMin(u_max_);
    solves_.predict(x, out.u, out);
    return out;
  }
};

}  // namespace

std::unique_ptr<Controller> make_neural_mpc(const ControllerContext& c) { return std::make_unique<NeuralMpc>(c, nullptr); }

std::unique_ptr<Controller> make_oracle_mpc(const ControllerContext& c) {
  return std::make_unique<NeuralMpc>(c, c.plant_model);
}

}  // namespace dmpc
