#include "vif/ekf/ekf.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cassert>
#include <cmath>

#include "vif/core/chi2.h"
#include "vif/core/imu_models.h"
#include "vif/core/vehicle_update.h"
#include "vif/core/zero_velocity.h"

namespace vif {

Ekf::Ekf(const Config& config, const EkfOptions& options)
    : config_(config), options_(options), model_(ProcessModelParams::FromConfig(config)), rng_(config.ekf.seed) {
  extrinsics_.R_B_C = config.camera.q_B_C.normalized().toRotationMatrix();
  extrinsics_.p_B_C = config.camera.p_B_C;
  gyro_sigma_ = config.imu.gyro_noise_density * std::sqrt(config.imu.rate_hz);
  gate_2dof_ = Chi2Quantile(config.ekf.chi2_probability, 2);
  gate_imu_ = Chi2Quantile(config.ekf.chi2_probability, config.model.kind == ProcessModelKind::kDrag ? 5 : 3);
}

void Ekf::Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) {
  t_ns_ = t_ns;
  x_ = x0;
  features_.clear();
  all_outlier_images_ = 0;
  P_ = P0;
  cross_.Reset();
}

void Ekf::Propagate(const BodyImu<double>& u, double dt) {
  assert(dt > 0);
  TangentMatrix P_vv = P_.topLeftCorner<18, 18>();
  const ProcessJacobian F = PredictStateAndCovariance(model_, &x_, &P_vv, u, dt);
  P_.topLeftCorner<18, 18>() = P_vv;
  if (!features_.empty()) cross_.Propagate(F);
  t_ns_ += static_cast<int64_t>(std::llround(dt * 1e9));
}

std::vector<std::pair<std::string, int64_t>> Ekf::Counters() const {
  return {{"imu_readings_gated", imu_readings_gated_},
          {"standstill_updates", standstill_updates_},
          {"covariance_repairs", covariance_repairs_},
          {"features_behind_anchor", features_behind_anchor_},
          {"feature_resets", feature_resets_}};
}

void Ekf::UpdateImu(const BodyImu<double>& u) {
  if (model_.kind != ProcessModelKind::kDrag) return;  // strapdown: gyro is an input; constvel: no IMU
  const ImuReadingPrediction pred = PredictImuReading(x_, P_.topLeftCorner<18, 18>(), u.w_B, u.a_B.head<2>(), model_.k1,
                                                      gyro_sigma_, config_.model.accel_xy_sigma);
  const Eigen::LLT<Eigen::Matrix<double, 5, 5>> llt(pred.S);
  if (llt.info() != Eigen::Success || pred.nu.dot(llt.solve(pred.nu)) > gate_imu_) {  // χ² gate (5 dof)
    ++imu_readings_gated_;
    return;
  }
  UpdateVehicle<5>(pred.nu, pred.H, pred.PHt, llt);
}

void Ekf::UpdateStandstill(double sigma_v_m_s) {
  Eigen::Matrix<double, 3, 18> H;
  const Eigen::Vector3d nu = -ZeroVelocityMeasurement<double>(x_, &H);
  const Eigen::Matrix<double, 18, 3> PHt = P_.topLeftCorner<18, 18>() * H.transpose();
  Eigen::Matrix3d S = H * PHt;
  S.diagonal().array() += sigma_v_m_s * sigma_v_m_s;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) return;
  UpdateVehicle<3>(nu, H, PHt, llt);
  ++standstill_updates_;
}

template <int M>
void Ekf::UpdateVehicle(const Eigen::Matrix<double, M, 1>& nu, const Eigen::Matrix<double, M, 18>& H,
                        const Eigen::Matrix<double, 18, M>& PHt, const Eigen::LLT<Eigen::Matrix<double, M, M>>& llt) {
  TangentMatrix P_vv = P_.topLeftCorner<18, 18>();
  const VehicleUpdate<M> u = UpdateVehicleState<M>(&x_, &P_vv, nu, PHt, llt);
  P_.topLeftCorner<18, 18>() = P_vv;
  if (!features_.empty()) cross_.Update<M>(H, nu, llt, u);
}

void Ekf::ResetRotationCovariance(const Eigen::Vector3d& dtheta) {
  const Eigen::Matrix3d Gamma = RightJacobian<double>(dtheta);
  P_.middleRows<3>(Tangent::kTheta) = Gamma * P_.middleRows<3>(Tangent::kTheta);
  P_.middleCols<3>(Tangent::kTheta) = P_.middleCols<3>(Tangent::kTheta) * Gamma.transpose();
  P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();
}

void Ekf::FlushCrossTerms() {
  if (!cross_.pending()) return;
  const int n = static_cast<int>(P_.rows()) - 18;  // 0 when every feature has left: nothing to move
  Eigen::VectorXd dy;
  cross_.Flush(P_.topRightCorner(18, n), P_.bottomRightCorner(n, n), &dy);
  P_.bottomLeftCorner(n, 18) = P_.topRightCorner(18, n).transpose();
  // Feature means take the inertial updates' share.
  for (auto& f : features_) f.param.head(f.dim()) += dy.segment(f.offset - 18, f.dim());
}

StateEstimate Ekf::Current() const {
  StateEstimate e;
  e.t_ns = t_ns_;
  e.x = x_;
  e.P = P_.topLeftCorner<18, 18>();
  return e;
}

Eigen::MatrixXd Ekf::FullCovariance() {
  FlushCrossTerms();
  return P_;
}

double Ekf::MinEigenvalue() {
  FlushCrossTerms();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(P_, Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

void Ekf::ApplyCorrection(const Eigen::VectorXd& dx) {
  x_ = x_.Plus(dx.head<18>());
  for (auto& f : features_) f.param.head(f.dim()) += dx.segment(f.offset, f.dim());
}

void Ekf::RecomputeOffsets() {
  int offset = 18;
  for (auto& f : features_) {
    f.offset = offset;
    offset += f.dim();
  }
}

void Ekf::RemoveFeatures(const std::vector<int>& indices) {
  if (indices.empty()) return;
  FlushCrossTerms();
  std::vector<bool> remove(features_.size(), false);
  for (int i : indices) remove[i] = true;
  std::vector<int> keep_rows;
  for (int r = 0; r < 18; ++r) keep_rows.push_back(r);
  std::vector<MapFeature> kept;
  for (size_t i = 0; i < features_.size(); ++i) {
    if (remove[i]) continue;
    for (int r = 0; r < features_[i].dim(); ++r) keep_rows.push_back(features_[i].offset + r);
    kept.push_back(features_[i]);
  }
  const int n = static_cast<int>(keep_rows.size());
  Eigen::MatrixXd P(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r) P(r, c) = P_(keep_rows[r], keep_rows[c]);
  P_ = std::move(P);
  features_ = std::move(kept);
  RecomputeOffsets();
}

void Ekf::AddEuclideanFeature(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X) {
  FlushCrossTerms();
  MapFeature f;
  f.id = id;
  f.kind = FeatureKind::kEuclidean;
  f.param.head<3>() = X_W;
  f.added_ns = t_ns_;
  const int n = static_cast<int>(P_.rows());
  f.offset = n;
  P_.conservativeResize(n + 3, n + 3);
  P_.bottomRows(3).setZero();
  P_.rightCols(3).setZero();
  P_.bottomRightCorner<3, 3>() = P_X;
  features_.push_back(f);
}

void Ekf::ConvertToEuclidean(int index) {
  FlushCrossTerms();
  MapFeature& f = features_[index];
  assert(f.kind == FeatureKind::kInverseDepth);
  Eigen::Matrix<double, 3, 6> J;
  const Eigen::Vector3d X = InverseDepthToEuclidean(f.param, &J);
  P_ = ConvertFeatureCovariance(P_, f.offset, J);
  f.kind = FeatureKind::kEuclidean;
  f.param.setZero();
  f.param.head<3>() = X;
  RecomputeOffsets();
}

void Ekf::CheckCovarianceHealth() {
  for (int i = 0; i < P_.rows(); ++i) {
    if (!(P_(i, i) > 0.0) || !std::isfinite(P_(i, i))) {
      P_(i, i) = std::max(std::abs(P_(i, i)), 1e-12);
      ++covariance_repairs_;
    }
  }
}

}  // namespace vif
