#pragma once
/// \file
/// Reprojection residual of an inverse-depth feature, a thin wrapper of
/// InverseDepthPointInCamera and ProjectWithJacobians (feature_models.h).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vif/core/camera.h"
#include "vif/core/feature_models.h"
#include "vif/core/state.h"

namespace vif {

/// \f[ r = (z - \pi(h_C(x, y))) / \sigma_{px},\qquad
///     h_C = R_{BC}^\top\big(R_{WB}^\top(\rho\,(x_0 - p_{WB}) + m(\theta,\phi)) - \rho\,p_{BC}\big)
///     \f]
/// 2 rows, dimensionless; z the measured (distorted) pixel (px), π the camera
/// projection with distortion (camera.h), \f$ \sigma_{px} \f$ per pixel axis (px).
/// Parameter blocks: the 19-number state x (StateManifold) and the 6-number
/// inverse-depth feature \f$ y = [x_0, y_0, z_0\ (W, m),\ \theta, \phi\ (rad),\ \rho\ (1/m)] \f$
/// (Euclidean vector space). Jacobians \f$ -\partial\pi/\partial h_C\,\partial h_C/\partial(\delta
/// x, y) / \sigma_{px} \f$, the state one as ambient \f$ J_t\,\f$MinusJacobian(x).
///
/// Behind the camera (\f$ h_z \le 10^{-9}|h_C| \f$, where Project fails) Evaluate returns
/// false: Ceres then treats the trial step as invalid and shrinks the trust region,
/// the accepted way to say "no residual here". The caller must make sure the point
/// is in front of the camera at the initial values, or Solve stops at once.
class ReprojectionInverseDepthFactor : public ceres::SizedCostFunction<2, Ambient::kDim, 6> {
 public:
  /// Throws EstimatorError when sigma_px is not > 0.
  ReprojectionInverseDepthFactor(const Eigen::Vector2d& uv_px, const CameraIntrinsics& camera,
                                 const CameraExtrinsics& extrinsics, double sigma_px);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  /// The measured pixel (px).
  const Eigen::Vector2d& uv_px() const { return uv_px_; }

 private:
  Eigen::Vector2d uv_px_;
  CameraIntrinsics camera_;
  CameraExtrinsics extrinsics_;
  double inv_sigma_;
};

}  // namespace vif
