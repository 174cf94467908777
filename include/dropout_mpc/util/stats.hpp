#pragma once
/// @file stats.hpp
/// Summary statistics shared by the run metrics and the audit.
#include <vector>

namespace dmpc {

/// The q-quantile (0 <= q <= 1) of the finite values of v, by linear interpolation between the
/// closest ranks (numpy's default); NaN when no value is finite.
double percentile(std::vector<double> v, double q);

}  // namespace dmpc
