#include "dropout_mpc/util/stats.hpp"

#include <algorithm>
#include <cmath>

#include "dropout_mpc/util/rng.hpp"

namespace dmpc {

double percentile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

RatioInterval block_ratio_interval(const std::vector<double>& a, const std::vector<double>& b,
                                   const std::vector<std::vector<std::size_t>>& blocks, int draws, std::uint64_t seed,
                                   std::uint64_t stream) {
  RatioInterval r;
  double sa = 0.0, sb = 0.0;
  for (const auto& blk : blocks)
    for (std::size_t i : blk) {
      sa += a[i];
      sb += b[i];
    }
  r.estimate = sa / sb;
  std::vector<double> ratio;
  for (int d = 0; d < draws; ++d) {
    Rng rng(seed, stream, static_cast<std::uint64_t>(d));
    double da = 0.0, db = 0.0;
    for (std::size_t k = 0; k < blocks.size(); ++k)
      for (std::size_t i : blocks[static_cast<std::size_t>(rng.below(blocks.size()))]) {
        da += a[i];
        db += b[i];
      }
    ratio.push_back(da / db);
  }
  r.lo = percentile(ratio, 0.05);
  r.hi = percentile(ratio, 0.95);
  return r;
}

std::string ratio_verdict(const RatioInterval& r) {
  if (r.hi < 1.0) return "better";
  if (r.lo > 1.0) return "worse";
  return "not distinguishable";
}

}  // namespace dmpc
