#pragma once
/// @file interrupt.hpp
/// Cooperative interruption: the CLI installs SIGINT/SIGTERM handlers that set a flag; long
/// loops (closed loop, training, sweeps) poll it and throw Interrupted, so that the caller can
/// remove a partial result before exiting.
#include <stdexcept>

namespace dmpc {

class Interrupted : public std::runtime_error {
 public:
  Interrupted() : std::runtime_error("interrupted by signal") {}
};

/// Installs handlers for SIGINT and SIGTERM that only set the flag.
void install_interrupt_handlers();
/// The signal received (0 if none).
int interrupt_signal();
/// Throws Interrupted if a signal was received, or if this thread's poll (below) says so.
void throw_if_interrupted();

/// A host that keeps its own signal handling (the Python package: the interpreter's SIGINT
/// handler) installs a poll on the thread that runs a long loop; throw_if_interrupted calls it at
/// most every `every_ms` of wall time, and throws Interrupted when it returns true. Scoped: the
/// previous poll (usually none) is restored on destruction.
class InterruptPoll {
 public:
  InterruptPoll(bool (*poll)(), double every_ms);
  ~InterruptPoll();
  InterruptPoll(const InterruptPoll&) = delete;
  InterruptPoll& operator=(const InterruptPoll&) = delete;

 private:
  bool (*prev_poll_)();
  double prev_every_ms_;
};

}  // namespace dmpc
