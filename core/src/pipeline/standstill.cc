#include "vif/pipeline/standstill.h"

#include <cmath>

namespace vif {

int64_t InitialStandstillEnd(const std::vector<ImuSample>& imu, int64_t t0_ns, const InitConfig& init) {
  const int64_t window_ns = static_cast<int64_t>(std::llround(init.standstill_window_s * 1e9));
  size_t i = 0;
  while (i < imu.size() && imu[i].t_ns < t0_ns) ++i;
  // Reference means over [t0, t0 + window].
  Eigen::Vector3d a0 = Eigen::Vector3d::Zero(), w0 = Eigen::Vector3d::Zero();
  size_t n0 = 0;
  size_t j = i;
  for (; j < imu.size() && imu[j].t_ns <= t0_ns + window_ns; ++j, ++n0) {
    a0 += imu[j].a_I;
    w0 += imu[j].w_I;
  }
  if (n0 == 0 || j == imu.size()) return t0_ns;
  a0 /= static_cast<double>(n0);
  w0 /= static_cast<double>(n0);
  // Trailing window sums, slid sample by sample.
  Eigen::Vector3d sum_a = Eigen::Vector3d::Zero(), sum_w = Eigen::Vector3d::Zero();
  size_t first = i;
  for (size_t k = i; k < imu.size(); ++k) {
    sum_a += imu[k].a_I;
    sum_w += imu[k].w_I;
    while (imu[first].t_ns <= imu[k].t_ns - window_ns) {
      sum_a -= imu[first].a_I;
      sum_w -= imu[first].w_I;
      ++first;
    }
    if (imu[k].t_ns < t0_ns + window_ns) continue;
    const double n = static_cast<double>(k - first + 1);
    if ((sum_a / n - a0).norm() > init.standstill_max_accel_change ||
        (sum_w / n - w0).norm() > init.standstill_max_gyro_change)
      return imu[k].t_ns;
  }
  return imu.back().t_ns + 1;
}

}  // namespace vif
