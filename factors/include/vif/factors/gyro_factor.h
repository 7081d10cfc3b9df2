#pragma once
/// \file
/// Gyro residual on one vehicle state, a thin wrapper of GyroMeasurement (imu_models.h).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vif/core/state.h"

namespace vif {

/// \f[ r = (\omega^m_B - h_g(x)) / \sigma_g,\qquad h_g(x) = \omega_B + b_g \f]
/// 3 rows, dimensionless; \f$ \omega^m_B \f$ the gyro reading rotated into B (rad/s),
/// \f$ \sigma_g \f$ its discrete white-noise σ per axis (rad/s; the EKF uses
/// gyro_noise_density·√rate). One parameter block: the 19-number state (StateManifold).
/// \f$ \partial r/\partial\delta x = -\partial h_g/\partial\delta x / \sigma_g \f$, returned as
/// the ambient Jacobian \f$ J_t\,\f$MinusJacobian(x).
class GyroFactor : public ceres::SizedCostFunction<3, Ambient::kDim> {
 public:
  /// Throws EstimatorError when sigma_rad_s is not > 0.
  GyroFactor(const Eigen::Vector3d& w_meas_B, double sigma_rad_s);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d w_meas_B_;
  double inv_sigma_;
};

}  // namespace vif
