#include "dropout_mpc/control/delay_compensation.hpp"

#include <utility>

namespace dmpc {

DelayCompensated::DelayCompensated(std::unique_ptr<Controller> inner, std::unique_ptr<Dynamics> model, Integrator integ,
                                   double period, int delay_steps)
    : inner_(std::move(inner)), model_(std::move(model)), integ_(integ), period_(period), n_(delay_steps) {
  reset();
}

StepOutcome DelayCompensated::step(long long step, const Vec3& x, bool keep_horizons) {
  Vec3 xp = x;
  for (const Vec2& u : sent_) xp = model_->step(integ_, period_, xp, u, nullptr, nullptr);
  solved_from_ = xp;
  StepOutcome out = inner_->step(step, xp, keep_horizons);
  if (n_ > 0) {
    sent_.pop_front();
    sent_.push_back(out.u);
  }
  return out;
}

void DelayCompensated::reset() {
  inner_->reset();
  sent_.assign(static_cast<std::size_t>(n_), Vec2::Zero());
  solved_from_ = Vec3::Constant(NAN);
}

}  // namespace dmpc
