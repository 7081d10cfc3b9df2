#include "vif/core/state.h"

namespace vif {

Eigen::Matrix<double, Ambient::kDim, Tangent::kDim> PlusJacobian(const State& x) {
  Eigen::Matrix<double, Ambient::kDim, Tangent::kDim> J;
  J.setZero();
  J.block<3, 3>(Ambient::kP, Tangent::kP).setIdentity();
  J.block<3, 3>(Ambient::kV, Tangent::kV).setIdentity();
  // q ⊗ Exp(δθ) ≈ q ⊗ [1, δθ/2]  ⇒  ∂/∂δθ = ½ L(q)[:, 1:3].
  J.block<4, 3>(Ambient::kQ, Tangent::kTheta) = 0.5 * QuatLeftMatrix(x.q_W_B).rightCols<3>();
  J.block<3, 3>(Ambient::kW, Tangent::kW).setIdentity();
  J.block<3, 3>(Ambient::kBg, Tangent::kBg).setIdentity();
  J.block<3, 3>(Ambient::kBa, Tangent::kBa).setIdentity();
  return J;
}

Eigen::Matrix<double, Tangent::kDim, Ambient::kDim> MinusJacobian(const State& x) {
  Eigen::Matrix<double, Tangent::kDim, Ambient::kDim> J;
  J.setZero();
  J.block<3, 3>(Tangent::kP, Ambient::kP).setIdentity();
  J.block<3, 3>(Tangent::kV, Ambient::kV).setIdentity();
  // Log(q_x⁻¹ ⊗ q_y) ≈ 2 vec(L(q_x)ᵀ q_y) near q_y = q_x.
  J.block<3, 4>(Tangent::kTheta, Ambient::kQ) = 2.0 * QuatLeftMatrix(x.q_W_B).transpose().bottomRows<3>();
  J.block<3, 3>(Tangent::kW, Ambient::kW).setIdentity();
  J.block<3, 3>(Tangent::kBg, Ambient::kBg).setIdentity();
  J.block<3, 3>(Tangent::kBa, Ambient::kBa).setIdentity();
  return J;
}

PoseWI ImuPose(const State& x, const Eigen::Quaterniond& q_B_I) {
  return PoseWI{x.p_W_B, (x.q_W_B * q_B_I).normalized()};
}

}  // namespace vif
