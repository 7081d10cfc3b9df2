#pragma once
/// \file
/// The Kalman update of a vehicle state and its 18x18 error covariance by a measurement of
/// that state alone (gyro + accel-drag readings, zero velocity), written once for the EKF
/// and for the smoother's running prediction between its nodes.
///
/// With innovation \f$ \nu \f$, \f$ P H^\top \f$ and \f$ S = H P H^\top + R = U^\top U \f$:
/// \f[ K = P H^\top S^{-1},\quad \delta x = K \nu,\quad x \leftarrow x \boxplus \delta x,\quad
///     P \leftarrow \Gamma\,(P - P H^\top S^{-1} H P)\,\Gamma^\top \f]
/// with \f$ \Gamma = J_r(\delta\theta) \f$ on the rotation block (the error-state reset).

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "vif/core/so3.h"
#include "vif/core/state.h"

namespace vif {

template <int M>
struct VehicleUpdate {
  Eigen::Matrix<double, 18, M> K;
  TangentVector<double> dx;
  Eigen::Matrix3d Gamma;  ///< reset Jacobian on the rotation rows/columns
};

/// Applies the update to x and P (tangent, 18x18) and returns K, δx and Γ.
template <int M>
VehicleUpdate<M> UpdateVehicleState(State* x, TangentMatrix* P, const Eigen::Matrix<double, M, 1>& nu,
                                    const Eigen::Matrix<double, 18, M>& PHt,
                                    const Eigen::LLT<Eigen::Matrix<double, M, M>>& llt) {
  VehicleUpdate<M> u;
  u.K = llt.solve(PHt.transpose()).transpose();
  u.dx = u.K * nu;
  u.Gamma = RightJacobian<double>(Eigen::Vector3d(u.dx.template segment<3>(Tangent::kTheta)));
  *x = x->Plus(u.dx);
  const Eigen::Matrix<double, 18, M> L = PHt * llt.matrixU().solve(Eigen::Matrix<double, M, M>::Identity());
  TangentMatrix P_new = *P - L * L.transpose();
  P_new.middleRows<3>(Tangent::kTheta) = u.Gamma * P_new.middleRows<3>(Tangent::kTheta);
  P_new.middleCols<3>(Tangent::kTheta) = P_new.middleCols<3>(Tangent::kTheta) * u.Gamma.transpose();
  *P = 0.5 * (P_new + P_new.transpose());
  return u;
}

}  // namespace vif
