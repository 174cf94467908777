#include "dropout_mpc/plant/jackal.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

Vec3 jackal_derivative(const PlantParams& p, const Vec3& x, const Vec2& u, const Vec3& w) {
  return Vec3(p.slip_v * u[0] * std::cos(x[2]) + w[0], p.slip_v * u[0] * std::sin(x[2]) + w[1],
              p.slip_omega * u[1] + w[2]);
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

}  // namespace dmpc
