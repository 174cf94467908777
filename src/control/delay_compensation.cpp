#include "dropout_mpc/control/delay_compensation.hpp"

#include <utility>

namespace dmpc {

template <int NX>
DelayPredictionT<NX>::DelayPredictionT(std::unique_ptr<DynamicsT<NX>> model, Integrator integ, double period,
                                       int delay_steps)
    : model_(std::move(model)), integ_(integ), period_(period), n_(delay_steps) {
  reset();
}

template <int NX>
VecN<NX> DelayPredictionT<NX>::predict(const VecN<NX>& x) {
  VecN<NX> xp = x;
  for (const Vec2& u : sent_) xp = model_->step(integ_, period_, xp, u, nullptr, nullptr);
  return xp;
}

template <int NX>
void DelayPredictionT<NX>::sent(const Vec2& u) {
  if (n_ == 0) return;
  sent_.pop_front();
  sent_.push_back(u);
}

template <int NX>
void DelayPredictionT<NX>::reset() {
  sent_.assign(static_cast<std::size_t>(n_), Vec2::Zero());
}

template class DelayPredictionT<3>;
template class DelayPredictionT<5>;

}  // namespace dmpc
