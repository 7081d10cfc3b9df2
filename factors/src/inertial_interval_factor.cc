#include "vif/factors/inertial_interval_factor.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "vif/core/error.h"
#include "vif/core/imu_models.h"
#include "vif/core/so3.h"
#include "vif/core/vehicle_update.h"

namespace vif {
namespace {

constexpr int kReadingRows = 5;         // gyro (3) + accel x/y (2)
constexpr int kBiasRow = Tangent::kBg;  // b_g then b_a: the last six tangent rows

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

Eigen::Matrix<double, kReadingRows, 1> ReadingVector(const IntervalReading& r) {
  Eigen::Matrix<double, kReadingRows, 1> z;
  z << r.w_B, r.a_xy_B;
  return z;
}

}  // namespace

InertialIntervalFactor::InertialIntervalFactor(const ProcessModelParams& params, std::vector<ImuStep> steps,
                                               std::vector<IntervalReading> readings, const IntervalReadingNoise& noise,
                                               const State& x_lin)
    : params_(params), steps_(std::move(steps)), readings_(std::move(readings)), x_lin_(x_lin), k1_(noise.k1) {
  constexpr int n = Tangent::kDim;
  const int k = static_cast<int>(steps_.size());
  if (k == 0) throw EstimatorError("InertialIntervalFactor: no IMU steps between the two states");
  if (!readings_.empty() && (!(noise.gyro_sigma_rad_s > 0) || !(noise.accel_xy_sigma_m_s2 > 0)))
    throw EstimatorError("InertialIntervalFactor: reading sigmas must be > 0");
  for (size_t m = 0; m < readings_.size(); ++m) {
    const int s = readings_[m].after_step;
    if (s < 0 || s >= k - 1 || (m > 0 && s <= readings_[m - 1].after_step))
      throw EstimatorError("InertialIntervalFactor: reading " + std::to_string(m) + " at step " + std::to_string(s) +
                           " is not strictly inside the " + std::to_string(k) + "-step interval, in increasing order");
  }
  // The covariance recursion along x_lin: gains, innovation covariances and P_j.
  Eigen::Matrix<double, kReadingRows, kReadingRows> R = Eigen::Matrix<double, kReadingRows, kReadingRows>::Zero();
  R.diagonal() << Eigen::Vector3d::Constant(noise.gyro_sigma_rad_s * noise.gyro_sigma_rad_s),
      Eigen::Vector2d::Constant(noise.accel_xy_sigma_m_s2 * noise.accel_xy_sigma_m_s2);
  const std::string not_pd = "InertialIntervalFactor: the interval's noise covariance is not positive definite";
  TangentMatrix P = TangentMatrix::Zero();
  State x = x_lin;
  size_t m = 0;
  for (int s = 0; s < k; ++s) {
    const double dt = steps_[s].dt;
    if (!(dt > 0) || !std::isfinite(dt)) {
      throw EstimatorError("InertialIntervalFactor: IMU step " + std::to_string(s) + " has dt = " + std::to_string(dt) +
                           " s (must be > 0)");
    }
    ProcessJacobian F, G;
    x = PropagateState<double>(params_, x, steps_[s].u, dt, &F, &G);
    P = F * P * F.transpose() + ProcessNoiseCovariance(params_, dt, G);
    P = 0.5 * (P + P.transpose()).eval();
    if (m < readings_.size() && readings_[m].after_step == s) {
      Eigen::Matrix<double, kReadingRows, n> H;
      const Eigen::Matrix<double, kReadingRows, 1> nu = ReadingVector(readings_[m]) - ReadingModel(x, k1_, &H);
      const Eigen::Matrix<double, n, kReadingRows> PHt = P * H.transpose();
      const Eigen::LLT<Eigen::Matrix<double, kReadingRows, kReadingRows>> llt(H * PHt + R);
      if (llt.info() != Eigen::Success) throw EstimatorError(not_pd);
      gains_.push_back(UpdateVehicleState<kReadingRows>(&x, &P, nu, PHt, llt).K);
      sqrt_information_z_.push_back(llt.matrixL().solve(Eigen::Matrix<double, kReadingRows, kReadingRows>::Identity()));
      ++m;
    }
  }
  const Eigen::LLT<TangentMatrix> llt_x(P);
  if (!P.allFinite() || llt_x.info() != Eigen::Success) throw EstimatorError(not_pd);
  sqrt_information_x_ = llt_x.matrixL().solve(TangentMatrix::Identity());

  // The innovations, linearised once along x_lin and compressed to at most 18 rows.
  const int nz = kReadingRows * static_cast<int>(readings_.size());
  Eigen::VectorXd r_z0(nz);
  Eigen::MatrixXd J_z0(nz, n);
  TangentMatrix D;
  Run(x_lin, &r_z0, &D, &J_z0);
  if (nz > n) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(J_z0);
    reading_jacobian_ = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>();
    reading_offset_ = (qr.householderQ().transpose() * r_z0).head(n);
  } else {
    reading_jacobian_ = J_z0;
    reading_offset_ = r_z0;
  }
  set_num_residuals(n + static_cast<int>(reading_offset_.size()));
  mutable_parameter_block_sizes()->assign({Ambient::kDim, Ambient::kDim});
}

State InertialIntervalFactor::Run(const State& x_i, Eigen::VectorXd* r_z, TangentMatrix* D,
                                  Eigen::MatrixXd* d_rz_d_xi) const {
  constexpr int n = Tangent::kDim;
  constexpr int t = Tangent::kTheta;
  State x = x_i;
  if (D) D->setIdentity();
  ProcessJacobian F;
  size_t m = 0;
  for (int s = 0; s < static_cast<int>(steps_.size()); ++s) {
    x = PropagateState<double>(params_, x, steps_[s].u, steps_[s].dt, D ? &F : nullptr);
    // The biases are random walks in every process model: F's bias rows are [0 I], so
    // only the rows above them change.
    if (D) D->topRows<kBiasRow>() = (F.topRows<kBiasRow>() * *D).eval();
    if (m < readings_.size() && readings_[m].after_step == s) {
      Eigen::Matrix<double, kReadingRows, n> H;
      const Eigen::Matrix<double, kReadingRows, 1> nu =
          ReadingVector(readings_[m]) - ReadingModel(x, k1_, D ? &H : nullptr);
      const auto L_inv = sqrt_information_z_[m].triangularView<Eigen::Lower>();
      if (r_z) r_z->segment<kReadingRows>(kReadingRows * m) = L_inv * nu;
      const TangentVector<double> a = gains_[m] * nu;
      if (D) {
        const Eigen::Matrix<double, kReadingRows, n> HD = H * *D;
        if (d_rz_d_xi) d_rz_d_xi->middleRows<kReadingRows>(kReadingRows * m) = -(L_inv * HD);
        // ∂(x ⊞ a(x))/∂δx = A_x D + A_a ∂a/∂δx with ∂a/∂δx = -K H D; A_x and A_a are the
        // identity but for their rotation blocks Exp(a_θ)ᵀ and J_r(a_θ).
        const TangentMatrix KHD = gains_[m] * HD;
        const Eigen::Vector3d a_theta = a.segment<3>(t);
        const Eigen::Matrix<double, 3, n> D_theta = ExpMat<double>(a_theta).transpose() * D->middleRows<3>(t) -
                                                    RightJacobian<double>(a_theta) * KHD.middleRows<3>(t);
        *D -= KHD;
        D->middleRows<3>(t) = D_theta;
      }
      x = x.Plus(a);
      ++m;
    }
  }
  return x;
}

State InertialIntervalFactor::Predict(const State& x_i) const { return Run(x_i, nullptr, nullptr, nullptr); }

bool InertialIntervalFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  constexpr int n = Tangent::kDim;
  using AmbientJacobian = Eigen::Matrix<double, Eigen::Dynamic, Ambient::kDim, Eigen::RowMajor>;
  const int rows = num_residuals();
  const int nz = rows - n;
  const State x_i = State::FromAmbient(parameters[0]);
  const State x_j = State::FromAmbient(parameters[1]);
  const bool want_i = jacobians && jacobians[0];
  const bool want_j = jacobians && jacobians[1];

  TangentMatrix D;
  State x_end;
  if (want_i) {
    const std::lock_guard<std::mutex> lock(cache_mutex_);
    if (!cache_.valid || std::memcmp(cache_.x_i.data(), parameters[0], sizeof(cache_.x_i)) != 0) {
      cache_.x_end = Run(x_i, nullptr, &cache_.D, nullptr);
      std::copy(parameters[0], parameters[0] + Ambient::kDim, cache_.x_i.begin());
      cache_.valid = true;
    }
    x_end = cache_.x_end;
    D = cache_.D;
  } else {
    x_end = Run(x_i, nullptr, nullptr, nullptr);
  }
  TangentMatrix d_ex_d_end, d_ex_d_xj, d_delta_d_xi;
  const TangentVector<double> e_x =
      MinusWithJacobians(x_j, x_end, want_j ? &d_ex_d_xj : nullptr, want_i ? &d_ex_d_end : nullptr);
  const TangentVector<double> delta_i = MinusWithJacobians(x_i, x_lin_, want_i ? &d_delta_d_xi : nullptr, nullptr);
  const auto L_x_inv = sqrt_information_x_.triangularView<Eigen::Lower>();
  Eigen::Map<Eigen::VectorXd> r(residuals, rows);
  r.head<n>() = L_x_inv * e_x;
  r.tail(nz) = reading_offset_ + reading_jacobian_ * delta_i;
  if (want_i) {
    Eigen::Map<AmbientJacobian> J(jacobians[0], rows, Ambient::kDim);
    const Eigen::Matrix<double, n, Ambient::kDim> to_ambient = MinusJacobian(x_i);
    J.topRows<n>() = (L_x_inv * (d_ex_d_end * D)) * to_ambient;
    J.bottomRows(nz) = (reading_jacobian_ * d_delta_d_xi) * to_ambient;
  }
  if (want_j) {
    Eigen::Map<AmbientJacobian> J(jacobians[1], rows, Ambient::kDim);
    J.topRows<n>() = (L_x_inv * d_ex_d_xj) * MinusJacobian(x_j);
    J.bottomRows(nz).setZero();
  }
  return true;
}

}  // namespace vif
