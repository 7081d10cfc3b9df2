#pragma once
/// \file
/// The paper's tightly-coupled, model-aided EKF ("TC-VIF"), the reference filter.
///
/// State: the 19-number vehicle state (18-dim error state, state.h) plus up to
/// `features.max_in_state` map features, inverse-depth (6) or Euclidean (3).
/// - Prediction at IMU rate through PropagateState (process_model.h).
/// - Gyro and accel-drag updates at IMU rate (imu_models.h).
/// - One vision update per image from feature pixels (feature_models.h), with a
///   χ² gate on every update and Civera's 1-point RANSAC, seeded.
///
/// Covariance bookkeeping. Features are static and the inertial measurements see
/// only the vehicle, so between two images the filter works on the 18x18 vehicle
/// block alone and accumulates the exact effect on the rest: with
/// \f$ P_{vf} = \Phi P^0_{vf} \f$, each prediction sets \f$ \Phi \leftarrow F\Phi \f$ and each
/// inertial update (gain \f$ K_v \f$, innovation ν, covariance S) adds
/// \f$ a \mathrel{+}= \Phi^\top H^\top S^{-1}\nu \f$, \f$ B \mathrel{+}= \Phi^\top H^\top S^{-1} H \Phi \f$ and sets
/// \f$ \Phi \leftarrow (I - K_v H)\Phi \f$. Before a vision update the cross terms are applied
/// once: \f$ P_{vf} = \Phi P^0_{vf} \f$, \f$ y_f \mathrel{+}= P^0_{fv} a \f$,
/// \f$ P_{ff} \mathrel{-}= P^0_{fv} B P^0_{vf} \f$. This is algebraically the full-state EKF; no
/// dense F over the whole state is ever formed.
/// Error-state reset: after a correction δ the state is \f$ \hat x \boxplus \delta \f$ and the
/// error is re-expressed about it, \f$ e' \approx \Gamma e \f$ with \f$ \Gamma = J_r(\delta\theta) \f$ on the
/// rotation block (identity elsewhere), so \f$ P \leftarrow \Gamma P \Gamma^\top \f$. The smoother's
/// marginalisation prior, re-evaluated at the corrected state, does exactly the same, which
/// is what makes the two estimators agree to round-off in the filter-equivalent setting.
/// Updates use \f$ P \leftarrow P - L L^\top \f$, \f$ L = P H^\top \mathrm{chol}(S)^{-\top} \f$, symmetric
/// by construction and equal to the Joseph form for the optimal gain; a health check
/// reports any non-positive diagonal.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "vif/core/config.h"
#include "vif/core/feature_models.h"
#include "vif/core/process_model.h"
#include "vif/core/vehicle_cross_terms.h"
#include "vif/pipeline/estimator.h"

namespace vif {

enum class FeatureKind { kInverseDepth, kEuclidean };

/// One feature in the filter's map.
struct MapFeature {
  int64_t id = 0;
  FeatureKind kind = FeatureKind::kInverseDepth;
  /// ID: [x0, y0, z0, θ, φ, ρ]; Euclidean: X_W in the first three entries.
  Eigen::Matrix<double, 6, 1> param = Eigen::Matrix<double, 6, 1>::Zero();
  int offset = 0;        ///< first row of this feature in the covariance
  int failed = 0;        ///< consecutive failed association attempts
  int updates = 0;       ///< successful updates
  int64_t added_ns = 0;  ///< when it entered the state (FIFO order)
  int dim() const { return kind == FeatureKind::kInverseDepth ? 6 : 3; }
};

/// Options of the EKF that do not live in Config (rarely changed, tests use them).
struct EkfOptions {
  bool vision = true;  ///< false: inertial + drag only (`--no-vision`)
};

class Ekf : public Estimator {
 public:
  Ekf(const Config& config, const EkfOptions& options = {});

  std::string Name() const override { return "ekf"; }
  void Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) override;
  void Propagate(const BodyImu<double>& u, double dt) override;
  void UpdateImu(const BodyImu<double>& u) override;
  FrameReport UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) override;
  StateEstimate Current() const override;
  /// Features in the state that project into the image, with pixel and S = H P Hᵀ + R.
  std::vector<FeaturePrediction> PredictFeatures() override;
  void UpdateStandstill(double sigma_v_m_s) override;
  /// imu_readings_gated (gyro + accel-drag readings the χ² gate refused), standstill_updates,
  /// covariance_repairs, features_behind_anchor (inverse-depth features deleted because
  /// their inverse depth fell to zero or below) and feature_resets (the whole map dropped
  /// after features.max_failed_associations consecutive all-outlier images).
  std::vector<std::pair<std::string, int64_t>> Counters() const override;

  /// The whole covariance (vehicle + features), with pending cross terms applied.
  Eigen::MatrixXd FullCovariance();
  const std::vector<MapFeature>& features() const { return features_; }
  /// Smallest eigenvalue of the full covariance (for health tests).
  double MinEigenvalue();
  /// Adds a known Euclidean landmark with covariance (tests, equivalence runs).
  void AddEuclideanFeature(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X);
  /// Number of covariance repairs (non-positive diagonals found and reported).
  int covariance_repairs() const { return covariance_repairs_; }

 private:
  struct Prediction;  // one feature's predicted pixel and sparse Jacobian
  /// Applies the deferred cross terms (vehicle_cross_terms.h) to the features.
  void FlushCrossTerms();
  bool Predict(const MapFeature& f, Prediction* out) const;
  /// Joint update with the given predictions and measured pixels; returns false when S
  /// is not positive definite (nothing applied).
  bool VisionUpdate(const std::vector<Prediction>& preds, const std::vector<Eigen::Vector2d>& z);
  void ApplyCorrection(const Eigen::VectorXd& dx);
  /// \f$ P \leftarrow \Gamma P \Gamma^\top \f$, \f$ \Gamma = J_r(\delta\theta) \f$ on the rotation rows (cross terms
  /// flushed).
  void ResetRotationCovariance(const Eigen::Vector3d& dtheta);
  /// Update with an M-row measurement of the vehicle state only: innovation ν, H (M x 18),
  /// P_vv Hᵀ and the Cholesky factor of S; features follow through the deferred cross terms.
  template <int M>
  void UpdateVehicle(const Eigen::Matrix<double, M, 1>& nu, const Eigen::Matrix<double, M, 18>& H,
                     const Eigen::Matrix<double, 18, M>& PHt, const Eigen::LLT<Eigen::Matrix<double, M, M>>& llt);
  void ManageFeatures(int64_t t_ns, const std::vector<FeatureObservation>& obs, const std::vector<bool>& tracked,
                      FrameReport* report);
  void AddInverseDepthFeature(int64_t t_ns, const FeatureObservation& ob);
  void RemoveFeatures(const std::vector<int>& indices);
  void ConvertToEuclidean(int index);
  void RecomputeOffsets();
  void CheckCovarianceHealth();

  Config config_;
  EkfOptions options_;
  ProcessModelParams model_;
  CameraExtrinsics extrinsics_;
  double gyro_sigma_ = 0;
  double gate_2dof_ = 0;
  double gate_imu_ = 0;

  int64_t t_ns_ = 0;
  State x_;
  std::vector<MapFeature> features_;
  Eigen::MatrixXd P_;  ///< (18 + Σ dims)², vehicle block first

  VehicleCrossTerms cross_;  ///< deferred vehicle-feature cross terms since the last flush

  std::mt19937_64 rng_;
  int covariance_repairs_ = 0;
  int64_t imu_readings_gated_ = 0;
  int64_t standstill_updates_ = 0;
  int64_t features_behind_anchor_ = 0;  ///< inverse-depth features deleted for ρ <= 0
  int all_outlier_images_ = 0;          ///< consecutive images whose observations were all outliers
  int64_t feature_resets_ = 0;          ///< times the whole map was dropped and re-initialised
};

}  // namespace vif
