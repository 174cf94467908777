// neural_mpc: the full network's MPC alone, u = u_nn. It still draws the members' masks and
// reports their spread of the next state under its own input, so both controllers' uncertainty
// can be compared. oracle_mpc is the same controller on the plant's own model.
#include "dropout_mpc/control/member_solves.hpp"

namespace dmpc {

namespace {

class NeuralMpc final : public Controller {
 public:
  NeuralMpc(const ControllerContext& c, const MemberSolves::ModelFactory& model)
      : solves_(c.mlp, c.mpc, c.ensemble, c.goal, model), u_min_(c.mpc.u_min), u_max_(c.mpc.u_max) {}

  StepOutcome step(long long step, const Vec3& x, bool keep_horizons) override {
    StepOutcome out;
    solves_.draw_masks(step);
    out.nn = solves_.solve(1, x, keep_horizons, nullptr)[0];
    out.u_nn = out.u_ens = out.nn.u0;
    out.u = out.u_nn.cwiseMax(u_min_).cwiseMin(u_max_);
    solves_.predict(x, out.u, out);
    return out;
  }
  void reset() override { solves_.reset(); }
  int threads() const override { return solves_.threads(); }
  const SolveTrace* trace() const override { return &solves_; }

 private:
  MemberSolves solves_;
  Vec2 u_min_, u_max_;
};

}  // namespace

std::unique_ptr<Controller> make_neural_mpc(const ControllerContext& c) { return std::make_unique<NeuralMpc>(c, nullptr); }

std::unique_ptr<Controller> make_oracle_mpc(const ControllerContext& c) {
  return std::make_unique<NeuralMpc>(c, c.plant_model);
}

}  // namespace dmpc
