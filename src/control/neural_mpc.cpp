// neural_mpc: the full network's MPC alone, u = u_nn. It still draws the members' masks and
// reports their spread of the next state under its own input, so both controllers' uncertainty
// can be compared. oracle_mpc is the same controller on the plant's own model.
#include "dropout_mpc/control/member_solves.hpp"

namespace dmpc {

namespace {

template <int NX>
class NeuralMpc final : public MemberSolvesControllerT<NX> {
 public:
  using Base = MemberSolvesControllerT<NX>;
  NeuralMpc(const ControllerContext& c, const typename MemberSolvesT<NX>::ModelFactory& model = nullptr)
      : Base(c, model) {}

  StepOutcome decide(long long step, const VecN<NX>& x, bool keep_horizons) override {
    auto& solves_ = this->solves_;
    StepOutcome out;
    solves_.draw_masks(step);
    out.nn = solves_.solve(1, x, keep_horizons, nullptr)[0];
    out.u_nn = out.u_ens = out.nn.u0;
    out.u = out.u_nn.cwiseMax(this->u_min_).cwiseMin(this->u_max_);
    solves_.predict(x, out.u, out);
    return out;
  }
};

}  // namespace

std::unique_ptr<Controller> make_neural_mpc(const ControllerContext& c) { return make_in_layout<NeuralMpc>(c); }

std::unique_ptr<Controller> make_oracle_mpc(const ControllerContext& c) {
  // Its own model is the plant's; a velocity-state network's members still report their spread,
  // which needs the network's layout.
  if (c.velocity_state()) return std::make_unique<NeuralMpc<5>>(c, c.plant_model_velocity);
  return std::make_unique<NeuralMpc<3>>(c, c.plant_model);
}

}  // namespace dmpc
