// scenario_mpc: one input sequence against all M members at once (scenario.hpp, SLSQP); its
// first input is applied. No vote.
#include "dropout_mpc/control/member_solves.hpp"

namespace dmpc {

namespace {

template <int NX>
class ScenarioMpc final : public MemberSolvesControllerT<NX> {
 public:
  explicit ScenarioMpc(const ControllerContext& c)
      : MemberSolvesControllerT<NX>(c),
        scenario_(layout_ocp<NX>(c), slsqp_options_for_members(c.mpc.solver), c.mlp, c.ensemble.M),
        M_(c.ensemble.M) {
    for (int i = 0; i < scenario_.members(); ++i) scenario_.problem(i).set_reference(layout_goal<NX>(c));
  }

  StepOutcome decide(long long step, const VecN<NX>& x, bool keep_horizons) override {
    auto& solves_ = this->solves_;
    StepOutcome out;
    solves_.draw_masks(step);
    for (int i = 0; i < scenario_.members(); ++i)
      scenario_.problem(i).set_mask(M_ > 0 ? solves_.member_mask(i + 1) : nullptr);
    scenario_.set_initial_state(x);
    scenario_.set_previous_input(solves_.previous_input());
    const std::vector<double>& guess = solves_.begin_own_solve();
    const SolveResult r = scenario_.solve(guess, guess);
    MemberOutcome& o = out.nn;
    o.status = r.status;
    o.cost = r.cost;
    o.u0 = Vec2(r.u[0], r.u[1]);
    o.obstacle_violation = r.obstacle_violation;
    o.evaluations = r.evaluations;
    if (keep_horizons)
      for (const auto& xk : scenario_.problem(0).states()) {
        o.horizon.push_back(xk.template head<3>());
        if constexpr (NX == 5) o.horizon_velocity.push_back(xk.template tail<2>());
      }
    solves_.end_own_solve(r.u);
    out.u_nn = out.u_ens = o.u0;
    out.u = o.u0.cwiseMax(this->u_min_).cwiseMin(this->u_max_);
    solves_.predict(x, out.u, out);
    return out;
  }
  /// One solve over every member's rollout is no member's NLP: not audited.
  const SolveTrace* trace() const override { return nullptr; }

 private:
  ScenarioSolverT<NX> scenario_;
  int M_;
};

}  // namespace

std::unique_ptr<Controller> make_scenario_mpc(const ControllerContext& c) { return make_in_layout<ScenarioMpc>(c); }

}  // namespace dmpc
