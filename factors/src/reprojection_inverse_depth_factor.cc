#include "vif/factors/reprojection_inverse_depth_factor.h"

#include <cmath>

#include "vif/core/error.h"

namespace vif {

ReprojectionInverseDepthFactor::ReprojectionInverseDepthFactor(const Eigen::Vector2d& uv_px,
                                                               const CameraIntrinsics& camera,
                                                               const CameraExtrinsics& extrinsics, double sigma_px)
    : uv_px_(uv_px), camera_(camera), extrinsics_(extrinsics), inv_sigma_(1.0 / sigma_px) {
  if (!(sigma_px > 0) || !std::isfinite(sigma_px)) {
    throw EstimatorError("ReprojectionInverseDepthFactor: sigma must be > 0 px");
  }
}

bool ReprojectionInverseDepthFactor::Evaluate(double const* const* parameters, double* residuals,
                                              double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> y(parameters[1]);
  const bool want_x = jacobians && jacobians[0];
  const bool want_y = jacobians && jacobians[1];
  Eigen::Matrix<double, 3, Tangent::kDim> d_hC_d_x;
  Eigen::Matrix<double, 3, 6> d_hC_d_y;
  const Eigen::Vector3d h_C = InverseDepthPointInCamera<double>(x, extrinsics_, y.eval(), want_x ? &d_hC_d_x : nullptr,
                                                                want_y ? &d_hC_d_y : nullptr);
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, Tangent::kDim> d_uv_d_x;
  Eigen::Matrix<double, 2, 6> d_uv_d_y;
  if (!ProjectWithJacobians<double, 6>(camera_, h_C, &d_hC_d_x, &d_hC_d_y, &uv, want_x ? &d_uv_d_x : nullptr,
                                       want_y ? &d_uv_d_y : nullptr)) {
    return false;
  }
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = inv_sigma_ * (uv_px_ - uv);
  if (want_x) {
    Eigen::Map<Eigen::Matrix<double, 2, Ambient::kDim, Eigen::RowMajor>> d_r_d_p0(jacobians[0]);
    d_r_d_p0 = -inv_sigma_ * d_uv_d_x * MinusJacobian(x);
  }
  if (want_y) {
    Eigen::Map<Eigen::Matrix<double, 2, 6, Eigen::RowMajor>> d_r_d_p1(jacobians[1]);
    d_r_d_p1 = -inv_sigma_ * d_uv_d_y;
  }
  return true;
}

}  // namespace vif
