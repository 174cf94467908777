#pragma once
/// @file rng.hpp
/// Counter-keyed random streams. Every stream is derived from (seed, a, b, c) by SplitMix64
/// hashing, so a draw depends only on its key, never on thread count or schedule. Uniform and
/// Gaussian draws are implemented here (not with <random>'s distributions, whose algorithms are
/// implementation-defined) so that outputs are byte-identical across standard libraries.
#include <cmath>
#include <cstdint>

namespace dmpc {

/// SplitMix64 finaliser: a bijective 64-bit mix.
inline std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// xoshiro256** generator seeded from a key of up to four integers.
class Rng {
 public:
  explicit Rng(std::uint64_t seed, std::uint64_t a = 0, std::uint64_t b = 0, std::uint64_t c = 0) {
    std::uint64_t k = splitmix64(seed);
    k = splitmix64(k ^ splitmix64(a + 0x1234567ULL));
    k = splitmix64(k ^ splitmix64(b + 0x89ABCDEFULL));
    k = splitmix64(k ^ splitmix64(c + 0x13579BDFULL));
    for (auto& s : s_) {
      k = splitmix64(k);
      s = k;
    }
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) { return static_cast<std::uint64_t>(uniform() * static_cast<double>(n)); }
  /// Standard normal by Box-Muller (one value per two uniforms; no cached state).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

/// Stream identifiers, so that independent uses of one seed never share a stream.
enum class Stream : std::uint64_t {
  PlantNoise = 1,
  DropoutMask = 2,
  DataGen = 3,
  Training = 4,
  Predict = 5,
  Audit = 6,
  Calibrate = 7,
  PlantFit = 8,
  Evaluate = 9
};

}  // namespace dmpc
