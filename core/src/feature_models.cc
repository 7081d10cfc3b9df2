#include "vif/core/feature_models.h"

#include <algorithm>
#include <cmath>

namespace vif {

bool PredictFeaturePixel(const State& x, const CameraExtrinsics& ext, const CameraIntrinsics& cam,
                         const Eigen::Matrix<double, 6, 1>& y, int dim, Eigen::Vector2d* uv,
                         Eigen::Matrix<double, 2, 18>* d_uv_d_x, Eigen::Matrix<double, 2, 6>* d_uv_d_y) {
  Eigen::Matrix<double, 3, 18> d_h_d_x;
  d_uv_d_y->setZero();
  if (dim == 6) {
    Eigen::Matrix<double, 3, 6> d_h_d_y;
    const Eigen::Vector3d h_C = InverseDepthPointInCamera<double>(x, ext, y, &d_h_d_x, &d_h_d_y);
    if (!ProjectWithJacobians<double, 6>(cam, h_C, &d_h_d_x, &d_h_d_y, uv, d_uv_d_x, d_uv_d_y)) return false;
  } else {
    Eigen::Matrix3d d_h_d_X;
    const Eigen::Vector3d h_C =
        EuclideanPointInCamera<double>(x, ext, Eigen::Vector3d(y.head<3>()), &d_h_d_x, &d_h_d_X);
    Eigen::Matrix<double, 2, 3> d_uv_d_X;
    if (!ProjectWithJacobians<double, 3>(cam, h_C, &d_h_d_x, &d_h_d_X, uv, d_uv_d_x, &d_uv_d_X)) return false;
    d_uv_d_y->leftCols<3>() = d_uv_d_X;
  }
  return uv->allFinite();
}

Eigen::Vector3d CameraCentre(const State& x, const CameraExtrinsics& ext) { return x.p_W_B + x.q_W_B * ext.p_B_C; }

std::optional<InverseDepthInit> InitInverseDepth(const State& x, const CameraExtrinsics& ext,
                                                 const CameraIntrinsics& cam, const Eigen::Vector2d& uv, double rho0) {
  Eigen::Vector2d n;
  Eigen::Matrix2d d_n_d_uv;
  if (!Undistort(cam, uv, &n, &d_n_d_uv)) return std::nullopt;
  const Eigen::Matrix3d R_W_B = x.q_W_B.toRotationMatrix();
  const Eigen::Vector3d b_C(n.x(), n.y(), 1.0);
  const Eigen::Vector3d b_B = ext.R_B_C * b_C;
  const Eigen::Vector3d d = R_W_B * b_B;  // ray in W

  InverseDepthInit out;
  out.y.head<3>() = CameraCentre(x, ext);
  const double rxz2 = d.x() * d.x() + d.z() * d.z();
  const double rxz = std::sqrt(rxz2);
  const double n2 = d.squaredNorm();
  out.y[3] = std::atan2(d.x(), d.z());
  out.y[4] = std::atan2(-d.y(), rxz);
  out.y[5] = rho0;

  Eigen::Matrix<double, 2, 3> d_angles_d_ray;
  d_angles_d_ray << d.z() / rxz2, 0.0, -d.x() / rxz2,  //
      d.y() * d.x() / (rxz * n2), -rxz / n2, d.y() * d.z() / (rxz * n2);

  out.d_y_d_x.setZero();
  out.d_y_d_x.block<3, 3>(0, Tangent::kP).setIdentity();
  out.d_y_d_x.block<3, 3>(0, Tangent::kTheta) = -R_W_B * Hat<double>(ext.p_B_C);
  out.d_y_d_x.block<2, 3>(3, Tangent::kTheta) = d_angles_d_ray * (-R_W_B * Hat<double>(b_B));

  Eigen::Matrix<double, 3, 2> d_bC_d_uv = Eigen::Matrix<double, 3, 2>::Zero();
  d_bC_d_uv.topRows<2>() = d_n_d_uv;
  out.d_y_d_uv.setZero();
  out.d_y_d_uv.block<2, 2>(3, 0) = d_angles_d_ray * R_W_B * ext.R_B_C * d_bC_d_uv;

  out.d_y_d_rho.setZero();
  out.d_y_d_rho[5] = 1.0;
  return out;
}

double InverseDepthSigma(double rho0, double min_depth_m) { return 0.5 * std::max(1.0 / min_depth_m - rho0, rho0); }

double LinearityIndex(const Eigen::Matrix<double, 6, 1>& y, double sigma_rho, const Eigen::Vector3d& p_W_C) {
  const double rho = y[5];
  const Eigen::Vector3d m = InverseDepthRay<double>(y[3], y[4]);
  const Eigen::Vector3d X = y.head<3>() + m / rho;
  const Eigen::Vector3d h = X - p_W_C;
  const double d1 = h.norm();
  const double cos_alpha = m.dot(h) / d1;
  return 4.0 * sigma_rho * std::abs(cos_alpha) / (rho * rho * d1);
}

Eigen::Vector3d InverseDepthToEuclidean(const Eigen::Matrix<double, 6, 1>& y, Eigen::Matrix<double, 3, 6>* d_X_d_y) {
  Eigen::Matrix<double, 3, 2> d_m;
  const Eigen::Vector3d m = InverseDepthRay<double>(y[3], y[4], &d_m);
  const double rho = y[5];
  if (d_X_d_y) {
    d_X_d_y->block<3, 3>(0, 0).setIdentity();
    d_X_d_y->block<3, 2>(0, 3) = d_m / rho;
    d_X_d_y->col(5) = -m / (rho * rho);
  }
  return y.head<3>() + m / rho;
}

Eigen::Matrix<double, 6, 1> EuclideanToInverseDepth(const Eigen::Vector3d& X_W, const Eigen::Vector3d& x0_W,
                                                    Eigen::Matrix<double, 6, 3>* d_y_d_X,
                                                    Eigen::Matrix<double, 6, 3>* d_y_d_x0,
                                                    const Eigen::Matrix<double, 6, 1>* branch_of) {
  const Eigen::Vector3d d = X_W - x0_W;
  const double h2 = d.x() * d.x() + d.z() * d.z();
  const double h = std::sqrt(h2);
  const double n2 = d.squaredNorm();
  const double n = std::sqrt(n2);
  Eigen::Matrix<double, 6, 1> y;
  y << x0_W, std::atan2(d.x(), d.z()), std::atan2(-d.y(), h), 1.0 / n;
  // Rows θ, φ, ρ with respect to d; the anchor rows are the identity.
  Eigen::Matrix3d d_angles_rho_d_d;
  d_angles_rho_d_d.row(0) << d.z() / h2, 0.0, -d.x() / h2;
  d_angles_rho_d_d.row(1) << d.y() * d.x() / (h * n2), -h / n2, d.y() * d.z() / (h * n2);
  d_angles_rho_d_d.row(2) = -d.transpose() / (n2 * n);
  if (branch_of) {
    if (std::cos((*branch_of)[4]) < 0.0) {
      y[3] += M_PI;
      y[4] = M_PI - y[4];
      d_angles_rho_d_d.row(1) *= -1.0;
    }
    for (int k : {3, 4}) y[k] = (*branch_of)[k] + std::remainder(y[k] - (*branch_of)[k], 2.0 * M_PI);
  }
  if (d_y_d_X) {
    d_y_d_X->topRows<3>().setZero();
    d_y_d_X->bottomRows<3>() = d_angles_rho_d_d;
  }
  if (d_y_d_x0) {
    d_y_d_x0->topRows<3>().setIdentity();
    d_y_d_x0->bottomRows<3>() = -d_angles_rho_d_d;
  }
  return y;
}

Eigen::MatrixXd ConvertFeatureCovariance(const Eigen::MatrixXd& P, int offset,
                                         const Eigen::Matrix<double, 3, 6>& d_X_d_y) {
  const int n = static_cast<int>(P.rows());
  const int o = offset;
  const int after = n - o - 6;
  // Only the feature's rows change: X's cross covariance J·P[o:o+6, :] and its own J P_yy Jᵀ.
  const Eigen::MatrixXd rows = d_X_d_y * P.middleRows(o, 6);  // 3 x n
  Eigen::MatrixXd out(n - 3, n - 3);
  out.topLeftCorner(o, o) = P.topLeftCorner(o, o);
  out.topRightCorner(o, after) = P.topRightCorner(o, after);
  out.bottomLeftCorner(after, o) = P.bottomLeftCorner(after, o);
  out.bottomRightCorner(after, after) = P.bottomRightCorner(after, after);
  out.block(o, 0, 3, o) = rows.leftCols(o);
  out.block(o, o + 3, 3, after) = rows.rightCols(after);
  out.block(0, o, o, 3) = rows.leftCols(o).transpose();
  out.block(o + 3, o, after, 3) = rows.rightCols(after).transpose();
  const Eigen::Matrix3d P_XX = rows.middleCols(o, 6) * d_X_d_y.transpose();
  out.block<3, 3>(o, o) = 0.5 * (P_XX + P_XX.transpose());
  return out;
}

}  // namespace vif
