#pragma once
/// \file
/// The offline runner: turns a flight log into one timeline of inputs, initialises
/// an estimator (from ground truth or from a static start), feeds it, records its
/// estimates, timing and every degraded condition, and writes the run folder.
/// Estimators see only this timeline, so the EKF and the smoother consume exactly
/// the same data.
///
/// Timeline: the IMU sample \f$ u_i \f$ (rotated into B by \f$ R_{BI} \f$) is held over
/// \f$ [t_i, t_{i+1}) \f$; a camera stamp inside an interval splits it, so vision
/// updates happen exactly at the image time. Gaps longer than `imu.max_gap_s` are
/// reported and bridged in steps no longer than the nominal IMU period; a gap longer
/// than `imu.max_bridged_gap_s` is not bridged: the run reports it and ends there.

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/io/json_fwd.h"
#include "vif/io/log_types.h"
#include "vif/pipeline/estimator.h"

namespace vif {

/// One thing the run noticed and went on from (also written to summary.json).
struct RunEvent {
  std::string kind;  ///< imu_gap | dropped_image | no_features | all_outliers | standstill | ...
  int64_t t_ns = 0;
  std::string detail;
};

/// Where a run's feature observations come from when the log's images are to be
/// tracked (the front end implements it; core knows nothing about images).
class ObservationSource {
 public:
  virtual ~ObservationSource() = default;
  /// Observations in image `image` at `t_ns`. `predictions`: the estimator's features
  /// with their predicted pixels and S; `new_wanted`: how many new features the estimator
  /// would like (0 = none). Returned observations of predicted ids are matches; other ids
  /// are new features, and must never repeat an id used before.
  virtual std::vector<FeatureObservation> Observe(int64_t t_ns, const ImageStamp& image,
                                                  const std::vector<FeaturePrediction>& predictions,
                                                  int new_wanted) = 0;
};

struct RunOptions {
  bool init_from_ground_truth = false;  ///< --init-from-gt
  bool output_imu_rate = false;         ///< trajectory at every IMU sample, not every image
  bool quiet = true;                    ///< no progress bar
  std::optional<double> duration_s;     ///< stop after this much log time
  /// Start from this estimate instead of InitialEstimate (e.g. a Monte-Carlo draw
  /// from the prior around the truth).
  std::optional<StateEstimate> initial;
  /// When set, observations come from this source (image tracking) instead of features0.
  ObservationSource* observations = nullptr;
  /// Called after every image with the fraction of the log done and the log time (s);
  /// the tool draws its progress bar from it.
  std::function<void(double fraction, double log_seconds)> progress;
  /// Called once right after Initialize (e.g. to give the estimator a known map).
  std::function<void(Estimator&)> after_initialize;
};

/// An IMU sample in the body frame: \f$ \omega_B = R_{BI}\,\omega_I \f$,
/// \f$ a_B = R_{BI}\, a_I \f$ (rad/s, m/s²), the input every estimator takes.
inline BodyImu<double> ToBody(const ImuSample& s, const Eigen::Matrix3d& R_B_I) {
  BodyImu<double> u;
  u.w_B = R_B_I * s.w_I;
  u.a_B = R_B_I * s.a_I;
  return u;
}

/// The input held over the step \f$ [a, b] \f$ of the IMU interval \f$ [t_0, t_1] \f$ whose
/// end samples are \f$ u_0, u_1 \f$: the samples interpolated linearly at the step's
/// midpoint, \f$ u = u_0 + s\,(u_1 - u_0) \f$, \f$ s = \frac{(a + b)/2 - t_0}{t_1 - t_0} \f$
/// clamped to [0, 1] (times in ns, any common origin). Over a whole interval this is the
/// mean of the two samples. Holding \f$ u_0 \f$ instead lags the input by half an IMU
/// period, and in the drag model the thrust input then biases the velocity by
/// \f$ \tfrac12\Delta t\,\Delta a_z \f$, which the process noise does not cover.
inline BodyImu<double> InterpolateInput(const BodyImu<double>& u0, const BodyImu<double>& u1, int64_t t0, int64_t t1,
                                        double a, double b) {
  const double s =
      t1 > t0 ? std::clamp((0.5 * (a + b) - static_cast<double>(t0)) / static_cast<double>(t1 - t0), 0.0, 1.0) : 0.0;
  BodyImu<double> u;
  u.w_B = u0.w_B + s * (u1.w_B - u0.w_B);
  u.a_B = u0.a_B + s * (u1.a_B - u0.a_B);
  return u;
}

/// The input held over the whole interval between consecutive samples s0, s1, as the
/// runner forms it: InterpolateInput over \f$ [t_0, t_1] \f$, the mean of the two in B.
inline BodyImu<double> IntervalInput(const ImuSample& s0, const ImuSample& s1, const Eigen::Matrix3d& R_B_I) {
  return InterpolateInput(ToBody(s0, R_B_I), ToBody(s1, R_B_I), s0.t_ns, s1.t_ns, static_cast<double>(s0.t_ns),
                          static_cast<double>(s1.t_ns));
}

/// Initial state and covariance for a log, from its ground truth or from a static start.
/// \throws EstimatorError with a clear message when neither is possible (e.g. not static).
StateEstimate InitialEstimate(const FlightLog& log, const Config& config, bool from_ground_truth);

struct RunResult {
  std::string estimator;
  std::vector<StateEstimate> frames;  ///< estimate at every image (smoothed, when the estimator smooths)
  std::vector<StateEstimate> online;  ///< the online (newest-state) estimates, when frames are smoothed
  std::vector<std::pair<std::string, int64_t>> estimator_counters;  ///< Estimator::Counters()
  std::vector<StateEstimate> imu_rate;                              ///< at every IMU stamp (only with output_imu_rate)
  std::vector<FrameReport> reports;                                 ///< one per image
  std::vector<double> frame_seconds;                                ///< wall time per image cycle (IMU steps + update)
  std::vector<double> imu_seconds;                                  ///< wall time per IMU step
  std::vector<RunEvent> events;
  std::vector<std::string> warnings;  ///< from the log reader and the run
  double log_seconds = 0;             ///< log time covered
  double wall_seconds = 0;
};

/// Runs `estimator` over `log`. Never emits NaN: a non-finite state stops the run
/// with an EstimatorError naming the time.
RunResult RunEstimator(Estimator& estimator, const FlightLog& log, const Config& config, const RunOptions& options);

/// IMU-frame trajectory of the estimates: \f$ T_{WI} = T_{WB} T_{BI} \f$ (poses only).
Trajectory ToImuTrajectory(const std::vector<StateEstimate>& estimates, const Config& config);

/// summary.json content: counts, timing percentiles, events and warnings.
json::Value Summary(const RunResult& result, const FlightLog& log);

/// Writes trajectory.tum, states.csv, timing.csv, summary.json and config.yaml into
/// `out_dir`, all or nothing, as an output folder of kind "run" (io::OutputFolder: replaces
/// only an empty folder or a previous run folder, never the log or the config file).
/// trajectory.tum and states.csv hold `frames` (for a smoother, its smoothed states);
/// a smoother's online estimates go to trajectory_online.tum beside them; `extra_files`
/// (file name, content) are written into the folder with them.
/// \throws InputError when the rule refuses `out_dir` or writing fails.
void WriteRunFolder(const RunResult& result, const FlightLog& log, const Config& config,
                    const std::filesystem::path& out_dir,
                    const std::vector<std::pair<std::string, std::string>>& extra_files = {});

}  // namespace vif
