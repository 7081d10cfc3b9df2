#include "vif/factors/gyro_factor.h"

#include <cmath>

#include "vif/core/error.h"
#include "vif/core/imu_models.h"

namespace vif {

GyroFactor::GyroFactor(const Eigen::Vector3d& w_meas_B, double sigma_rad_s)
    : w_meas_B_(w_meas_B), inv_sigma_(1.0 / sigma_rad_s) {
  if (!(sigma_rad_s > 0) || !std::isfinite(sigma_rad_s)) {
    throw EstimatorError("GyroFactor: sigma must be > 0 rad/s");
  }
}

bool GyroFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const bool want = jacobians && jacobians[0];
  Eigen::Matrix<double, 3, Tangent::kDim> d_h_d_x;
  const Eigen::Vector3d h = GyroMeasurement<double>(x, want ? &d_h_d_x : nullptr);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = inv_sigma_ * (w_meas_B_ - h);
  if (want) {
    Eigen::Map<Eigen::Matrix<double, 3, Ambient::kDim, Eigen::RowMajor>> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = -inv_sigma_ * d_h_d_x * MinusJacobian(x);
  }
  return true;
}

}  // namespace vif
