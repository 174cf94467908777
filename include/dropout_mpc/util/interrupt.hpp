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
/// Throws Interrupted if a signal was received.
void throw_if_interrupted();

}  // namespace dmpc
