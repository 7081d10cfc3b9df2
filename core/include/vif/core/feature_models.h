#pragma once
/// \file
/// Feature models (models.md, paper eqs. 2-4, 7-9; Civera et al. inverse depth),
/// written once for the EKF and the smoother's reprojection residuals.
///
/// Camera pose from the body pose and extrinsics \f$ (R_{BC}, p_{BC}) \f$:
/// \f$ p_{WC} = p_{WB} + R_{WB}\, p_{BC} \f$, \f$ R_{WC} = R_{WB} R_{BC} \f$.
/// - Euclidean feature \f$ X_W \f$ (m): \f$ h_C = R_{WC}^\top (X_W - p_{WC}) \f$.
/// - Inverse-depth feature \f$ y = [x_0, y_0, z_0, \theta, \phi, \rho] \f$: the camera
///   centre at first sight (W, m), azimuth and elevation (rad), inverse depth (1/m);
///   \f$ m(\theta,\phi) = [\cos\phi \sin\theta,\ -\sin\phi,\ \cos\phi\cos\theta] \f$ and
///   \f$ h_C = R_{WC}^\top (\rho\,(x_0 - p_{WC}) + m) \f$, the Euclidean form times ρ:
///   the same pixel, finite as ρ → 0.
/// The pixel is then Project(camera, h_C) from camera.h. Jacobians are with respect
/// to the right-perturbed vehicle error state (18) and the feature parameters.

#include <Eigen/Core>
#include <cmath>
#include <optional>

#include "vif/core/camera.h"
#include "vif/core/state.h"

namespace vif {

/// Camera-to-body extrinsics (rotation C -> B and the optical centre in B, m).
struct CameraExtrinsics {
  Eigen::Matrix3d R_B_C = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_B_C = Eigen::Vector3d::Zero();
};

template <typename T>
using Vec6 = Eigen::Matrix<T, 6, 1>;

/// Unit ray \f$ m(\theta, \phi) \f$ of an inverse-depth feature, optional
/// \f$ \partial m / \partial [\theta, \phi] \f$ (3x2).
template <typename T>
Vec3<T> InverseDepthRay(const T& theta, const T& phi, Eigen::Matrix<T, 3, 2>* d_m_d_angles = nullptr) {
  using std::cos;
  using std::sin;
  const T ct = cos(theta), st = sin(theta), cp = cos(phi), sp = sin(phi);
  if (d_m_d_angles) {
    *d_m_d_angles << cp * ct, -sp * st, T(0), -cp, -cp * st, -sp * ct;
  }
  return Vec3<T>(cp * st, -sp, cp * ct);
}

/// Euclidean feature in the camera frame, \f$ h_C = R_{BC}^\top R_{WB}^\top (X_W - p_{WB}) -
/// R_{BC}^\top p_{BC} \f$ (m), with \f$ \partial h_C/\partial \delta x \f$ (3x18) and
/// \f$ \partial h_C / \partial X_W \f$ (3x3).
template <typename T>
Vec3<T> EuclideanPointInCamera(const VehicleState<T>& x, const CameraExtrinsics& ext, const Vec3<T>& X_W,
                               Eigen::Matrix<T, 3, 18>* d_hC_d_x = nullptr,
                               Eigen::Matrix<T, 3, 3>* d_hC_d_X = nullptr) {
  const Mat3<T> R_W_B = x.q_W_B.toRotationMatrix();
  const Mat3<T> R_C_B = ext.R_B_C.transpose().cast<T>();
  const Vec3<T> X_B = R_W_B.transpose() * (X_W - x.p_W_B);
  if (d_hC_d_x) {
    d_hC_d_x->setZero();
    d_hC_d_x->template block<3, 3>(0, Tangent::kP) = -R_C_B * R_W_B.transpose();
    d_hC_d_x->template block<3, 3>(0, Tangent::kTheta) = R_C_B * Hat<T>(X_B);
  }
  if (d_hC_d_X) *d_hC_d_X = R_C_B * R_W_B.transpose();
  return R_C_B * (X_B - ext.p_B_C.cast<T>());
}

/// Inverse-depth feature in the camera frame (scaled by ρ),
/// \f$ h_C = R_{BC}^\top (R_{WB}^\top(\rho (x_0 - p_{WB}) + m) - \rho\, p_{BC}) \f$,
/// with \f$ \partial h_C/\partial \delta x \f$ (3x18) and \f$ \partial h_C/\partial y \f$ (3x6).
template <typename T>
Vec3<T> InverseDepthPointInCamera(const VehicleState<T>& x, const CameraExtrinsics& ext, const Vec6<T>& y,
                                  Eigen::Matrix<T, 3, 18>* d_hC_d_x = nullptr,
                                  Eigen::Matrix<T, 3, 6>* d_hC_d_y = nullptr) {
  const Mat3<T> R_W_B = x.q_W_B.toRotationMatrix();
  const Mat3<T> R_C_B = ext.R_B_C.transpose().cast<T>();
  const Vec3<T> p_BC = ext.p_B_C.cast<T>();
  const Vec3<T> x0 = y.template head<3>();
  const T rho = y[5];
  Eigen::Matrix<T, 3, 2> d_m_d_angles;
  const Vec3<T> m = InverseDepthRay<T>(y[3], y[4], d_hC_d_y ? &d_m_d_angles : nullptr);
  const Vec3<T> s_B = R_W_B.transpose() * (rho * (x0 - x.p_W_B) + m);
  if (d_hC_d_x) {
    d_hC_d_x->setZero();
    d_hC_d_x->template block<3, 3>(0, Tangent::kP) = -rho * R_C_B * R_W_B.transpose();
    d_hC_d_x->template block<3, 3>(0, Tangent::kTheta) = R_C_B * Hat<T>(s_B);
  }
  if (d_hC_d_y) {
    const Mat3<T> R_C_W = R_C_B * R_W_B.transpose();
    d_hC_d_y->template block<3, 3>(0, 0) = rho * R_C_W;
    d_hC_d_y->template block<3, 2>(0, 3) = R_C_W * d_m_d_angles;
    d_hC_d_y->template block<3, 1>(0, 5) = R_C_W * (x0 - x.p_W_B) - R_C_B * p_BC;
  }
  return R_C_B * (s_B - rho * p_BC);
}

/// Pixel of a camera-frame point with the chain rule applied to the point's Jacobians:
/// returns false when the point is behind the camera. `d_hC_d_*` are inputs; `d_uv_d_*` outputs.
template <typename T, int N>
bool ProjectWithJacobians(const CameraIntrinsics& cam, const Vec3<T>& h_C, const Eigen::Matrix<T, 3, 18>* d_hC_d_x,
                          const Eigen::Matrix<T, 3, N>* d_hC_d_f, Eigen::Matrix<T, 2, 1>* uv,
                          Eigen::Matrix<T, 2, 18>* d_uv_d_x, Eigen::Matrix<T, 2, N>* d_uv_d_f) {
  Eigen::Matrix<T, 2, 3> d_uv_d_hC;
  const bool want = d_uv_d_x || d_uv_d_f;
  if (!Project<T>(cam, h_C, uv, want ? &d_uv_d_hC : nullptr)) return false;
  if (d_uv_d_x) *d_uv_d_x = d_uv_d_hC * *d_hC_d_x;
  if (d_uv_d_f) *d_uv_d_f = d_uv_d_hC * *d_hC_d_f;
  return true;
}

/// Undelayed initialisation of an inverse-depth feature from its first pixel:
/// \f$ x_0 = p_{WC} \f$, ray \f$ d_W = R_{WC} [n_x, n_y, 1] \f$ from the undistorted pixel,
/// \f$ \theta = \mathrm{atan2}(d_x, d_z) \f$, \f$ \phi = \mathrm{atan2}(-d_y, \sqrt{d_x^2 + d_z^2}) \f$,
/// \f$ \rho = \rho_0 \f$. Jacobians with respect to the vehicle error state (6x18), the pixel
/// (6x2) and \f$ \rho_0 \f$ (6x1) give the covariance of the new feature.
struct InverseDepthInit {
  Eigen::Matrix<double, 6, 1> y;
  Eigen::Matrix<double, 6, 18> d_y_d_x;
  Eigen::Matrix<double, 6, 2> d_y_d_uv;
  Eigen::Matrix<double, 6, 1> d_y_d_rho;
};
/// Returns nullopt when the pixel cannot be undistorted.
std::optional<InverseDepthInit> InitInverseDepth(const State& x, const CameraExtrinsics& ext,
                                                 const CameraIntrinsics& cam, const Eigen::Vector2d& uv, double rho0);

/// \f$ \sigma_\rho \f$ such that \f$ [d_{min}, \infty) \f$ lies within \f$ \rho_0 \pm 2\sigma_\rho \f$,
/// i.e. \f$ \sigma_\rho = \max(1/d_{min} - \rho_0,\ \rho_0) / 2 \f$ (1/m).
double InverseDepthSigma(double rho0, double min_depth_m);

/// Civera-Davison-Montiel linearity index of an inverse-depth feature seen from the
/// camera centre \f$ p_{WC} \f$: \f$ L = 4\sigma_\rho |\cos\alpha| / (\rho^2 d_1) \f$ with
/// \f$ d_1 = |X_W - p_{WC}| \f$ and α the angle between the ray m and \f$ X_W - p_{WC} \f$.
/// Small L (< 0.1) means the Euclidean form is linear enough to switch to.
double LinearityIndex(const Eigen::Matrix<double, 6, 1>& y, double sigma_rho, const Eigen::Vector3d& p_W_C);

/// Euclidean point of an inverse-depth feature, \f$ X_W = x_0 + m(\theta, \phi)/\rho \f$,
/// with \f$ \partial X_W / \partial y \f$ (3x6) for converting its covariance.
Eigen::Vector3d InverseDepthToEuclidean(const Eigen::Matrix<double, 6, 1>& y,
                                        Eigen::Matrix<double, 3, 6>* d_X_d_y = nullptr);

/// The inverse-depth parameters of a Euclidean point \f$ X_W \f$ anchored at \f$ x_0 \f$,
/// the inverse of InverseDepthToEuclidean for that anchor: with \f$ d = X_W - x_0 \f$,
/// \f$ \theta = \mathrm{atan2}(d_x, d_z) \f$, \f$ \phi = \mathrm{atan2}(-d_y, \sqrt{d_x^2 + d_z^2}) \f$,
/// \f$ \rho = 1/|d| \f$ (the conventions of InitInverseDepth). Jacobians
/// \f$ \partial y/\partial X_W \f$ and \f$ \partial y/\partial x_0 \f$ (6x3 each): together the
/// change of variables \f$ y \leftrightarrow (x_0, X_W) \f$ that re-expresses what is known of
/// y in the Euclidean point and a free anchor. Requires \f$ d_x^2 + d_z^2 > 0 \f$.
///
/// The ray \f$ m(\theta, \phi) \f$ is the same for \f$ (\theta + \pi, \pi - \phi) \f$, and an
/// estimator does not keep φ in \f$ [-\pi/2, \pi/2] \f$. With `branch_of` given, the angles
/// and their rows are those of the branch holding `branch_of`'s angles: when
/// \f$ \cos\phi_{ref} < 0 \f$, \f$ \theta + \pi \f$ and \f$ \pi - \phi \f$ with the φ row
/// negated, each angle within π of the reference. A change of variables for a state
/// on that branch needs them.
Eigen::Matrix<double, 6, 1> EuclideanToInverseDepth(const Eigen::Vector3d& X_W, const Eigen::Vector3d& x0_W,
                                                    Eigen::Matrix<double, 6, 3>* d_y_d_X = nullptr,
                                                    Eigen::Matrix<double, 6, 3>* d_y_d_x0 = nullptr,
                                                    const Eigen::Matrix<double, 6, 1>* branch_of = nullptr);

/// A covariance after one of its inverse-depth features becomes Euclidean: the feature's
/// 6 rows and columns at `offset` become the 3 of \f$ X_W \f$, \f$ P_{X\cdot} = J P_{y\cdot} \f$
/// and \f$ P_{XX} = J P_{yy} J^\top \f$ with \f$ J = \partial X_W/\partial y \f$ (the linear map of
/// the Gaussian), everything else unchanged. Returns the (n-3) x (n-3) matrix.
Eigen::MatrixXd ConvertFeatureCovariance(const Eigen::MatrixXd& P, int offset,
                                         const Eigen::Matrix<double, 3, 6>& d_X_d_y);

/// The pixel of a feature seen from x, the measurement both estimators predict: an
/// inverse-depth feature y (dim 6) or a Euclidean point \f$ X_W \f$ (dim 3, the first three
/// entries of y), \f$ uv = \pi(h_C(x, y)) \f$, with \f$ \partial uv/\partial\delta x \f$ (2x18)
/// and \f$ \partial uv/\partial y \f$ (2x6; a point's columns 3-5 are zero). False when the
/// point is behind the camera or the pixel is not finite. Each estimator forms
/// \f$ S = H P H^\top + \sigma_{px}^2 I \f$ over its own covariance.
bool PredictFeaturePixel(const State& x, const CameraExtrinsics& ext, const CameraIntrinsics& cam,
                         const Eigen::Matrix<double, 6, 1>& y, int dim, Eigen::Vector2d* uv,
                         Eigen::Matrix<double, 2, 18>* d_uv_d_x, Eigen::Matrix<double, 2, 6>* d_uv_d_y);

/// Camera centre \f$ p_{WC} = p_{WB} + R_{WB}\, p_{BC} \f$ and rotation \f$ R_{WC} = R_{WB} R_{BC} \f$.
Eigen::Vector3d CameraCentre(const State& x, const CameraExtrinsics& ext);

}  // namespace vif
