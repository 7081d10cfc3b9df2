#pragma once
/// \file
/// Zero-velocity pseudo-measurement while the vehicle stands still (before take-off),
/// written once for the EKF update and the smoother's ZeroVelocityFactor.
///
/// On the ground with the rotors spinning the drag model does not hold (the ground, not
/// the air, holds the vehicle), and without parallax vision cannot tell a slow drift from
/// features far away. While the log shows the vehicle at rest (InitialStandstillEnd in
/// pipeline/standstill.h), the body velocity is measured as zero:
/// \f[ h_z(x) = v_B\ \text{(m/s)},\qquad z = 0,\qquad R = \sigma_z^2 I_3. \f]

#include <Eigen/Core>

#include "vif/core/state.h"

namespace vif {

/// \f$ h_z(x) = v_B \f$ (m/s, body frame), optional \f$ \partial h_z / \partial \delta x \f$ (3x18).
template <typename T>
Vec3<T> ZeroVelocityMeasurement(const VehicleState<T>& x, Eigen::Matrix<T, 3, 18>* d_h_d_x = nullptr) {
  if (d_h_d_x) {
    d_h_d_x->setZero();
    d_h_d_x->template block<3, 3>(0, Tangent::kV).setIdentity();
  }
  return x.v_B;
}

}  // namespace vif
