#pragma once
/// \file
/// Deferred vehicle-feature cross terms. Between images, only the vehicle state moves:
/// each IMU step propagates it (\f$ \delta x \leftarrow F\,\delta x \f$) and each reading
/// or zero-velocity measurement updates it (VehicleUpdate). The features are static, but
/// through their cross-covariance with the vehicle \f$ P_{vf} \f$ every vehicle update
/// also moves their means and shrinks their covariance. Applying that at every IMU
/// stamp costs \f$ O(n^2) \f$ in the n feature dimensions; instead the steps are
/// accumulated in three 18-dimensional quantities and applied once, when the features
/// are next needed (the EKF's vision update, the smoother's feature prediction).
///
/// With \f$ P^0_{vf} \f$ the cross-covariance at the last flush and, for the k-th vehicle
/// update since then (measurement Jacobian \f$ H_k \f$, innovation \f$ \nu_k \f$ and
/// covariance \f$ S_k \f$, error-state reset \f$ \Gamma_k \f$), \f$ \Phi \f$ the product of
/// everything applied to the vehicle rows so far:
/// \f[ \Phi \leftarrow F\,\Phi, \qquad
///     \Phi \leftarrow \Gamma_k (I - K_k H_k)\,\Phi \f]
/// \f[ a = \textstyle\sum_k \Phi_k^\top H_k^\top S_k^{-1} \nu_k, \qquad
///     B = \textstyle\sum_k \Phi_k^\top H_k^\top S_k^{-1} H_k \Phi_k \f]
/// (\f$ \Phi_k \f$ the value before update k). The flush then applies
/// \f[ y_f \mathrel{+}= P^{0\top}_{vf}\,a, \quad
///     P_{ff} \mathrel{-}= P^{0\top}_{vf} B\, P^0_{vf}, \quad
///     P_{vf} \leftarrow \Phi\, P^0_{vf}, \f]
/// which is exactly the sequence of Kalman updates on the joint covariance.

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "vif/core/process_model.h"
#include "vif/core/state.h"
#include "vif/core/vehicle_update.h"

namespace vif {

class VehicleCrossTerms {
 public:
  /// Nothing accumulated (Φ = I, a = 0, B = 0).
  void Reset() {
    Phi_.setIdentity();
    B_.setZero();
    a_.setZero();
    pending_ = false;
  }
  /// Whether anything was accumulated since the last Reset or Flush.
  bool pending() const { return pending_; }

  /// One propagation step of the vehicle with process Jacobian F (tangent, 18x18).
  void Propagate(const ProcessJacobian& F) {
    Phi_ = F * Phi_;
    pending_ = true;
  }

  /// One vehicle update (vehicle_update.h) with measurement Jacobian H (M x 18),
  /// innovation ν and the Cholesky factor of S, whose gain and reset are `u`.
  template <int M>
  void Update(const Eigen::Matrix<double, M, 18>& H, const Eigen::Matrix<double, M, 1>& nu,
              const Eigen::LLT<Eigen::Matrix<double, M, M>>& llt, const VehicleUpdate<M>& u) {
    const Eigen::Matrix<double, 18, M> PhiTHt = Phi_.transpose() * H.transpose();
    a_ += PhiTHt * llt.solve(nu);
    B_ += PhiTHt * llt.solve(PhiTHt.transpose());
    Phi_ = (TangentMatrix::Identity() - u.K * H) * Phi_;
    Phi_.middleRows<3>(Tangent::kTheta) = u.Gamma * Phi_.middleRows<3>(Tangent::kTheta);
    pending_ = true;
  }

  /// Applies what was accumulated to the features (see the file comment) and resets.
  /// `P_vf` (18 x n) holds \f$ P^0_{vf} \f$ on entry and \f$ \Phi P^0_{vf} \f$ on return;
  /// `P_ff` (n x n, symmetric) is updated; `dy` (n) receives the features' mean shift.
  void Flush(Eigen::Ref<Eigen::MatrixXd> P_vf, Eigen::Ref<Eigen::MatrixXd> P_ff, Eigen::VectorXd* dy) {
    const Eigen::MatrixXd P_vf0 = P_vf;
    *dy = P_vf0.transpose() * a_;
    const Eigen::MatrixXd B_P_vf0 = B_ * P_vf0;
    // Lower triangle only (B is symmetric), then mirrored.
    P_ff.triangularView<Eigen::Lower>() -= P_vf0.transpose() * B_P_vf0;
    P_ff.triangularView<Eigen::StrictlyUpper>() = P_ff.transpose();
    P_vf.noalias() = Phi_ * P_vf0;
    Reset();
  }

 private:
  TangentMatrix Phi_ = TangentMatrix::Identity();
  TangentMatrix B_ = TangentMatrix::Zero();
  TangentVector<double> a_ = TangentVector<double>::Zero();
  bool pending_ = false;
};

}  // namespace vif
