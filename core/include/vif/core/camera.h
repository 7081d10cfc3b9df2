#pragma once
/// \file
/// The camera model: pinhole projection with radial-tangential or equidistant
/// lens distortion. Written once; the simulator, the estimators and the front
/// end all project and undistort through it.
///
/// A point \f$ h_C = [h_x, h_y, h_z] \f$ in the camera frame C (optical axis z, m)
/// maps to normalised coordinates \f$ n = [h_x/h_z,\ h_y/h_z] \f$, then to distorted
/// coordinates \f$ d = D(n) \f$, then to the pixel
/// \f$ [u, v] = [f_x d_x + c_x,\ f_y d_y + c_y] \f$ (px).
/// - radtan (k1, k2, p1, p2): \f$ d = n(1 + k_1 r^2 + k_2 r^4) +
///   [2p_1 n_x n_y + p_2(r^2 + 2n_x^2),\ p_1(r^2 + 2n_y^2) + 2p_2 n_x n_y] \f$;
/// - equidistant (k1..k4): \f$ \theta = \mathrm{atan}(r),\ \theta_d = \theta(1 + k_1\theta^2 +
///   k_2\theta^4 + k_3\theta^6 + k_4\theta^8),\ d = (\theta_d / r)\, n \f$.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>

#include "vif/core/so3.h"

namespace vif {

enum class Distortion { kNone, kRadTan, kEquidistant };

/// Intrinsics of one camera. Pixel units; distortion coefficients per model.
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Distortion distortion = Distortion::kNone;
  std::array<double, 4> k{{0, 0, 0, 0}};  ///< radtan: k1 k2 p1 p2; equidistant: k1 k2 k3 k4

  bool InImage(double u, double v, double border = 0.0) const {
    return u >= border && v >= border && u <= width - 1 - border && v <= height - 1 - border;
  }
};

/// Lens distortion of normalised coordinates, with optional 2x2 Jacobian \f$ \partial d/\partial n \f$.
template <typename T>
Eigen::Matrix<T, 2, 1> Distort(const CameraIntrinsics& cam, const Eigen::Matrix<T, 2, 1>& n,
                               Eigen::Matrix<T, 2, 2>* d_d_d_n = nullptr) {
  using std::atan;
  using std::sqrt;
  const T x = n.x(), y = n.y();
  switch (cam.distortion) {
    case Distortion::kNone:
      if (d_d_d_n) d_d_d_n->setIdentity();
      return n;
    case Distortion::kRadTan: {
      const T k1(cam.k[0]), k2(cam.k[1]), p1(cam.k[2]), p2(cam.k[3]);
      const T r2 = x * x + y * y;
      const T radial = T(1) + k1 * r2 + k2 * r2 * r2;
      Eigen::Matrix<T, 2, 1> d;
      d.x() = x * radial + T(2) * p1 * x * y + p2 * (r2 + T(2) * x * x);
      d.y() = y * radial + p1 * (r2 + T(2) * y * y) + T(2) * p2 * x * y;
      if (d_d_d_n) {
        const T d_radial_d_r2 = k1 + T(2) * k2 * r2;
        (*d_d_d_n)(0, 0) = radial + T(2) * x * x * d_radial_d_r2 + T(2) * p1 * y + T(6) * p2 * x;
        (*d_d_d_n)(0, 1) = T(2) * x * y * d_radial_d_r2 + T(2) * p1 * x + T(2) * p2 * y;
        (*d_d_d_n)(1, 0) = T(2) * x * y * d_radial_d_r2 + T(2) * p1 * x + T(2) * p2 * y;
        (*d_d_d_n)(1, 1) = radial + T(2) * y * y * d_radial_d_r2 + T(6) * p1 * y + T(2) * p2 * x;
      }
      return d;
    }
    case Distortion::kEquidistant: {
      const T k1(cam.k[0]), k2(cam.k[1]), k3(cam.k[2]), k4(cam.k[3]);
      const T r2 = x * x + y * y;
      if (r2 < T(1e-16)) {
        if (d_d_d_n) d_d_d_n->setIdentity();
        return n;
      }
      const T r = sqrt(r2);
      const T th = atan(r);
      const T th2 = th * th;
      const T poly = T(1) + th2 * (k1 + th2 * (k2 + th2 * (k3 + th2 * k4)));
      const T thd = th * poly;
      const T s = thd / r;
      if (d_d_d_n) {
        // d thd / d th, d th / d r, d s / d r.
        const T d_thd_d_th = T(1) + th2 * (T(3) * k1 + th2 * (T(5) * k2 + th2 * (T(7) * k3 + th2 * T(9) * k4)));
        const T d_th_d_r = T(1) / (T(1) + r2);
        const T d_s_d_r = (d_thd_d_th * d_th_d_r * r - thd) / r2;
        Eigen::Matrix<T, 1, 2> d_r_d_n(x / r, y / r);
        *d_d_d_n = s * Eigen::Matrix<T, 2, 2>::Identity() + n * (d_s_d_r * d_r_d_n);
      }
      return s * n;
    }
  }
  return n;
}

/// Projects \f$ h_C \f$ (camera frame, any positive scale) to a distorted pixel.
/// Returns false, leaving outputs untouched, when the point is not in front of the
/// camera (\f$ h_z \le 10^{-9}\,|h| \f$). Optional Jacobian \f$ \partial [u,v]/\partial h_C \f$ (2x3).
template <typename T>
bool Project(const CameraIntrinsics& cam, const Vec3<T>& h_C, Eigen::Matrix<T, 2, 1>* uv,
             Eigen::Matrix<T, 2, 3>* d_uv_d_hC = nullptr) {
  if (!(h_C.z() > T(1e-9) * h_C.norm())) return false;
  const T iz = T(1) / h_C.z();
  const Eigen::Matrix<T, 2, 1> n(h_C.x() * iz, h_C.y() * iz);
  Eigen::Matrix<T, 2, 2> d_d_d_n;
  const Eigen::Matrix<T, 2, 1> d = Distort<T>(cam, n, d_uv_d_hC ? &d_d_d_n : nullptr);
  *uv << T(cam.fx) * d.x() + T(cam.cx), T(cam.fy) * d.y() + T(cam.cy);
  if (d_uv_d_hC) {
    Eigen::Matrix<T, 2, 3> d_n_d_h;
    d_n_d_h << iz, T(0), -h_C.x() * iz * iz, T(0), iz, -h_C.y() * iz * iz;
    Eigen::Matrix<T, 2, 2> F = Eigen::Matrix<T, 2, 2>::Zero();
    F(0, 0) = T(cam.fx);
    F(1, 1) = T(cam.fy);
    *d_uv_d_hC = F * d_d_d_n * d_n_d_h;
  }
  return true;
}

/// Undistorts a pixel to normalised coordinates \f$ n \f$ (so the bearing is
/// \f$ [n_x, n_y, 1] \f$) by Gauss-Newton on Distort. Returns false when it does not
/// converge to 1e-13 in 20 iterations. Optional Jacobian \f$ \partial n / \partial [u,v] \f$.
bool Undistort(const CameraIntrinsics& cam, const Eigen::Vector2d& uv, Eigen::Vector2d* n,
               Eigen::Matrix2d* d_n_d_uv = nullptr);

std::string ToString(Distortion d);

}  // namespace vif
