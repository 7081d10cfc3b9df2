#include "vif/factors/inertial_interval_factor.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <string>

#include "vif/core/error.h"
#include "vif/core/imu_models.h"

namespace vif {
namespace {

constexpr int kReadingRows = 5;  // gyro (3) + accel x/y (2)

/// \f$ \partial [h_g; h_a] / \partial\delta x \f$ (5x18) and \f$ [h_g; h_a] \f$ at x.
Eigen::Matrix<double, kReadingRows, 1> ReadingModel(const State& x, double k1,
                                                    Eigen::Matrix<double, kReadingRows, Tangent::kDim>* H) {
  Eigen::Matrix<double, 3, Tangent::kDim> H_g;
  Eigen::Matrix<double, 2, Tangent::kDim> H_a;
  Eigen::Matrix<double, kReadingRows, 1> h;
  h.head<3>() = GyroMeasurement<double>(x, H ? &H_g : nullptr);
  h.tail<2>() = AccelDragMeasurement<double>(x, k1, H ? &H_a : nullptr);
  if (H) *H << H_g, H_a;
  return h;
}

}  // namespace

InertialIntervalFactor::InertialIntervalFactor(const ProcessModelParams& params, std::vector<ImuStep> steps,
                                               std::vector<IntervalReading> readings,
                                               const IntervalReadingNoise& noise, const State& x_lin)
    : params_(params), steps_(std::move(steps)), readings_(std::move(readings)), x_lin_(x_lin) {
  constexpr int n = Tangent::kDim;
  const int k = static_cast<int>(steps_.size());
  if (k == 0) throw EstimatorError("InertialIntervalFactor: no IMU steps between the two states");
  if (!readings_.empty() && (!(noise.gyro_sigma_rad_s > 0) || !(noise.accel_xy_sigma_m_s2 > 0)))
    throw EstimatorError("InertialIntervalFactor: reading sigmas must be > 0");
  for (size_t m = 0; m < readings_.size(); ++m) {
    const int s = readings_[m].after_step;
    if (s < 0 || s >= k - 1 || (m > 0 && s <= readings_[m - 1].after_step))
      throw EstimatorError("InertialIntervalFactor: reading " + std::to_string(m) + " at step " +
                           std::to_string(s) + " is not strictly inside the " + std::to_string(k) +
                           "-step interval, in increasing order");
  }
  const int M = static_cast<int>(readings_.size());
  const int nz = kReadingRows * M;

  // Σ, and the readings' error e_z0 with its Jacobian J_z = -H_m Φ_m, along x_lin.
  Eigen::Matrix<double, kReadingRows, kReadingRows> R = Eigen::Matrix<double, kReadingRows, kReadingRows>::Zero();
  R.diagonal() << Eigen::Vector3d::Constant(noise.gyro_sigma_rad_s * noise.gyro_sigma_rad_s),
      Eigen::Vector2d::Constant(noise.accel_xy_sigma_m_s2 * noise.accel_xy_sigma_m_s2);
  TangentMatrix P = TangentMatrix::Zero();
  TangentMatrix Phi = TangentMatrix::Identity();
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, nz);   // cov(δx_s, ν_<m)
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(nz, nz);  // cov(ν, ν)
  Eigen::MatrixXd J_z(nz, n);
  Eigen::VectorXd e_z0(nz);
  State x = x_lin;
  int m = 0;
  for (int s = 0; s < k; ++s) {
    const double dt = steps_[s].dt;
    if (!(dt > 0) || !std::isfinite(dt)) {
      throw EstimatorError("InertialIntervalFactor: IMU step " + std::to_string(s) +
                           " has dt = " + std::to_string(dt) + " s (must be > 0)");
    }
    ProcessJacobian F, G;
    x = PropagateState<double>(params_, x, steps_[s].u, dt, &F, &G);
    Phi = (F * Phi).eval();
    P = F * P * F.transpose() + ProcessNoiseCovariance(params_, dt, G);
    P = 0.5 * (P + P.transpose()).eval();
    const int filled = kReadingRows * m;
    if (filled > 0) C.leftCols(filled) = (F * C.leftCols(filled)).eval();
    if (m < M && readings_[m].after_step == s) {
      Eigen::Matrix<double, kReadingRows, n> H;
      Eigen::Matrix<double, kReadingRows, 1> z;
      z << readings_[m].w_B, readings_[m].a_xy_B;
      e_z0.segment<kReadingRows>(filled) = z - ReadingModel(x, noise.k1, &H);
      J_z.middleRows<kReadingRows>(filled) = -H * Phi;
      S.block<kReadingRows, kReadingRows>(filled, filled) = H * P * H.transpose() + R;
      if (filled > 0) {
        S.block(filled, 0, kReadingRows, filled) = H * C.leftCols(filled);
        S.block(0, filled, filled, kReadingRows) = S.block(filled, 0, kReadingRows, filled).transpose();
      }
      C.middleCols<kReadingRows>(filled) = P * H.transpose();
      ++m;
    }
  }
  covariance_.resize(n + nz, n + nz);
  covariance_ << P, C, C.transpose(), S;
  const std::string not_pd = "InertialIntervalFactor: the interval's noise covariance is not positive definite";
  if (!covariance_.allFinite()) throw EstimatorError(not_pd);

  // Block Cholesky Σ = [L_x 0; Wᵀ L_z][L_x 0; Wᵀ L_z]ᵀ.
  const Eigen::LLT<TangentMatrix> llt_x(P);
  if (llt_x.info() != Eigen::Success) throw EstimatorError(not_pd);
  sqrt_information_x_ = llt_x.matrixL().solve(TangentMatrix::Identity());
  const Eigen::MatrixXd W = llt_x.matrixL().solve(C);
  const Eigen::MatrixXd S_cond = S - W.transpose() * W;
  const Eigen::LLT<Eigen::MatrixXd> llt_z(S_cond);
  if (nz > 0 && llt_z.info() != Eigen::Success) throw EstimatorError(not_pd);

  // r_z = A [δ_i; r_x] + c, compressed to at most 36 rows.
  Eigen::MatrixXd A(nz, 2 * n);
  A << J_z, -W.transpose();
  Eigen::VectorXd c = e_z0;
  if (nz > 0) {
    llt_z.matrixL().solveInPlace(A);
    llt_z.matrixL().solveInPlace(c);
  }
  if (nz > 2 * n) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
    reading_jacobian_ = qr.matrixQR().topRows(2 * n).triangularView<Eigen::Upper>();
    const Eigen::VectorXd Qt_c = qr.householderQ().transpose() * c;
    reading_offset_ = Qt_c.head(2 * n);
    dropped_cost_ = 0.5 * Qt_c.tail(nz - 2 * n).squaredNorm();
  } else {
    reading_jacobian_ = A;
    reading_offset_ = c;
  }
  set_num_residuals(n + static_cast<int>(reading_offset_.size()));
  mutable_parameter_block_sizes()->assign({Ambient::kDim, Ambient::kDim});
}

State InertialIntervalFactor::Predict(const State& x_i) const {
  State x = x_i;
  for (const ImuStep& s : steps_) x = PropagateState<double>(params_, x, s.u, s.dt);
  return x;
}

bool InertialIntervalFactor::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  constexpr int n = Tangent::kDim;
  using AmbientJacobian = Eigen::Matrix<double, Eigen::Dynamic, Ambient::kDim, Eigen::RowMajor>;
  const int rows = num_residuals();
  const int nz = rows - n;
  const State x_i = State::FromAmbient(parameters[0]);
  const State x_j = State::FromAmbient(parameters[1]);
  const bool want_i = jacobians && jacobians[0];
  const bool want_j = jacobians && jacobians[1];

  State x_pred = x_i;
  TangentMatrix Phi = TangentMatrix::Identity();
  ProcessJacobian F;
  for (const ImuStep& s : steps_) {
    x_pred = PropagateState<double>(params_, x_pred, s.u, s.dt, want_i ? &F : nullptr);
    if (want_i) Phi = (F * Phi).eval();
  }
  TangentMatrix d_ex_d_pred, d_ex_d_xj, d_delta_d_xi;
  const TangentVector<double> e_x =
      MinusWithJacobians(x_j, x_pred, want_j ? &d_ex_d_xj : nullptr, want_i ? &d_ex_d_pred : nullptr);
  const TangentVector<double> delta_i = MinusWithJacobians(x_i, x_lin_, want_i ? &d_delta_d_xi : nullptr, nullptr);
  const auto L_x_inv = sqrt_information_x_.triangularView<Eigen::Lower>();
  const TangentVector<double> r_x = L_x_inv * e_x;
  const auto A_delta = reading_jacobian_.leftCols<n>();
  const auto A_r = reading_jacobian_.rightCols<n>();

  Eigen::Map<Eigen::VectorXd> r(residuals, rows);
  r.head<n>() = r_x;
  r.tail(nz) = A_delta * delta_i + A_r * r_x + reading_offset_;
  if (want_i) {
    const TangentMatrix d_rx_d_xi = L_x_inv * (d_ex_d_pred * Phi);
    const Eigen::Matrix<double, n, Ambient::kDim> to_ambient = MinusJacobian(x_i);
    Eigen::Map<AmbientJacobian> J(jacobians[0], rows, Ambient::kDim);
    J.topRows<n>() = d_rx_d_xi * to_ambient;
    J.bottomRows(nz) = (A_delta * d_delta_d_xi + A_r * d_rx_d_xi) * to_ambient;
  }
  if (want_j) {
    const TangentMatrix d_rx_d_xj = L_x_inv * d_ex_d_xj;
    const Eigen::Matrix<double, n, Ambient::kDim> to_ambient = MinusJacobian(x_j);
    Eigen::Map<AmbientJacobian> J(jacobians[1], rows, Ambient::kDim);
    J.topRows<n>() = d_rx_d_xj * to_ambient;
    J.bottomRows(nz) = (A_r * d_rx_d_xj) * to_ambient;
  }
  return true;
}

}  // namespace vif
