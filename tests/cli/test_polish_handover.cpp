// box_ddp's early hand-over to the polish (mpc.solver.box_ddp.polish_mu, issue 47): on the
// Warthog velocity-state model, where DDP stalls at rate chains, the neural MPC run with the
// default (polish at the second failed line search) and with polish_mu = reg_max (polish only
// once mu passes reg_max) converges every solve in both; where a step solved from the same state
// in both runs, the costs agree; and the early hand-over takes fewer rollouts (measured: 706
// against 1,605 over 40 steps).
#include <gtest/gtest.h>

#include <cmath>

#include "support/test_util.hpp"

namespace dmpc {
namespace {

TEST(PolishHandover, TheEarlyPolishReachesTheSameCostsInFewerRollouts) {
  const std::string dir = test::temp_dir("polish_handover");
  const std::string base =
      "run --config configs/warthog_point_goal.json --set 'controllers=[\"neural_mpc\"]' --set scenario.max_time=4 ";
  auto r = test::run_dmpc(base + "--out " + dir + "/early");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_dmpc(base + "--set mpc.solver.box_ddp.polish_mu=1e8 --out " + dir + "/late");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto early = test::read_text_csv(dir + "/early/neural_mpc/solves.csv");
  const auto late = test::read_text_csv(dir + "/late/neural_mpc/solves.csv");
  ASSERT_EQ(early.rows.size(), late.rows.size());
  long ev_early = 0, ev_late = 0;
  int same_state = 0;
  for (std::size_t i = 0; i < early.rows.size(); ++i) {
    const auto &a = early.rows[i], &b = late.rows[i];
    EXPECT_EQ(a[early.col("status")], "ok") << i;
    EXPECT_EQ(b[late.col("status")], "ok") << i;
    ev_early += std::stol(a[early.col("evaluations")]);
    ev_late += std::stol(b[late.col("evaluations")]);
    bool same = true;
    for (const char* c : {"from_x", "from_y", "from_theta", "from_v_b", "from_omega_b"})
      same = same && a[early.col(c)] == b[late.col(c)];
    if (!same) continue;
    ++same_state;
    const double ca = std::stod(a[early.col("cost")]), cb = std::stod(b[late.col("cost")]);
    EXPECT_NEAR(ca, cb, 1e-9 * cb) << "step " << i;
  }
  EXPECT_GE(same_state, 10);  // measured: 18 of 40, equal to 1.2e-12
  EXPECT_LT(ev_early, 0.6 * ev_late) << ev_early << " against " << ev_late;
}

}  // namespace
}  // namespace dmpc
