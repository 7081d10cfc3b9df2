#pragma once
/// \file
/// Inertial measurement models (models.md, paper eqs. 5 and 6), written once for
/// the EKF update and the smoother's residuals. Readings are in the body frame B
/// (rotated from the IMU frame on input).
///
/// - Gyro (3 rows, rad/s): \f$ h_g(x) = \omega_B + b_g \f$.
/// - Accel-drag (2 rows, m/s²): \f$ h_a(x) = [-k_1 v_x + b_{a,x},\ -k_1 v_y + b_{a,y}] \f$:
///   the accelerometer's body x/y readings measure body velocity through rotor drag.
/// Jacobians are with respect to the 18-dimensional right-perturbed error state.

#include <Eigen/Core>

#include "vif/core/state.h"

namespace vif {

/// \f$ h_g(x) = \omega_B + b_g \f$, optional \f$ \partial h_g / \partial \delta x \f$ (3x18).
template <typename T>
Vec3<T> GyroMeasurement(const VehicleState<T>& x, Eigen::Matrix<T, 3, 18>* d_h_d_x = nullptr) {
  if (d_h_d_x) {
    d_h_d_x->setZero();
    d_h_d_x->template block<3, 3>(0, Tangent::kW).setIdentity();
    d_h_d_x->template block<3, 3>(0, Tangent::kBg).setIdentity();
  }
  return x.w_B + x.b_g;
}

/// \f$ h_a(x) = -k_1 v_{xy} + b_{a,xy} \f$, optional \f$ \partial h_a / \partial \delta x \f$ (2x18).
template <typename T>
Eigen::Matrix<T, 2, 1> AccelDragMeasurement(const VehicleState<T>& x, double k1,
                                            Eigen::Matrix<T, 2, 18>* d_h_d_x = nullptr) {
  if (d_h_d_x) {
    d_h_d_x->setZero();
    (*d_h_d_x)(0, Tangent::kV) = T(-k1);
    (*d_h_d_x)(1, Tangent::kV + 1) = T(-k1);
    (*d_h_d_x)(0, Tangent::kBa) = T(1);
    (*d_h_d_x)(1, Tangent::kBa + 1) = T(1);
  }
  return Eigen::Matrix<T, 2, 1>(T(-k1) * x.v_B.x() + x.b_a.x(), T(-k1) * x.v_B.y() + x.b_a.y());
}

/// One IMU reading as a measurement of the drag model: the stacked gyro and accel-drag
/// rows \f$ z = [\omega_{B,meas};\ a_{B,xy,meas}] \f$ (rad/s, m/s²) with white noise
/// \f$ R = \mathrm{diag}(\sigma_g^2 I_3, \sigma_a^2 I_2) \f$.
struct ImuReadingPrediction {
  Eigen::Matrix<double, 5, 1> nu;    ///< innovation \f$ \nu = z - h(x) \f$
  Eigen::Matrix<double, 5, 18> H;    ///< \f$ \partial h / \partial \delta x \f$
  Eigen::Matrix<double, 18, 5> PHt;  ///< \f$ P H^\top \f$
  Eigen::Matrix<double, 5, 5> S;     ///< \f$ H P H^\top + R \f$
};

/// The reading's innovation and its covariance at the state x with covariance P (18x18,
/// tangent): what the EKF update and the smoother's χ² gate on IMU readings both use.
ImuReadingPrediction PredictImuReading(const VehicleState<double>& x, const Eigen::Matrix<double, 18, 18>& P,
                                       const Vec3<double>& w_B, const Eigen::Vector2d& a_xy_B, double k1,
                                       double gyro_sigma, double accel_xy_sigma);

}  // namespace vif
