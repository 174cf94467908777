#include "dropout_mpc/plant/plant.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "dropout_mpc/util/error.hpp"
#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

Vec3 jackal_derivative(const PlantParams& p, const Vec3& x, const Vec2& u, const Vec3& w) {
  const double turn = p.slip_omega * u[1] + w[2];
  return Vec3(p.slip_v * u[0] * std::cos(x[2]) + w[0], p.slip_v * u[0] * std::sin(x[2]) + w[1],
              p.omega_bias != 0.0 ? turn + p.omega_bias : turn);
}

Vec2 saturate(const Vec2& u, const Vec2& limit) { return u.cwiseMax(-limit).cwiseMin(limit); }

Vec2 saturate(const Vec2& u, const Vec2& u_min, const Vec2& u_max) { return u.cwiseMax(u_min).cwiseMin(u_max); }

Vec3 plant_noise(const PlantParams& p, std::uint64_t k) {
  if (p.noise_std.isZero(0.0)) return Vec3::Zero();
  Rng rng(p.seed, static_cast<std::uint64_t>(Stream::PlantNoise), k);
  Vec3 w;
  for (int i = 0; i < 3; ++i) w[i] = p.noise_std[i] * rng.normal();
  return w;
}

Vec3 plant_step(const PlantParams& p, const Vec3& x, const Vec2& u_cmd, const Vec3& w) {
  const Vec2 u = saturate(u_cmd, p.u_limit);
  const double h = p.dt;
  const Vec3 k1 = jackal_derivative(p, x, u, w);
  const Vec3 k2 = jackal_derivative(p, x + 0.5 * h * k1, u, w);
  const Vec3 k3 = jackal_derivative(p, x + 0.5 * h * k2, u, w);
  const Vec3 k4 = jackal_derivative(p, x + h * k3, u, w);
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

Vec3 plant_advance(const PlantParams& p, const Vec3& x0, const Vec2& u, std::uint64_t k0, int steps) {
  Vec3 x = x0;
  for (int i = 0; i < steps; ++i) x = plant_step(p, x, u, plant_noise(p, k0 + static_cast<std::uint64_t>(i)));
  return x;
}

Vec3 plant_advance(const PlantParams& p, const Vec3& x0, const Vec2& u, std::uint64_t k0, int steps, double radius,
                   const std::vector<Obstacle>& obstacles, PlantContact& contact) {
  Vec3 x = x0;
  contact = PlantContact{};
  for (int i = 0; i < steps; ++i) {
    x = plant_step(p, x, u, plant_noise(p, k0 + static_cast<std::uint64_t>(i)));
    const double c = clearance(x.head<2>(), radius, obstacles);
    contact.min_clearance = std::min(contact.min_clearance, c);
    if (c < 0.0) {
      contact.contact_substep = i + 1;
      break;
    }
  }
  return x;
}

int PlantParams::delay_steps() const { return static_cast<int>(std::llround(delay / dt)); }

Plant::Plant(const PlantParams& p, const Vec3& x0) : p_(p), x_(x0) {
  for (int i = 0; i < 2; ++i) alpha_[i] = p.time_constant[i] > 0.0 ? -std::expm1(-p.dt / p.time_constant[i]) : 1.0;
  line_.assign(static_cast<std::size_t>(std::max(0, p.delay_steps())),
               Vec2::Zero());  // at rest before the first command
}

void Plant::prime(const Vec2& realized, const std::vector<Vec2>& line) {
  if (line.size() != line_.size())
    throw InputError("Plant::prime: " + std::to_string(line.size()) + " delayed commands for a delay line of " +
                     std::to_string(line_.size()));
  r_ = realized;
  line_.assign(line.begin(), line.end());
}

Vec2 Plant::actuate(const Vec2& u) {
  const Vec2 cmd = saturate(u, p_.u_limit);
  if (!p_.has_actuator()) return r_ = cmd;
  line_.push_back(cmd);
  const Vec2 delayed = line_.front();
  line_.pop_front();
  r_ += alpha_.cwiseProduct(delayed - r_);
  return r_;
}

void Plant::advance(const Vec2& u, std::uint64_t k0, int steps) {
  for (int i = 0; i < steps; ++i)
    x_ = plant_step(p_, x_, actuate(u), plant_noise(p_, k0 + static_cast<std::uint64_t>(i)));
}

void Plant::advance(const Vec2& u, std::uint64_t k0, int steps, double radius, const std::vector<Obstacle>& obstacles,
                    PlantContact& contact) {
  contact = PlantContact{};
  for (int i = 0; i < steps; ++i) {
    x_ = plant_step(p_, x_, actuate(u), plant_noise(p_, k0 + static_cast<std::uint64_t>(i)));
    const double c = clearance(x_.head<2>(), radius, obstacles);
    contact.min_clearance = std::min(contact.min_clearance, c);
    if (c < 0.0) {
      contact.contact_substep = i + 1;
      break;
    }
  }
}

}  // namespace dmpc
