// The controller interface and its registry: every controller steps, resets to its first step,
// and says by its traits what the rest of the tool may ask of it.
#include <gtest/gtest.h>

#include <set>

#include "dropout_mpc/control/controller.hpp"
#include "dropout_mpc/control/voting.hpp"
#include "dropout_mpc/experiment/config.hpp"
#include "dropout_mpc/experiment/config_keys.hpp"
#include "dropout_mpc/experiment/run.hpp"
#include "dropout_mpc/model/mlp_io.hpp"
#include "dropout_mpc/util/error.hpp"
#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(ControllerRegistry, NamesAreUniqueAndTheConfigAcceptsExactlyThem) {
  const std::vector<std::string> names = controller_names();
  EXPECT_EQ(names, (std::vector<std::string>{"neural_mpc", "dropout_mpc", "oracle_mpc", "cautious_dropout_mpc",
                                             "scenario_mpc", "mean_vote_mpc"}));
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  EXPECT_EQ(config_key("controllers").choices, names);
  try {
    controller_spec("dropout");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(
        std::string(e.what()),
        "not a controller: dropout (known: neural_mpc, dropout_mpc, oracle_mpc, cautious_dropout_mpc, scenario_mpc, "
        "mean_vote_mpc)");
  }
  // The traits that replaced the name tests.
  EXPECT_TRUE(controller_spec("dropout_mpc").traits.split_votes);
  EXPECT_TRUE(controller_spec("oracle_mpc").traits.on_plant_model);
  EXPECT_FALSE(controller_spec("oracle_mpc").traits.audited);
  EXPECT_FALSE(controller_spec("scenario_mpc").traits.audited);
  EXPECT_STREQ(controller_spec("scenario_mpc").traits.solve_name, "scenario");
}

/// Three steps of a fresh controller from the obstacle scenario (so the cautious margins act).
std::vector<StepOutcome> three_steps(Controller& c, const Vec3& x0) {
  std::vector<StepOutcome> out;
  Vec3 x = x0;
  for (int s = 0; s < 3; ++s) {
    out.push_back(c.step(s, x, true));
    x += 0.1 * Vec3(out.back().u[0], 0.02, out.back().u[1]);
  }
  return out;
}

TEST(Controllers, EachStepsResetsToItsFirstStepAndTracesWhatItSolved) {
  ExperimentConfig cfg = load_experiment_config(
      test::source_dir() + "/configs/obstacles/parking_between_cars.json",
      {"ensemble.M=4", "ensemble.threads=2", "model.weights=" + test::source_dir() + "/data/jackal_mlp.json"});
  const Mlp mlp = load_mlp(cfg.weights);
  apply_model_defaults(cfg, mlp);
  for (const ControllerSpec& spec : controller_registry()) {
    SCOPED_TRACE(spec.name);
    const RunTerminalCost tc = run_terminal_cost(cfg, mlp, spec.name);
    const auto c = make_controller(cfg, mlp, tc, spec.name);
    EXPECT_EQ(c->threads(), 2);
    const std::vector<StepOutcome> first = three_steps(*c, cfg.start);
    c->reset();
    const std::vector<StepOutcome> again = three_steps(*c, cfg.start);
    const auto fresh_c = make_controller(cfg, mlp, tc, spec.name);
    const std::vector<StepOutcome> fresh = three_steps(*fresh_c, cfg.start);
    for (int s = 0; s < 3; ++s) {
      EXPECT_TRUE(first[s].u.allFinite());
      EXPECT_EQ(again[s].u, first[s].u) << "step " << s;
      EXPECT_EQ(fresh[s].u, first[s].u) << "step " << s;
      EXPECT_EQ(again[s].nn.cost, first[s].nn.cost);
      EXPECT_EQ(again[s].std, first[s].std);
      // Every controller reports the members' spread of the next state under its own input.
      EXPECT_EQ(first[s].predicted.size(), 4u);
      EXPECT_EQ(first[s].members.size(), spec.traits.solves_members ? 4u : 0u);
      EXPECT_EQ(first[s].nn.horizon.size(), static_cast<std::size_t>(cfg.mpc.N + 1));
    }
    if (spec.name == "cautious_dropout_mpc")
      EXPECT_EQ(first[0].margins.size(), static_cast<std::size_t>(cfg.mpc.N + 1));
    else
      EXPECT_TRUE(first[0].margins.empty());
    // The audit's view: the solves of the last step, each from the guess it started from.
    const SolveTrace* tr = c->trace();
    if (spec.name == "oracle_mpc" || spec.name == "scenario_mpc") continue;  // not audited
    ASSERT_TRUE(tr);
    EXPECT_EQ(tr->solves(), spec.traits.solves_members ? 5 : 1);
    EXPECT_EQ(tr->mask(0), nullptr);
    EXPECT_EQ(tr->start(0).size(), static_cast<std::size_t>(2 * cfg.mpc.N));
    EXPECT_EQ(tr->solution(0)[0], again.back().nn.u0[0]);
  }
}

// The smallest added controller: every voting member weighs the same, the rest is Dropout MPC's.
TEST(Controllers, MeanVoteMpcBlendsTheMeanOfTheVotersFirstInputs) {
  ExperimentConfig cfg =
      load_experiment_config(test::source_dir() + "/configs/parking.json",
                             {"ensemble.M=5", "model.weights=" + test::source_dir() + "/data/jackal_mlp.json"});
  const Mlp mlp = load_mlp(cfg.weights);
  apply_model_defaults(cfg, mlp);
  const auto c = make_controller(cfg, mlp, run_terminal_cost(cfg, mlp), "mean_vote_mpc");
  const StepOutcome o = c->step(0, cfg.start, false);
  ASSERT_EQ(o.members.size(), 5u);
  Vec2 sum = Vec2::Zero();
  int voters = 0;
  for (const MemberOutcome& m : o.members) {
    EXPECT_EQ(m.weight, status_usable(m.status) ? 1.0 : 0.0);
    if (m.weight > 0) sum += m.u0, ++voters;
  }
  ASSERT_GT(voters, 0);
  EXPECT_EQ(o.voters, voters);
  EXPECT_EQ(o.u_ens, Vec2(sum / voters));
  const Vec2 u =
      (cfg.ensemble.lambda * o.u_nn + cfg.ensemble.xi * o.u_ens).cwiseMax(cfg.mpc.u_min).cwiseMin(cfg.mpc.u_max);
  EXPECT_EQ(o.u, u);
  // Dropout MPC on the same step weighs the same members by cost: another input.
  const StepOutcome d =
      make_controller(cfg, mlp, run_terminal_cost(cfg, mlp), "dropout_mpc")->step(0, cfg.start, false);
  EXPECT_EQ(d.u_nn, o.u_nn);
  EXPECT_NE(d.u_ens, o.u_ens);
}

}  // namespace
}  // namespace dmpc
