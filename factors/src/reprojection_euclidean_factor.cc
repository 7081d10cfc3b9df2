#include "vif/factors/reprojection_euclidean_factor.h"

#include <cmath>

#include "vif/core/error.h"

namespace vif {

ReprojectionEuclideanFactor::ReprojectionEuclideanFactor(const Eigen::Vector2d& uv_px, const CameraIntrinsics& camera,
                                                         const CameraExtrinsics& extrinsics, double sigma_px)
    : uv_px_(uv_px), camera_(camera), extrinsics_(extrinsics), inv_sigma_(1.0 / sigma_px) {
  if (!(sigma_px > 0) || !std::isfinite(sigma_px)) {
    throw EstimatorError("ReprojectionEuclideanFactor: sigma must be > 0 px");
  }
}

bool ReprojectionEuclideanFactor::Evaluate(double const* const* parameters, double* residuals,
                                           double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const Eigen::Vector3d X_W(parameters[1][0], parameters[1][1], parameters[1][2]);
  const bool want_x = jacobians && jacobians[0];
  const bool want_X = jacobians && jacobians[1];
  Eigen::Matrix<double, 3, Tangent::kDim> d_hC_d_x;
  Eigen::Matrix3d d_hC_d_X;
  const Eigen::Vector3d h_C =
      EuclideanPointInCamera<double>(x, extrinsics_, X_W, want_x ? &d_hC_d_x : nullptr, want_X ? &d_hC_d_X : nullptr);
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, Tangent::kDim> d_uv_d_x;
  Eigen::Matrix<double, 2, 3> d_uv_d_X;
  if (!ProjectWithJacobians<double, 3>(camera_, h_C, &d_hC_d_x, &d_hC_d_X, &uv, want_x ? &d_uv_d_x : nullptr,
                                       want_X ? &d_uv_d_X : nullptr)) {
    return false;
  }
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = inv_sigma_ * (uv_px_ - uv);
  if (want_x) {
    Eigen::Map<Eigen::Matrix<double, 2, Ambient::kDim, Eigen::RowMajor>> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = -inv_sigma_ * d_uv_d_x * MinusJacobian(x);
  }
  if (want_X) {
    Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>> d_r_d_p1(jacobians[1]);
    d_r_d_p1 = -inv_sigma_ * d_uv_d_X;
  }
  return true;
}

}  // namespace vif
