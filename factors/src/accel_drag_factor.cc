#include "vif/factors/accel_drag_factor.h"

#include <cmath>

#include "vif/core/error.h"
#include "vif/core/imu_models.h"

namespace vif {

AccelDragFactor::AccelDragFactor(const Eigen::Vector2d& a_xy_meas_B, double k1, double sigma_m_s2)
    : a_xy_meas_B_(a_xy_meas_B), k1_(k1), inv_sigma_(1.0 / sigma_m_s2) {
  if (!(sigma_m_s2 > 0) || !std::isfinite(sigma_m_s2)) {
    throw EstimatorError("AccelDragFactor: sigma must be > 0 m/s^2");
  }
}

bool AccelDragFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const bool want = jacobians && jacobians[0];
  Eigen::Matrix<double, 2, Tangent::kDim> d_h_d_x;
  const Eigen::Vector2d h = AccelDragMeasurement<double>(x, k1_, want ? &d_h_d_x : nullptr);
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = inv_sigma_ * (a_xy_meas_B_ - h);
  if (want) {
    Eigen::Map<Eigen::Matrix<double, 2, Ambient::kDim, Eigen::RowMajor>> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = -inv_sigma_ * d_h_d_x * MinusJacobian(x);
  }
  return true;
}

}  // namespace vif
