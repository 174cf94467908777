#pragma once
/// @file thread_pool.hpp
/// A fixed pool of worker threads running parallel_for over task indices. The calling thread
/// works too (worker 0), so `threads` = 1 runs everything inline. Each task learns the index of
/// the worker running it, to use that worker's own solver and workspace without locks.
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace dmpc {

class ThreadPool {
 public:
  /// threads <= 0: std::thread::hardware_concurrency().
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return size_; }
  /// Runs fn(task, worker) for task in [0, n); returns when all are done. The first exception
  /// thrown by a task is rethrown here after all tasks finished.
  void parallel_for(int n, const std::function<void(int task, int worker)>& fn);

 private:
  void work(int worker);
  void drain(int worker);

  int size_;
  std::vector<std::thread> threads_;
  std::mutex mu_;
  std::condition_variable cv_start_, cv_done_;
  const std::function<void(int, int)>* fn_ = nullptr;
  int n_ = 0, next_ = 0, active_ = 0;
  long long generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace dmpc
