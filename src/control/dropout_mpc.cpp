// dropout_mpc: the full network's and the M members' MPCs, the cost vote and the blend
// (design.md §1). cautious_dropout_mpc is the same controller with a margin policy.
#include "dropout_mpc/control/member_solves.hpp"
#include "dropout_mpc/control/voting.hpp"

namespace dmpc {

namespace {

/// The obstacle margins of knots 0..N for this step's solves (empty: none).
template <int NX>
class MarginPolicy {
 public:
  virtual ~MarginPolicy() = default;
  virtual std::vector<double> margins(MemberSolvesT<NX>& solves, const VecN<NX>& x) = 0;
};

/// cautious_dropout_mpc: margin_k = k sigma_k, sigma_k the members' position spread at knot k of
/// their rollouts under the full network's previous solution shifted (the step's warm start),
/// recomputed once per control step, before the solves, with this step's masks. A solve whose
/// tightened problem ends infeasible is solved again with the margins halved, then with none
/// (kMarginBackoff): the chance constraint is hard where it can be met, and the footprint is
/// never traded for a margin.
template <int NX>
class CautiousMargins final : public MarginPolicy<NX> {
 public:
  CautiousMargins(double k, bool obstacles) : k_(k), obstacles_(obstacles) {}
  std::vector<double> margins(MemberSolvesT<NX>& solves, const VecN<NX>& x) override {
    if (!obstacles_) return {};
    std::vector<double> m = solves.member_spread(x);
    for (double& v : m) v = k_ * v;
    return m;
  }

 private:
  double k_;
  bool obstacles_;
};

template <int NX>
class DropoutMpc final : public MemberSolvesControllerT<NX> {
 public:
  /// cautious: the cautious controller's margins (CautiousMargins), else none.
  DropoutMpc(const ControllerContext& c, bool cautious)
      : MemberSolvesControllerT<NX>(c),
        margins_(cautious ? std::make_unique<CautiousMargins<NX>>(c.ensemble.cautious_k, !c.mpc.obstacles.empty())
                          : nullptr) {}

  StepOutcome decide(long long step, const VecN<NX>& x, bool keep_horizons) override {
    auto& solves_ = this->solves_;
    const EnsembleSettings& ens_ = this->ens_;
    StepOutcome out;
    const int M = ens_.M;
    solves_.draw_masks(step);
    if (margins_) out.margins = margins_->margins(solves_, x);
    // With M = 0 this is neural MPC.
    std::vector<MemberOutcome> o =
        solves_.solve(M > 0 ? M + 1 : 1, x, keep_horizons, out.margins.empty() ? nullptr : &out.margins);
    out.nn = o[0];
    out.u_nn = out.nn.u0;
    if (M > 0) {
      std::vector<double> costs(M);
      std::vector<bool> usable(M);
      std::vector<Vec2> u0(M);
      for (int i = 0; i < M; ++i) {
        costs[i] = o[i + 1].cost;
        usable[i] = status_usable(o[i + 1].status);
        u0[i] = o[i + 1].u0;
      }
      const Vote v = vote(costs, usable, u0, ens_.kappa, out.u_nn);
      for (int i = 0; i < M; ++i) o[i + 1].weight = v.weights[i];
      out.u_ens = v.u_ens;
      out.voters = v.voters;
      out.u = blend(out.u_nn, out.u_ens, ens_.lambda, ens_.xi, this->u_min_, this->u_max_);
      out.members.assign(o.begin() + 1, o.end());
    } else {
      out.u_ens = out.u_nn;
      out.u = out.u_nn.cwiseMax(this->u_min_).cwiseMin(this->u_max_);
    }
    solves_.predict(x, out.u, out);
    return out;
  }

 private:
  std::unique_ptr<MarginPolicy<NX>> margins_;  ///< null: no margins
};

}  // namespace

std::unique_ptr<Controller> make_dropout_mpc(const ControllerContext& c) {
  return make_in_layout<DropoutMpc>(c, false);
}

std::unique_ptr<Controller> make_cautious_dropout_mpc(const ControllerContext& c) {
  return make_in_layout<DropoutMpc>(c, true);
}

}  // namespace dmpc
