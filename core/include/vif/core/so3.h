#pragma once
/// \file
/// SO(3) helpers used by every model: hat, Exp, Log and the right Jacobians.
///
/// Convention (stated once for the whole project): quaternions are Hamilton,
/// unit, and `q_A_B` rotates vectors from frame B into frame A,
/// \f$ x_A = R(q_{AB})\, x_B \f$. Rotation perturbations are on the right
/// (body side): \f$ R = \hat R\,\mathrm{Exp}(\delta\theta) \f$.
/// All functions are templated on the scalar so that Ceres Jets work.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace vif {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;

/// Skew-symmetric matrix: \f$ [a]_\times b = a \times b \f$.
template <typename T>
Mat3<T> Hat(const Vec3<T>& a) {
  Mat3<T> m;
  m << T(0), -a.z(), a.y(), a.z(), T(0), -a.x(), -a.y(), a.x(), T(0);
  return m;
}

/// Angle below which the series expansions are used (radians).
inline constexpr double kSmallAngle = 1e-6;

/// \f$ \mathrm{Exp}(\phi) \f$ as a unit quaternion; exact, with a second-order
/// series below kSmallAngle.
template <typename T>
Eigen::Quaternion<T> ExpQuat(const Vec3<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  if (theta2 < T(kSmallAngle * kSmallAngle)) {
    const Vec3<T> h = T(0.5) * phi;
    Eigen::Quaternion<T> q(T(1) - T(0.125) * theta2, h.x(), h.y(), h.z());
    return q.normalized();
  }
  const T theta = sqrt(theta2);
  const T s = sin(T(0.5) * theta) / theta;
  return Eigen::Quaternion<T>(cos(T(0.5) * theta), s * phi.x(), s * phi.y(), s * phi.z());
}

/// \f$ \mathrm{Exp}(\phi) \f$ as a rotation matrix.
template <typename T>
Mat3<T> ExpMat(const Vec3<T>& phi) {
  return ExpQuat<T>(phi).toRotationMatrix();
}

/// \f$ \mathrm{Log}(q) \in \mathbb{R}^3 \f$, the rotation vector, angle in [0, π].
template <typename T>
Vec3<T> LogQuat(const Eigen::Quaternion<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  // Use the hemisphere with w >= 0 so the angle is in [0, pi].
  const Eigen::Quaternion<T> q = (q_in.w() < T(0)) ? Eigen::Quaternion<T>(-q_in.coeffs()) : q_in;
  const Vec3<T> v = q.vec();
  const T s2 = v.squaredNorm();
  if (s2 < T(kSmallAngle * kSmallAngle)) {
    // theta/sin(theta/2) ~ 2/w * (1 + s2/(3 w^2))
    const T w = q.w();
    return (T(2) / w) * (T(1) - s2 / (T(3) * w * w)) * v;
  }
  const T s = sqrt(s2);
  const T theta = T(2) * atan2(s, q.w());
  return (theta / s) * v;
}

/// Right Jacobian of SO(3): \f$ \mathrm{Exp}(\phi+\delta) \approx
/// \mathrm{Exp}(\phi)\,\mathrm{Exp}(J_r(\phi)\,\delta) \f$.
template <typename T>
Mat3<T> RightJacobian(const Vec3<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  const Mat3<T> W = Hat<T>(phi);
  if (theta2 < T(kSmallAngle * kSmallAngle)) {
    return Mat3<T>::Identity() - T(0.5) * W + (T(1) / T(6)) * W * W;
  }
  const T theta = sqrt(theta2);
  return Mat3<T>::Identity() - ((T(1) - cos(theta)) / theta2) * W + ((theta - sin(theta)) / (theta2 * theta)) * W * W;
}

/// Inverse of the right Jacobian: \f$ \mathrm{Log}(\mathrm{Exp}(\phi)\mathrm{Exp}(\delta))
/// \approx \phi + J_r^{-1}(\phi)\,\delta \f$.
template <typename T>
Mat3<T> RightJacobianInverse(const Vec3<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta2 = phi.squaredNorm();
  const Mat3<T> W = Hat<T>(phi);
  if (theta2 < T(kSmallAngle * kSmallAngle)) {
    return Mat3<T>::Identity() + T(0.5) * W + (T(1) / T(12)) * W * W;
  }
  const T theta = sqrt(theta2);
  const T c = T(1) / theta2 - (T(1) + cos(theta)) / (T(2) * theta * sin(theta));
  return Mat3<T>::Identity() + T(0.5) * W + c * W * W;
}

}  // namespace vif
