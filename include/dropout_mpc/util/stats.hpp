#pragma once
/// @file stats.hpp
/// Summary statistics shared by the run metrics and the audit.
#include <cstdint>
#include <string>
#include <vector>

namespace dmpc {

/// The q-quantile (0 <= q <= 1) of the finite values of v, by linear interpolation between the
/// closest ranks (numpy's default); NaN when no value is finite.
double percentile(std::vector<double> v, double q);

/// A ratio of sums, sum a / sum b, and its 5-95 % block-bootstrap interval: `draws` resamples of
/// the blocks (lists of row indices) with replacement, on the Rng stream (seed, stream).
struct RatioInterval {
  double estimate = 0.0, lo = 0.0, hi = 0.0;
};
RatioInterval block_ratio_interval(const std::vector<double>& a, const std::vector<double>& b,
                                   const std::vector<std::vector<std::size_t>>& blocks, int draws, std::uint64_t seed,
                                   std::uint64_t stream);
/// "better" (the interval below 1: a's sum is smaller), "worse" (above 1) or "not distinguishable".
std::string ratio_verdict(const RatioInterval& r);

}  // namespace dmpc
