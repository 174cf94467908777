// mean_vote_mpc: Dropout MPC without the cost vote, the ablation that asks what the vote adds.
// Every member that votes weighs the same: u_ens is the mean of their first inputs (u_nn when
// none votes), followed by the same blend and the same next-state uncertainty. It is also the
// smallest example of a new controller: this file and its line in registry.cpp.
#include "dropout_mpc/control/member_solves.hpp"
#include "dropout_mpc/control/voting.hpp"

namespace dmpc {

namespace {

template <int NX>
class MeanVoteMpc final : public MemberSolvesControllerT<NX> {
 public:
  explicit MeanVoteMpc(const ControllerContext& c) : MemberSolvesControllerT<NX>(c) {}

  StepOutcome decide(long long step, const VecN<NX>& x, bool keep_horizons) override {
    auto& solves_ = this->solves_;
    const EnsembleSettings& ens_ = this->ens_;
    StepOutcome out;
    solves_.draw_masks(step);
    std::vector<MemberOutcome> o = solves_.solve(ens_.M + 1, x, keep_horizons, nullptr);
    out.nn = o[0];
    out.u_nn = out.nn.u0;
    Vec2 sum = Vec2::Zero();
    for (std::size_t i = 1; i < o.size(); ++i)
      if (is_voter(status_usable(o[i].status), o[i].cost, o[i].u0)) {
        o[i].weight = 1.0;
        sum += o[i].u0;
        ++out.voters;
      }
    out.u_ens = out.voters > 0 ? Vec2(sum / out.voters) : out.u_nn;
    out.u = blend(out.u_nn, out.u_ens, ens_.lambda, ens_.xi, this->u_min_, this->u_max_);
    out.members.assign(o.begin() + 1, o.end());
    solves_.predict(x, out.u, out);
    return out;
  }
};

}  // namespace

std::unique_ptr<Controller> make_mean_vote_mpc(const ControllerContext& c) { return make_in_layout<MeanVoteMpc>(c); }

}  // namespace dmpc
