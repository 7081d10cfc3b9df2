#include "vif/factors/zero_velocity_factor.h"

#include <cmath>

#include "vif/core/error.h"
#include "vif/core/zero_velocity.h"

namespace vif {

ZeroVelocityFactor::ZeroVelocityFactor(double sigma_m_s) : inv_sigma_(1.0 / sigma_m_s) {
  if (!(sigma_m_s > 0) || !std::isfinite(sigma_m_s)) {
    throw EstimatorError("ZeroVelocityFactor: sigma must be > 0 m/s");
  }
}

bool ZeroVelocityFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const bool want = jacobians && jacobians[0];
  Eigen::Matrix<double, 3, Tangent::kDim> d_h_d_x;
  const Eigen::Vector3d h = ZeroVelocityMeasurement<double>(x, want ? &d_h_d_x : nullptr);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = -inv_sigma_ * h;
  if (want) {
    Eigen::Map<Eigen::Matrix<double, 3, Ambient::kDim, Eigen::RowMajor>> d_r_d_x(jacobians[0]);
    d_r_d_x = -inv_sigma_ * d_h_d_x * MinusJacobian(x);
  }
  return true;
}

}  // namespace vif
