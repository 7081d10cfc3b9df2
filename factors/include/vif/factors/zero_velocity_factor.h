#pragma once
/// \file
/// Zero-velocity residual on one vehicle state while it stands still, a thin wrapper of
/// ZeroVelocityMeasurement (core/zero_velocity.h).

#include <ceres/sized_cost_function.h>

#include "vif/core/state.h"

namespace vif {

/// \f[ r = (0 - h_z(x)) / \sigma_z,\qquad h_z(x) = v_B \f]
/// 3 rows, dimensionless; \f$ \sigma_z \f$ (m/s) the σ of the zero-velocity measurement per
/// body axis. One parameter block: the 19-number state (StateManifold).
/// \f$ \partial r/\partial\delta x = -\partial h_z/\partial\delta x / \sigma_z \f$, returned as
/// the ambient Jacobian \f$ J_t\,\f$MinusJacobian(x).
class ZeroVelocityFactor : public ceres::SizedCostFunction<3, Ambient::kDim> {
 public:
  /// Throws EstimatorError when sigma_m_s is not > 0.
  explicit ZeroVelocityFactor(double sigma_m_s);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  double inv_sigma_;
};

}  // namespace vif
