#include "vif/factors/inverse_depth_anchor_factor.h"

#include <cmath>

#include "vif/core/error.h"

namespace vif {

InverseDepthAnchorFactor::InverseDepthAnchorFactor(const CameraExtrinsics& extrinsics, double rho0, double sigma_rho,
                                                   double sigma_anchor_m)
    : extrinsics_(extrinsics), rho0_(rho0), inv_sigma_rho_(1.0 / sigma_rho), inv_sigma_anchor_(1.0 / sigma_anchor_m) {
  if (!(sigma_rho > 0) || !(sigma_anchor_m > 0)) throw EstimatorError("InverseDepthAnchorFactor: sigmas must be > 0");
}

bool InverseDepthAnchorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const State x = State::FromAmbient(parameters[0]);
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> y(parameters[1]);
  const Eigen::Vector3d p_W_C = CameraCentre(x, extrinsics_);
  Eigen::Map<Eigen::Vector4d> r(residuals);
  r.head<3>() = inv_sigma_anchor_ * (y.head<3>() - p_W_C);
  r[3] = inv_sigma_rho_ * (y[5] - rho0_);
  if (jacobians && jacobians[0]) {
    Eigen::Matrix<double, 4, Tangent::kDim> J_t = Eigen::Matrix<double, 4, Tangent::kDim>::Zero();
    J_t.block<3, 3>(0, Tangent::kP) = -inv_sigma_anchor_ * Eigen::Matrix3d::Identity();
    // ∂(R Exp(δθ) p_BC)/∂δθ = -R [p_BC]×, and the residual has -p_WC.
    J_t.block<3, 3>(0, Tangent::kTheta) =
        inv_sigma_anchor_ * x.q_W_B.toRotationMatrix() * Hat<double>(extrinsics_.p_B_C);
    Eigen::Map<Eigen::Matrix<double, 4, Ambient::kDim, Eigen::RowMajor>> J(jacobians[0]);
    J = J_t * MinusJacobian(x);
  }
  if (jacobians && jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 4, 6, Eigen::RowMajor>> J(jacobians[1]);
    J.setZero();
    J.block<3, 3>(0, 0) = inv_sigma_anchor_ * Eigen::Matrix3d::Identity();
    J(3, 5) = inv_sigma_rho_;
  }
  return true;
}

}  // namespace vif
