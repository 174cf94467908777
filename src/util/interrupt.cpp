#include "dropout_mpc/util/interrupt.hpp"

#include <chrono>
#include <csignal>

namespace dmpc {

namespace {
volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_signal(int sig) { g_signal = sig; }

using Clock = std::chrono::steady_clock;
thread_local bool (*t_poll)() = nullptr;
thread_local double t_every_ms = 0.0;
thread_local Clock::time_point t_last{};
}  // namespace

InterruptPoll::InterruptPoll(bool (*poll)(), double every_ms) : prev_poll_(t_poll), prev_every_ms_(t_every_ms) {
  t_poll = poll;
  t_every_ms = every_ms;
  t_last = Clock::now();
}

InterruptPoll::~InterruptPoll() {
  t_poll = prev_poll_;
  t_every_ms = prev_every_ms_;
}

void install_interrupt_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking waitpid returns EINTR
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int interrupt_signal() { return g_signal; }

void throw_if_interrupted() {
  if (g_signal != 0) throw Interrupted();
  if (t_poll == nullptr) return;
  const Clock::time_point now = Clock::now();
  if (std::chrono::duration<double, std::milli>(now - t_last).count() < t_every_ms) return;
  t_last = now;
  if (t_poll()) throw Interrupted();
}

}  // namespace dmpc
