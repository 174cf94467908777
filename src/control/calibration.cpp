#include "dropout_mpc/control/calibration.hpp"

#include <cmath>

namespace dmpc {

CalibrationStats calibration_stats(const std::vector<Eigen::Vector3d>& err, const std::vector<Eigen::Vector3d>& std) {
  CalibrationStats c;
  for (int j = 0; j < 3; ++j) {
    double in1 = 0, in2 = 0, in3 = 0, nll = 0, sum = 0, sq = 0, ssum = 0;
    int n = 0;
    for (std::size_t i = 0; i < err.size() && i < std.size(); ++i) {
      const double e = err[i][j], s = std[i][j];
      if (!std::isfinite(e) || !std::isfinite(s) || !(s > 0.0)) continue;
      ++n;
      in1 += std::abs(e) <= s;
      in2 += std::abs(e) <= 2 * s;
      in3 += std::abs(e) <= 3 * s;
      nll += 0.5 * std::log(2 * M_PI * s * s) + e * e / (2 * s * s);
      sum += e;
      sq += e * e;
      ssum += s;
    }
    c.n[j] = n;
    if (n == 0) continue;
    c.coverage1[j] = in1 / n;
    c.coverage2[j] = in2 / n;
    c.coverage3[j] = in3 / n;
    c.nll[j] = nll / n;
    c.bias[j] = sum / n;
    c.rmse[j] = std::sqrt(sq / n);
    c.mean_std[j] = ssum / n;
  }
  return c;
}

}  // namespace dmpc
