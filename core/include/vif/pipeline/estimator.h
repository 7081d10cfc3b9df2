#pragma once
/// \file
/// The interface every estimator (EKF, sliding-window smoother, batch) offers to
/// the offline runner, so that both consume the very same timeline of inputs.
///
/// The runner calls, in time order: Initialize once; then for each step of the
/// timeline Propagate(u, Δt) over an interval with the input u held constant (the IMU
/// samples either side interpolated at the interval's midpoint: InterpolateInput);
/// UpdateImu at each IMU stamp; UpdateStandstill at each camera stamp while the log's
/// initial rest lasts, then PredictFeatures (image tracking only) and UpdateFrame at each
/// camera stamp (after propagating exactly to it). Finish at the end. All quantities are
/// in the body frame B.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vif/core/process_model.h"
#include "vif/core/state.h"
#include "vif/io/log_types.h"

namespace vif {

/// What one camera frame's update did (for summary.json and the degraded-run reports).
struct FrameReport {
  int matched = 0;             ///< observations of features already in the state
  int inliers = 0;             ///< used in the update
  int rejected_gate = 0;       ///< rejected by the χ² gate
  int rejected_ransac = 0;     ///< rejected by 1-point RANSAC
  int behind_camera = 0;       ///< predicted behind the camera / not projectable
  int initialised = 0;         ///< new features added to the state
  int deleted = 0;             ///< features deleted (failed associations)
  int evicted = 0;             ///< features evicted by the cap
  int converted = 0;           ///< inverse-depth features converted to Euclidean
  int in_state = 0;            ///< features in the state after the frame
  bool vision_update = false;  ///< whether a vision update was applied
  bool all_outliers = false;   ///< observations present, but none consistent
};

/// The estimator's prediction of one feature in the next image: where it should be
/// (distorted pixel) and the innovation covariance S (px²) of that pixel. The front end
/// searches only inside the 3σ ellipse of S ("active search").
struct FeaturePrediction {
  int64_t id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity();
};

/// One estimate at a stamp: the state and the 18x18 marginal covariance.
struct StateEstimate {
  int64_t t_ns = 0;
  State x;
  TangentMatrix P = TangentMatrix::Zero();
};

class Estimator {
 public:
  virtual ~Estimator() = default;
  virtual std::string Name() const = 0;
  virtual void Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) = 0;
  /// Propagates over Δt (s) with the body-frame IMU sample u held constant.
  virtual void Propagate(const BodyImu<double>& u, double dt) = 0;
  /// Gyro and accel-drag measurement update with the sample at the current stamp.
  virtual void UpdateImu(const BodyImu<double>& u) = 0;
  /// Zero-velocity update at the current time: the vehicle stands still (the runner's
  /// initial-standstill detection, pipeline/standstill.h); σ per body axis (m/s).
  virtual void UpdateStandstill(double sigma_v_m_s) = 0;
  /// Vision update with one image's feature observations (distorted pixels).
  virtual FrameReport UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) = 0;
  /// The newest estimate.
  virtual StateEstimate Current() const = 0;
  /// Predicted pixels and innovation covariances of the features in the state, at the
  /// current time (the runner has propagated to the image stamp before asking).
  virtual std::vector<FeaturePrediction> PredictFeatures() { return {}; }
  /// The features the estimator wants matched in each image: an image front end detects
  /// new ones while fewer are predicted. Unset: features.min_tracked.
  virtual std::optional<int> MinTracked() const { return std::nullopt; }
  /// Called once after the last input; a batch smoother solves here.
  virtual void Finish() {}
  /// Smoothed estimates at the frame stamps, when the estimator smooths (batch);
  /// empty for filters, whose outputs are the Current() values the runner records.
  virtual std::vector<StateEstimate> Smoothed() const { return {}; }
  /// Named counts of what the estimator folded, dropped or noticed (summary.json,
  /// "estimator_counters"): nothing it throws away goes unreported.
  virtual std::vector<std::pair<std::string, int64_t>> Counters() const { return {}; }
  /// What the estimator finds questionable in its configuration (works, but not as the
  /// user probably wants); the runner adds these to RunResult::warnings.
  virtual std::vector<std::string> ConfigWarnings() const { return {}; }
};

}  // namespace vif
