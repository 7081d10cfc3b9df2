#pragma once
/// \file
/// The vehicle state: 19 numbers, 18 error-state dimensions, and its ⊞ / ⊟.
///
/// \f[ x = [\,p_{WB}\ (3),\ v_B\ (3),\ q_{WB}\ (4),\ \omega_B\ (3),\ b_g\ (3),\ b_a\ (3)\,] \f]
/// - `p_W_B`: position of the body origin in the world frame W (m).
/// - `v_B`: velocity of B relative to W, expressed in B (m/s).
/// - `q_W_B`: rotation from B to W (Hamilton; stored w, x, y, z in the 19-vector).
/// - `w_B`: angular velocity of B relative to W, expressed in B (rad/s).
/// - `b_g`, `b_a`: gyro (rad/s) and accelerometer (m/s²) biases in B.
///
/// B is the thrust-aligned body frame the drag model lives in (z along thrust);
/// IMU samples are rotated from the IMU frame I into B with `R_B_I` on input.
///
/// Tangent layout: \f$ \delta x = [\delta p, \delta v, \delta\theta, \delta\omega,
/// \delta b_g, \delta b_a] \f$ and
/// \f$ x \boxplus \delta x = (p+\delta p,\ v+\delta v,\ q\otimes\mathrm{Exp}(\delta\theta),
/// \ \omega+\delta\omega,\ b_g+\delta b_g,\ b_a+\delta b_a) \f$, with
/// \f$ y \boxminus x \f$ its inverse (\f$ \delta\theta = \mathrm{Log}(q_x^{-1} q_y) \f$).
/// The EKF and the smoother's `ceres::Manifold` both use exactly these.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vif/core/so3.h"

namespace vif {

/// Offsets of each block in the 18-dimensional tangent (error) space.
struct Tangent {
  static constexpr int kP = 0;
  static constexpr int kV = 3;
  static constexpr int kTheta = 6;
  static constexpr int kW = 9;
  static constexpr int kBg = 12;
  static constexpr int kBa = 15;
  static constexpr int kDim = 18;
};

/// Offsets of each block in the 19-number ambient parameter vector.
struct Ambient {
  static constexpr int kP = 0;
  static constexpr int kV = 3;
  static constexpr int kQ = 6;  ///< w, x, y, z
  static constexpr int kW = 10;
  static constexpr int kBg = 13;
  static constexpr int kBa = 16;
  static constexpr int kDim = 19;
};

template <typename T>
using TangentVector = Eigen::Matrix<T, Tangent::kDim, 1>;
template <typename T>
using AmbientVector = Eigen::Matrix<T, Ambient::kDim, 1>;
using TangentMatrix = Eigen::Matrix<double, Tangent::kDim, Tangent::kDim>;

template <typename T>
struct VehicleState {
  Vec3<T> p_W_B = Vec3<T>::Zero();
  Vec3<T> v_B = Vec3<T>::Zero();
  Eigen::Quaternion<T> q_W_B = Eigen::Quaternion<T>::Identity();
  Vec3<T> w_B = Vec3<T>::Zero();
  Vec3<T> b_g = Vec3<T>::Zero();
  Vec3<T> b_a = Vec3<T>::Zero();

  /// Reads the 19-number ambient layout (quaternion w, x, y, z).
  static VehicleState FromAmbient(const T* x) {
    VehicleState s;
    s.p_W_B = Eigen::Map<const Vec3<T>>(x + Ambient::kP);
    s.v_B = Eigen::Map<const Vec3<T>>(x + Ambient::kV);
    s.q_W_B = Eigen::Quaternion<T>(x[Ambient::kQ], x[Ambient::kQ + 1], x[Ambient::kQ + 2], x[Ambient::kQ + 3]);
    s.w_B = Eigen::Map<const Vec3<T>>(x + Ambient::kW);
    s.b_g = Eigen::Map<const Vec3<T>>(x + Ambient::kBg);
    s.b_a = Eigen::Map<const Vec3<T>>(x + Ambient::kBa);
    return s;
  }

  /// Writes the 19-number ambient layout.
  void ToAmbient(T* x) const {
    Eigen::Map<Vec3<T>>(x + Ambient::kP) = p_W_B;
    Eigen::Map<Vec3<T>>(x + Ambient::kV) = v_B;
    x[Ambient::kQ] = q_W_B.w();
    x[Ambient::kQ + 1] = q_W_B.x();
    x[Ambient::kQ + 2] = q_W_B.y();
    x[Ambient::kQ + 3] = q_W_B.z();
    Eigen::Map<Vec3<T>>(x + Ambient::kW) = w_B;
    Eigen::Map<Vec3<T>>(x + Ambient::kBg) = b_g;
    Eigen::Map<Vec3<T>>(x + Ambient::kBa) = b_a;
  }

  AmbientVector<T> ToAmbient() const {
    AmbientVector<T> x;
    ToAmbient(x.data());
    return x;
  }

  template <typename U>
  VehicleState<U> Cast() const {
    VehicleState<U> s;
    s.p_W_B = p_W_B.template cast<U>();
    s.v_B = v_B.template cast<U>();
    s.q_W_B = q_W_B.template cast<U>();
    s.w_B = w_B.template cast<U>();
    s.b_g = b_g.template cast<U>();
    s.b_a = b_a.template cast<U>();
    return s;
  }

  /// \f$ x \boxplus \delta \f$ (right perturbation on the rotation).
  template <typename Derived>
  VehicleState Plus(const Eigen::MatrixBase<Derived>& d) const {
    VehicleState s;
    s.p_W_B = p_W_B + d.template segment<3>(Tangent::kP);
    s.v_B = v_B + d.template segment<3>(Tangent::kV);
    s.q_W_B = (q_W_B * ExpQuat<T>(d.template segment<3>(Tangent::kTheta))).normalized();
    s.w_B = w_B + d.template segment<3>(Tangent::kW);
    s.b_g = b_g + d.template segment<3>(Tangent::kBg);
    s.b_a = b_a + d.template segment<3>(Tangent::kBa);
    return s;
  }

  /// \f$ y \boxminus x \f$ where `*this` is y.
  TangentVector<T> Minus(const VehicleState& x) const {
    TangentVector<T> d;
    d.template segment<3>(Tangent::kP) = p_W_B - x.p_W_B;
    d.template segment<3>(Tangent::kV) = v_B - x.v_B;
    d.template segment<3>(Tangent::kTheta) = LogQuat<T>(x.q_W_B.conjugate() * q_W_B);
    d.template segment<3>(Tangent::kW) = w_B - x.w_B;
    d.template segment<3>(Tangent::kBg) = b_g - x.b_g;
    d.template segment<3>(Tangent::kBa) = b_a - x.b_a;
    return d;
  }
};

using State = VehicleState<double>;

/// 4x4 matrix of left quaternion multiplication in (w, x, y, z) order: \f$ q\otimes r = L(q) r \f$.
inline Eigen::Matrix4d QuatLeftMatrix(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d L;
  L << q.w(), -q.x(), -q.y(), -q.z(),  //
      q.x(), q.w(), -q.z(), q.y(),     //
      q.y(), q.z(), q.w(), -q.x(),     //
      q.z(), -q.y(), q.x(), q.w();
  return L;
}

/// \f$ \partial (x \boxplus \delta) / \partial \delta \f$ at \f$ \delta = 0 \f$, 19 x 18.
Eigen::Matrix<double, Ambient::kDim, Tangent::kDim> PlusJacobian(const State& x);

/// \f$ \partial (y \boxminus x) / \partial y \f$ at \f$ y = x \f$, 18 x 19.
/// A tangent Jacobian \f$ J_t \f$ becomes an ambient one as \f$ J_t \cdot \f$ MinusJacobian(x),
/// so that Ceres' \f$ J_{amb}\,\f$PlusJacobian gives \f$ J_t \f$ back exactly.
Eigen::Matrix<double, Tangent::kDim, Ambient::kDim> MinusJacobian(const State& x);

/// \f$ d = y \boxminus x \f$ with its tangent Jacobians (18x18 each, either may be null):
/// - \f$ \partial d/\partial \delta y \f$ for \f$ y \boxplus \delta y \f$: identity, except
///   \f$ J_r^{-1}(e) \f$ on the rotation block, \f$ e = \mathrm{Log}(q_x^{-1} q_y) \f$, because
///   \f$ \mathrm{Log}(\mathrm{Exp}(e)\,\mathrm{Exp}(\delta)) \approx e + J_r^{-1}(e)\,\delta \f$;
/// - \f$ \partial d/\partial \delta x \f$ for \f$ x \boxplus \delta x \f$: minus identity, except
///   \f$ -J_l^{-1}(e) = -J_r^{-1}(-e) \f$ on the rotation block, because
///   \f$ \mathrm{Log}(\mathrm{Exp}(-\delta)\,\mathrm{Exp}(e)) \approx e - J_l^{-1}(e)\,\delta \f$.
/// Used by every residual of the form \f$ y \boxminus x \f$ (process, priors).
inline TangentVector<double> MinusWithJacobians(const State& y, const State& x, TangentMatrix* d_d_dy,
                                                TangentMatrix* d_d_dx) {
  const TangentVector<double> d = y.Minus(x);
  const Eigen::Vector3d e = d.segment<3>(Tangent::kTheta);
  if (d_d_dy) {
    d_d_dy->setIdentity();
    d_d_dy->block<3, 3>(Tangent::kTheta, Tangent::kTheta) = RightJacobianInverse<double>(e);
  }
  if (d_d_dx) {
    *d_d_dx = -TangentMatrix::Identity();
    d_d_dx->block<3, 3>(Tangent::kTheta, Tangent::kTheta) = -RightJacobianInverse<double>(Eigen::Vector3d(-e));
  }
  return d;
}

/// Pose of the IMU frame I in the world: \f$ q_{WI} = q_{WB} q_{BI} \f$, \f$ p_{WI} = p_{WB} \f$
/// (the IMU is at the body origin; the frames differ by rotation only).
struct PoseWI {
  Eigen::Vector3d p_W_I;
  Eigen::Quaterniond q_W_I;
};
PoseWI ImuPose(const State& x, const Eigen::Quaterniond& q_B_I);

}  // namespace vif
