#pragma once
/// \file
/// Reprojection residual of a Euclidean feature, a thin wrapper of
/// EuclideanPointInCamera and ProjectWithJacobians (feature_models.h).

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vif/core/camera.h"
#include "vif/core/feature_models.h"
#include "vif/core/state.h"

namespace vif {

/// \f[ r = (z - \pi(h_C(x, X_W))) / \sigma_{px},\qquad
///     h_C = R_{BC}^\top\big(R_{WB}^\top (X_W - p_{WB}) - p_{BC}\big) \f]
/// 2 rows, dimensionless; z the measured (distorted) pixel (px), π the camera
/// projection (camera.h), \f$ \sigma_{px} \f$ per pixel axis (px). Parameter blocks: the
/// 19-number state x (StateManifold) and the point \f$ X_W \f$ (3 numbers, W, m, Euclidean).
/// Behind the camera Evaluate returns false (an invalid step for Ceres; see
/// ReprojectionInverseDepthFactor).
class ReprojectionEuclideanFactor : public ceres::SizedCostFunction<2, Ambient::kDim, 3> {
 public:
  /// Throws EstimatorError when sigma_px is not > 0.
  ReprojectionEuclideanFactor(const Eigen::Vector2d& uv_px, const CameraIntrinsics& camera,
                              const CameraExtrinsics& extrinsics, double sigma_px);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector2d uv_px_;
  CameraIntrinsics camera_;
  CameraExtrinsics extrinsics_;
  double inv_sigma_;
};

}  // namespace vif
