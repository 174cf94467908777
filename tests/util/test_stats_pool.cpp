#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <set>
#include <stdexcept>
#include <thread>

#include "dropout_mpc/control/thread_pool.hpp"
#include "dropout_mpc/util/stats.hpp"

namespace dmpc {
namespace {

TEST(Percentile, InterpolatesBetweenClosestRanksAsNumpyDoes) {
  // numpy.percentile([3, 1, 4, 1, 5], [0, 25, 50, 90, 100]) = 1, 1, 3, 4.6, 5
  const std::vector<double> v = {3, 1, 4, 1, 5};
  EXPECT_EQ(percentile(v, 0.0), 1.0);
  EXPECT_EQ(percentile(v, 0.25), 1.0);
  EXPECT_EQ(percentile(v, 0.5), 3.0);
  EXPECT_NEAR(percentile(v, 0.9), 4.6, 1e-12);
  EXPECT_EQ(percentile(v, 1.0), 5.0);
  EXPECT_NEAR(percentile({1, 2}, 0.5), 1.5, 1e-15);
  EXPECT_EQ(percentile({7}, 0.3), 7.0);
  // Non-finite values are left out; with none finite, NaN.
  EXPECT_EQ(percentile({NAN, 2, INFINITY, 4}, 0.5), 3.0);
  EXPECT_TRUE(std::isnan(percentile({NAN, NAN}, 0.5)));
  EXPECT_TRUE(std::isnan(percentile({}, 0.5)));
}

TEST(ThreadPool, RunsEveryTaskOnceOnItsWorkersAndTheCaller) {
  ThreadPool pool(3);
  ASSERT_EQ(pool.size(), 3);
  for (int round = 0; round < 20; ++round) {  // the pool is reused across calls
    std::vector<std::atomic<int>> runs(101);
    std::atomic<int> bad_worker{0};
    pool.parallel_for(101, [&](int task, int worker) {
      runs[task]++;
      if (worker < 0 || worker >= 3) bad_worker++;
    });
    for (int i = 0; i < 101; ++i) ASSERT_EQ(runs[i].load(), 1) << "task " << i << " round " << round;
    EXPECT_EQ(bad_worker.load(), 0);
  }
  pool.parallel_for(0, [](int, int) { FAIL() << "no task to run"; });
}

TEST(ThreadPool, OneThreadRunsInlineInOrder) {
  ThreadPool pool(1);
  std::vector<int> order;
  const auto caller = std::this_thread::get_id();
  pool.parallel_for(5, [&](int task, int worker) {
    EXPECT_EQ(worker, 0);
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(task);
  });
  EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4}));
}

TEST(ThreadPool, RethrowsATasksExceptionAfterEveryTaskFinished) {
  ThreadPool pool(2);
  std::atomic<int> finished{0};
  EXPECT_THROW(pool.parallel_for(50,
                                 [&](int task, int) {
                                   finished++;
                                   if (task == 7) throw std::runtime_error("task 7");
                                 }),
               std::runtime_error);
  EXPECT_EQ(finished.load(), 50);
  // Still usable afterwards.
  std::atomic<int> n{0};
  pool.parallel_for(10, [&](int, int) { n++; });
  EXPECT_EQ(n.load(), 10);
}

}  // namespace
}  // namespace dmpc
