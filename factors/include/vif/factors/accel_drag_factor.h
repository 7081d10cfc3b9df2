#pragma once
/// \file
/// Accelerometer x/y (rotor-drag) residual on one vehicle state, a thin wrapper of
/// AccelDragMeasurement (imu_models.h).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vif/core/state.h"

namespace vif {

/// \f[ r = (a^m_{xy} - h_a(x)) / \sigma_a,\qquad
///     h_a(x) = [-k_1 v_x + b_{a,x},\ -k_1 v_y + b_{a,y}] \f]
/// 2 rows, dimensionless; \f$ a^m_{xy} \f$ the body x/y specific force (m/s², B),
/// \f$ k_1 \f$ the rotor-drag coefficient (1/s), \f$ \sigma_a \f$ the per-sample σ (m/s²).
/// One parameter block: the 19-number state (StateManifold); ambient Jacobian
/// \f$ -(\partial h_a/\partial\delta x)/\sigma_a\,\f$MinusJacobian(x).
class AccelDragFactor : public ceres::SizedCostFunction<2, Ambient::kDim> {
 public:
  /// Throws EstimatorError when sigma_m_s2 is not > 0.
  AccelDragFactor(const Eigen::Vector2d& a_xy_meas_B, double k1, double sigma_m_s2);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector2d a_xy_meas_B_;
  double k1_;
  double inv_sigma_;
};

}  // namespace vif
