#pragma once
/// \file
/// What the EKF's undelayed initialisation of an inverse-depth feature knows, as a
/// residual: the anchor is the camera centre of the first-observing state, and the
/// inverse depth starts at ρ0 with σ_ρ (the first pixel itself is an ordinary
/// reprojection residual).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vif/core/feature_models.h"
#include "vif/core/state.h"

namespace vif {

/// \f[ r = \big[\,(x_0 - p_{WC}(x))/\sigma_a;\ (\rho - \rho_0)/\sigma_\rho\,\big],\qquad
///     p_{WC}(x) = p_{WB} + R_{WB}\,p_{BC} \f]
/// 4 rows, dimensionless. Blocks: the anchor state x (19, StateManifold) and the feature
/// y = [x0 (W, m), θ, φ (rad), ρ (1/m)]. In the EKF the anchor equals the camera centre
/// exactly (zero variance); here \f$ \sigma_a \f$ (m) is small but finite, which is the one
/// formulation difference between the two estimators on inverse-depth features.
class InverseDepthAnchorFactor : public ceres::SizedCostFunction<4, Ambient::kDim, 6> {
 public:
  InverseDepthAnchorFactor(const CameraExtrinsics& extrinsics, double rho0, double sigma_rho, double sigma_anchor_m);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  CameraExtrinsics extrinsics_;
  double rho0_;
  double inv_sigma_rho_;
  double inv_sigma_anchor_;
};

}  // namespace vif
