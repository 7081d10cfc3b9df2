#include "vif/factors/inertial_interval_factor.h"

#include <Eigen/Cholesky>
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
    : params_(params), steps_(std::move(steps)), readings_(std::move(readings)), noise_(noise) {
  const int k = static_cast<int>(steps_.size());
  if (k == 0) throw EstimatorError("InertialIntervalFactor: no IMU steps between the two states");
  if (!readings_.empty() && (!(noise_.gyro_sigma_rad_s > 0) || !(noise_.accel_xy_sigma_m_s2 > 0)))
    throw EstimatorError("InertialIntervalFactor: reading sigmas must be > 0");
  for (size_t m = 0; m < readings_.size(); ++m) {
    const int s = readings_[m].after_step;
    if (s < 0 || s >= k - 1 || (m > 0 && s <= readings_[m - 1].after_step))
      throw EstimatorError("InertialIntervalFactor: reading " + std::to_string(m) + " at step " +
                           std::to_string(s) + " is not strictly inside the " + std::to_string(k) +
                           "-step interval, in increasing order");
  }
  const int M = static_cast<int>(readings_.size());
  const int rows = Tangent::kDim + kReadingRows * M;
  set_num_residuals(rows);
  mutable_parameter_block_sizes()->assign({Ambient::kDim, Ambient::kDim});

  Eigen::Matrix<double, kReadingRows, kReadingRows> R = Eigen::Matrix<double, kReadingRows, kReadingRows>::Zero();
  R.diagonal() << Eigen::Vector3d::Constant(noise_.gyro_sigma_rad_s * noise_.gyro_sigma_rad_s),
      Eigen::Vector2d::Constant(noise_.accel_xy_sigma_m_s2 * noise_.accel_xy_sigma_m_s2);
  TangentMatrix P = TangentMatrix::Zero();
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(Tangent::kDim, kReadingRows * M);  // cov(δx_s, ν_<m)
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(kReadingRows * M, kReadingRows * M);  // cov(ν, ν)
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
    P = F * P * F.transpose() + ProcessNoiseCovariance(params_, dt, G);
    P = 0.5 * (P + P.transpose()).eval();
    const int filled = kReadingRows * m;
    if (filled > 0) C.leftCols(filled) = (F * C.leftCols(filled)).eval();
    if (m < M && readings_[m].after_step == s) {
      Eigen::Matrix<double, kReadingRows, Tangent::kDim> H;
      ReadingModel(x, noise_.k1, &H);
      S.block<kReadingRows, kReadingRows>(filled, filled) = H * P * H.transpose() + R;
      if (filled > 0) {
        S.block(filled, 0, kReadingRows, filled) = H * C.leftCols(filled);
        S.block(0, filled, filled, kReadingRows) = S.block(filled, 0, kReadingRows, filled).transpose();
      }
      C.middleCols<kReadingRows>(filled) = P * H.transpose();
      ++m;
    }
  }
  covariance_.resize(rows, rows);
  covariance_ << P, C, C.transpose(), S;
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance_);
  if (llt.info() != Eigen::Success || !covariance_.allFinite())
    throw EstimatorError("InertialIntervalFactor: the interval's noise covariance is not positive definite");
  sqrt_information_ = llt.matrixL().solve(Eigen::MatrixXd::Identity(rows, rows));
}

State InertialIntervalFactor::Predict(const State& x_i) const {
  State x = x_i;
  for (const ImuStep& s : steps_) x = PropagateState<double>(params_, x, s.u, s.dt);
  return x;
}

void InertialIntervalFactor::Error(const State& x_i, const State& x_j, Eigen::VectorXd* e,
                                   Eigen::MatrixXd* d_e_d_xi, Eigen::MatrixXd* d_e_d_xj) const {
  const int rows = num_residuals();
  e->resize(rows);
  if (d_e_d_xi) d_e_d_xi->setZero(rows, Tangent::kDim);
  if (d_e_d_xj) d_e_d_xj->setZero(rows, Tangent::kDim);
  const bool chain = d_e_d_xi != nullptr;
  State x = x_i;
  TangentMatrix Phi = TangentMatrix::Identity();
  ProcessJacobian F;
  size_t m = 0;
  for (size_t s = 0; s < steps_.size(); ++s) {
    x = PropagateState<double>(params_, x, steps_[s].u, steps_[s].dt, chain ? &F : nullptr);
    if (chain) Phi = (F * Phi).eval();
    if (m < readings_.size() && readings_[m].after_step == static_cast<int>(s)) {
      Eigen::Matrix<double, kReadingRows, 1> z;
      z << readings_[m].w_B, readings_[m].a_xy_B;
      Eigen::Matrix<double, kReadingRows, Tangent::kDim> H;
      const int row = Tangent::kDim + kReadingRows * static_cast<int>(m);
      e->segment<kReadingRows>(row) = z - ReadingModel(x, noise_.k1, chain ? &H : nullptr);
      if (chain) d_e_d_xi->middleRows<kReadingRows>(row) = -H * Phi;
      ++m;
    }
  }
  TangentMatrix d_ex_d_pred, d_ex_d_xj;
  e->head<Tangent::kDim>() = MinusWithJacobians(x_j, x, d_e_d_xj ? &d_ex_d_xj : nullptr,
                                                chain ? &d_ex_d_pred : nullptr);
  if (chain) d_e_d_xi->topRows<Tangent::kDim>() = d_ex_d_pred * Phi;
  if (d_e_d_xj) d_e_d_xj->topRows<Tangent::kDim>() = d_ex_d_xj;
}

bool InertialIntervalFactor::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  using AmbientJacobian = Eigen::Matrix<double, Eigen::Dynamic, Ambient::kDim, Eigen::RowMajor>;
  const int rows = num_residuals();
  const State x_i = State::FromAmbient(parameters[0]);
  const State x_j = State::FromAmbient(parameters[1]);
  const bool want_i = jacobians && jacobians[0];
  const bool want_j = jacobians && jacobians[1];
  Eigen::VectorXd e;
  Eigen::MatrixXd d_e_d_xi, d_e_d_xj;
  Error(x_i, x_j, &e, want_i ? &d_e_d_xi : nullptr, want_j ? &d_e_d_xj : nullptr);
  const auto L_inv = sqrt_information_.triangularView<Eigen::Lower>();
  Eigen::Map<Eigen::VectorXd>(residuals, rows) = L_inv * e;
  if (want_i) Eigen::Map<AmbientJacobian>(jacobians[0], rows, Ambient::kDim) = L_inv * (d_e_d_xi * MinusJacobian(x_i));
  if (want_j) Eigen::Map<AmbientJacobian>(jacobians[1], rows, Ambient::kDim) = L_inv * (d_e_d_xj * MinusJacobian(x_j));
  return true;
}

}  // namespace vif
