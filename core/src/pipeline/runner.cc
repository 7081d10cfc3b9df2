#include "vif/pipeline/runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "vif/core/error.h"
#include "vif/eval/metrics.h"
#include "vif/io/csv.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"
#include "vif/io/trajectory_io.h"
#include "vif/pipeline/standstill.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

constexpr double kNsToS = 1e-9;

std::string Seconds(int64_t t_ns) {
  std::ostringstream ss;
  ss.precision(3);
  ss << std::fixed << t_ns * kNsToS << " s";
  return ss.str();
}

TangentMatrix InitialCovariance(const InitConfig& c, const Eigen::Matrix3d& R_W_B) {
  const auto sq = [](double v) { return v * v; };
  constexpr double kDeg = M_PI / 180.0;
  TangentMatrix P = TangentMatrix::Zero();
  P.block<3, 3>(Tangent::kP, Tangent::kP) = sq(c.sigma_p) * Eigen::Matrix3d::Identity();
  P.block<3, 3>(Tangent::kV, Tangent::kV) = sq(c.sigma_v) * Eigen::Matrix3d::Identity();
  // Tilt and yaw are world-frame ideas; the error state is body-side: δθ_B = R_WBᵀ δθ_W.
  const Eigen::Vector3d att_W(sq(c.sigma_roll_pitch_deg * kDeg), sq(c.sigma_roll_pitch_deg * kDeg),
                              sq(c.sigma_yaw_deg * kDeg));
  P.block<3, 3>(Tangent::kTheta, Tangent::kTheta) = R_W_B.transpose() * att_W.asDiagonal() * R_W_B;
  P.block<3, 3>(Tangent::kW, Tangent::kW) = sq(c.sigma_w) * Eigen::Matrix3d::Identity();
  P.block<3, 3>(Tangent::kBg, Tangent::kBg) = sq(c.sigma_bg) * Eigen::Matrix3d::Identity();
  P.block<3, 3>(Tangent::kBa, Tangent::kBa) = sq(c.sigma_ba) * Eigen::Matrix3d::Identity();
  return P;
}

/// A camera frame of the timeline: its stamp and its feature observations.
struct TimelineFrame {
  int64_t t_ns;
  const std::vector<FeatureObservation>* obs;
  const ImageStamp* image;  ///< null when the frame comes from features0 alone
};

/// One propagation step of the run: the input held over it and the stamp it ends at.
struct PropagationStep {
  BodyImu<double> u;
  double dt;
  int64_t t_end_ns;
};

/// The smoothed states at every stamp of `stamps`: each is the latest smoothed state at or
/// before it, carried forward by the process model over the run's own propagation steps
/// (\f$ x \leftarrow f(x, u, \Delta t) \f$, \f$ P \leftarrow F P F^\top + Q \f$). Stamps
/// before the first smoothed state keep their value in `online`.
std::vector<StateEstimate> DeadReckonFromSmoothed(const std::vector<StateEstimate>& smoothed,
                                                  const std::vector<PropagationStep>& steps,
                                                  const std::vector<StateEstimate>& online,
                                                  const ProcessModelParams& model) {
  // Smoothed nodes sit on step boundaries; the tolerance absorbs the rounding of the
  // nodes' nanosecond stamps accumulated over the steps.
  constexpr int64_t kSameStampNs = 1000;
  std::vector<StateEstimate> out;
  out.reserve(online.size());
  size_t next_smoothed = 0, next_step = 0;
  std::optional<StateEstimate> x;
  int64_t t_ns = smoothed.front().t_ns;
  const auto absorb_smoothed = [&] {
    while (next_smoothed < smoothed.size() && smoothed[next_smoothed].t_ns <= t_ns + kSameStampNs)
      x = smoothed[next_smoothed++];
  };
  for (const StateEstimate& at : online) {
    while (next_step < steps.size() && steps[next_step].t_end_ns <= at.t_ns) {
      const PropagationStep& st = steps[next_step++];
      absorb_smoothed();
      if (x) PredictStateAndCovariance(model, &x->x, &x->P, st.u, st.dt);
      t_ns = st.t_end_ns;
    }
    absorb_smoothed();
    if (!x) {
      out.push_back(at);
      continue;
    }
    out.push_back(*x);
    out.back().t_ns = at.t_ns;
  }
  return out;
}

}  // namespace

StateEstimate InitialEstimate(const FlightLog& log, const Config& config, bool from_ground_truth) {
  if (log.imu.size() < 2) throw EstimatorError("the log has fewer than two IMU samples");
  const Eigen::Matrix3d R_B_I = config.imu.q_B_I.normalized().toRotationMatrix();
  StateEstimate e;
  if (from_ground_truth) {
    if (log.ground_truth.empty())
      throw EstimatorError("--init-from-gt: the log has no ground truth (mav0/state_groundtruth_estimate0)");
    const int64_t gt0 = log.ground_truth.front().t_ns;
    const auto it = std::find_if(log.imu.begin(), log.imu.end(), [&](const ImuSample& s) { return s.t_ns >= gt0; });
    if (it == log.imu.end() || it->t_ns > log.ground_truth.back().t_ns)
      throw EstimatorError("--init-from-gt: ground truth and IMU do not overlap in time");
    const GroundTruthState g = *sim::InterpolateGroundTruth(log.ground_truth, it->t_ns);
    const Eigen::Quaterniond q_B_I = config.imu.q_B_I.normalized();
    e.t_ns = it->t_ns;
    e.x.p_W_B = g.p_W_I;
    e.x.q_W_B = (g.q_W_I * q_B_I.conjugate()).normalized();
    e.x.v_B = e.x.q_W_B.conjugate() * g.v_W;
    e.x.b_g = R_B_I * g.b_g;
    e.x.b_a = R_B_I * g.b_a;
    e.x.w_B = R_B_I * it->w_I - e.x.b_g;
  } else {
    const int64_t t0 = log.imu.front().t_ns;
    const int64_t t1 = t0 + static_cast<int64_t>(config.init.static_window_s * 1e9);
    std::vector<Eigen::Vector3d> w, a;
    for (const auto& s : log.imu) {
      if (s.t_ns > t1) break;
      w.push_back(R_B_I * s.w_I);
      a.push_back(R_B_I * s.a_I);
    }
    if (w.size() < 10)
      throw EstimatorError("static initialisation: fewer than 10 IMU samples in the first " +
                           std::to_string(config.init.static_window_s) + " s");
    const auto mean_std = [](const std::vector<Eigen::Vector3d>& v, Eigen::Vector3d* std_out) {
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      for (const auto& x : v) m += x;
      m /= static_cast<double>(v.size());
      Eigen::Vector3d var = Eigen::Vector3d::Zero();
      for (const auto& x : v) var += (x - m).cwiseAbs2();
      *std_out = (var / static_cast<double>(v.size())).cwiseSqrt();
      return m;
    };
    Eigen::Vector3d w_std, a_std;
    const Eigen::Vector3d w_mean = mean_std(w, &w_std);
    const Eigen::Vector3d a_mean = mean_std(a, &a_std);
    if (w_std.maxCoeff() > config.init.static_max_gyro_std || a_std.maxCoeff() > config.init.static_max_accel_std) {
      std::ostringstream ss;
      ss << "static initialisation: the first " << config.init.static_window_s << " s of IMU are not static (gyro std "
         << w_std.maxCoeff() << " rad/s, limit " << config.init.static_max_gyro_std << "; accel std "
         << a_std.maxCoeff() << " m/s², limit " << config.init.static_max_accel_std
         << "). Start the log at rest, raise init.static_max_*_std, or use --init-from-gt.";
      throw EstimatorError(ss.str());
    }
    // Roll and pitch from gravity: the specific force at rest is R_WBᵀ [0, 0, g]; yaw = 0.
    Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(a_mean.normalized(), Eigen::Vector3d::UnitZ());
    const Eigen::Matrix3d R = q.toRotationMatrix();
    const double yaw = std::atan2(R(1, 0), R(0, 0));
    q = Eigen::Quaterniond(Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ())) * q;
    e.t_ns = t0;
    e.x.q_W_B = q.normalized();
    e.x.b_g = w_mean;
    e.x.w_B.setZero();
  }
  e.P = InitialCovariance(config.init, e.x.q_W_B.toRotationMatrix());
  return e;
}

RunResult RunEstimator(Estimator& estimator, const FlightLog& log, const Config& config, const RunOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  RunResult result;
  result.estimator = estimator.Name();
  result.warnings = log.warnings;
  for (const auto& w : estimator.ConfigWarnings()) result.warnings.push_back(w);

  const StateEstimate init =
      options.initial ? *options.initial : InitialEstimate(log, config, options.init_from_ground_truth);
  const Eigen::Matrix3d R_B_I = config.imu.q_B_I.normalized().toRotationMatrix();
  // The end of the requested span; a duration past the int64 nanosecond range runs to the end.
  int64_t t_end = INT64_MAX;
  if (options.duration_s) {
    const double end_ns = static_cast<double>(init.t_ns) + *options.duration_s * 1e9;
    if (end_ns < 9.2e18) t_end = static_cast<int64_t>(end_ns);
  }

  // Frames: image stamps (with their features when the log has them), else feature stamps.
  static const std::vector<FeatureObservation> kNoObservations;
  std::map<int64_t, const std::vector<FeatureObservation>*> obs_at;
  for (const auto& f : log.features) obs_at[f.t_ns] = &f.observations;
  std::vector<TimelineFrame> frames;
  if (!log.images.empty()) {
    for (const auto& im : log.images) {
      const auto it = obs_at.find(im.t_ns);
      frames.push_back({im.t_ns, it == obs_at.end() ? &kNoObservations : it->second, &im});
    }
  } else {
    for (const auto& f : log.features) frames.push_back({f.t_ns, &f.observations, nullptr});
  }

  estimator.Initialize(init.t_ns, init.x, init.P);
  if (options.after_initialize) options.after_initialize(estimator);

  // The initial standstill: zero-velocity updates at the images before it ends. A log
  // whose ground truth already moves at the start (faster than 5 cm/s) has none.
  int64_t rest_end = init.t_ns;
  if (config.init.standstill_zero_velocity) {
    const std::vector<GroundTruthState>& gt = log.ground_truth;  // outside its span: its nearest end
    const bool moving =
        !gt.empty() &&
        sim::InterpolateGroundTruth(gt, std::clamp(init.t_ns, gt.front().t_ns, gt.back().t_ns))->v_W.norm() > 0.05;
    if (!moving) rest_end = InitialStandstillEnd(log.imu, init.t_ns, config.init);
  }
  int standstill_frames = 0;
  const double nominal_dt = 1.0 / config.imu.rate_hz;
  const double camera_period_s = 1.0 / config.camera.rate_hz;

  // Coalesces consecutive frames of one degraded condition into one event.
  std::map<std::string, std::pair<int64_t, int>> open_condition;
  const auto condition = [&](const std::string& kind, bool active, int64_t t) {
    auto it = open_condition.find(kind);
    if (active) {
      if (it == open_condition.end())
        open_condition[kind] = {t, 1};
      else
        ++it->second.second;
    } else if (it != open_condition.end()) {
      result.events.push_back({kind, it->second.first,
                               std::to_string(it->second.second) + " frame(s) from " +
                                   Seconds(it->second.first - init.t_ns) + ", recovered at " + Seconds(t - init.t_ns)});
      open_condition.erase(it);
    }
  };

  size_t i0 = 0;
  while (i0 < log.imu.size() && log.imu[i0].t_ns < init.t_ns) ++i0;
  size_t fi = 0;
  while (fi < frames.size() && frames[fi].t_ns <= init.t_ns) ++fi;
  int64_t cur = init.t_ns;
  int64_t last_frame_t = -1;
  double cycle_seconds = 0;

  std::vector<PropagationStep> steps_taken;  // kept for the IMU-rate output of a smoother
  const auto check_finite = [&](int64_t t) {
    const StateEstimate c = estimator.Current();
    if (!c.x.ToAmbient().allFinite() || !c.P.allFinite())
      throw EstimatorError(estimator.Name() + " produced a non-finite state at " + Seconds(t - init.t_ns) +
                           " into the log; stopping rather than emitting NaN");
  };
  // Propagates from cur to target inside the IMU interval [t0, t1] of samples u0, u1, in
  // steps no longer than the nominal period (an IMU gap up to imu.max_bridged_gap_s is
  // bridged step by step; the loop below never hands a longer interval).
  const auto propagate_to = [&](const BodyImu<double>& u0, const BodyImu<double>& u1, int64_t t0, int64_t t1,
                                int64_t target) {
    const int64_t span = target - cur;
    if (span <= 0) return;
    const double dt = span * kNsToS;
    const int steps = std::max(1, static_cast<int>(std::ceil(dt / nominal_dt - 1e-6)));
    const double step_ns = static_cast<double>(span) / steps;
    for (int s = 0; s < steps; ++s) {
      const double a = static_cast<double>(cur) + s * step_ns;
      const BodyImu<double> u = InterpolateInput(u0, u1, t0, t1, a, a + step_ns);
      estimator.Propagate(u, dt / steps);
      if (options.output_imu_rate)
        steps_taken.push_back({u, dt / steps, s + 1 == steps ? target : cur + std::llround((s + 1) * step_ns)});
    }
    cur = target;
  };

  for (size_t i = i0; i + 1 < log.imu.size(); ++i) {
    const int64_t t_b = log.imu[i + 1].t_ns;
    if (t_b > t_end) break;
    const auto step0 = Clock::now();
    const BodyImu<double> u = ToBody(log.imu[i], R_B_I);
    const BodyImu<double> u_next = ToBody(log.imu[i + 1], R_B_I);
    const double gap = (t_b - log.imu[i].t_ns) * kNsToS;
    if (gap > config.imu.max_bridged_gap_s) {
      // Too long to integrate through: the state after it would be a guess. The run ends
      // at the gap with the estimates so far.
      const size_t images_left = frames.size() - fi;
      const std::string detail =
          "no IMU for " + io::FormatDouble(gap) + " s from " + Seconds(log.imu[i].t_ns - init.t_ns) +
          ", longer than imu.max_bridged_gap_s = " + io::FormatDouble(config.imu.max_bridged_gap_s) +
          " s: not bridged; the run ends here (" + std::to_string(log.imu.size() - i - 1) + " IMU samples and " +
          std::to_string(images_left) + " images after the gap are not used)";
      result.events.push_back({"imu_gap", log.imu[i].t_ns, detail});
      result.warnings.push_back(detail);
      break;
    }
    if (gap > config.imu.max_gap_s) {
      result.events.push_back({"imu_gap", log.imu[i].t_ns,
                               "no IMU for " + std::to_string(gap) + " s from " + Seconds(log.imu[i].t_ns - init.t_ns) +
                                   "; bridged by interpolating between the samples either side"});
    }
    bool imu_updated = false;
    double frame_seconds_in_step = 0;
    while (fi < frames.size() && frames[fi].t_ns <= t_b) {
      const TimelineFrame& fr = frames[fi++];
      propagate_to(u, u_next, log.imu[i].t_ns, t_b, fr.t_ns);
      if (fr.t_ns == t_b) {
        estimator.UpdateImu(u_next);
        imu_updated = true;
      }
      const auto f0 = Clock::now();
      if (last_frame_t >= 0 && (fr.t_ns - last_frame_t) * kNsToS > 1.5 * camera_period_s) {
        result.events.push_back({"dropped_image", fr.t_ns,
                                 "no image for " + std::to_string((fr.t_ns - last_frame_t) * kNsToS) + " s before " +
                                     Seconds(fr.t_ns - init.t_ns)});
      }
      last_frame_t = fr.t_ns;
      if (fr.t_ns < rest_end) {
        estimator.UpdateStandstill(config.init.standstill_sigma_v);
        ++standstill_frames;
      }
      const std::vector<FeatureObservation>* obs = fr.obs;
      std::vector<FeatureObservation> tracked;
      if (options.observations && fr.image) {
        const std::vector<FeaturePrediction> predictions = estimator.PredictFeatures();
        const int min_tracked = estimator.MinTracked().value_or(config.features.min_tracked);
        const int wanted = std::max(0, min_tracked - static_cast<int>(predictions.size()));
        tracked = options.observations->Observe(fr.t_ns, *fr.image, predictions, wanted);
        obs = &tracked;
      }
      const FrameReport rep = estimator.UpdateFrame(fr.t_ns, *obs);
      check_finite(fr.t_ns);
      condition("no_features", obs->empty(), fr.t_ns);
      condition("all_outliers", rep.all_outliers, fr.t_ns);
      const double frame_s = std::chrono::duration<double>(Clock::now() - f0).count();
      frame_seconds_in_step += frame_s;
      cycle_seconds += frame_s;
      result.frame_seconds.push_back(cycle_seconds);
      cycle_seconds = 0;
      result.reports.push_back(rep);
      result.frames.push_back(estimator.Current());
      if (options.progress) {
        const double span = static_cast<double>(log.imu.back().t_ns - init.t_ns);
        options.progress(span > 0 ? (fr.t_ns - init.t_ns) / span : 1.0, (fr.t_ns - init.t_ns) * kNsToS);
      }
    }
    propagate_to(u, u_next, log.imu[i].t_ns, t_b, t_b);
    if (!imu_updated) estimator.UpdateImu(u_next);
    // IMU work of this step only: the image updates inside it are timed on their own.
    const double step_s = std::chrono::duration<double>(Clock::now() - step0).count() - frame_seconds_in_step;
    result.imu_seconds.push_back(step_s);
    cycle_seconds += step_s;
    if (options.output_imu_rate) {
      check_finite(t_b);
      // A smoother's current state is its newest node's, older than t_b between nodes;
      // its IMU-rate output is dead-reckoned from the smoothed nodes once the run ends.
      StateEstimate at = estimator.Current();
      at.t_ns = t_b;
      result.imu_rate.push_back(at);
    }
  }
  if (standstill_frames > 0) {
    result.events.push_back({"standstill", init.t_ns,
                             "at rest until " + Seconds(rest_end - init.t_ns) + ": zero-velocity updates at " +
                                 std::to_string(standstill_frames) + " image(s)"});
  }
  for (const auto& [kind, open] : open_condition)
    result.events.push_back({kind, open.first,
                             std::to_string(open.second) + " frame(s) from " + Seconds(open.first - init.t_ns) +
                                 " until the end of the log"});
  estimator.Finish();
  const std::vector<StateEstimate> smoothed = estimator.Smoothed();
  if (!smoothed.empty()) {
    result.online = std::move(result.frames);
    result.frames = smoothed;
    if (options.output_imu_rate)
      result.imu_rate =
          DeadReckonFromSmoothed(smoothed, steps_taken, result.imu_rate, ProcessModelParams::FromConfig(config));
  }
  result.estimator_counters = estimator.Counters();
  result.log_seconds = (cur - init.t_ns) * kNsToS;
  result.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  return result;
}

Trajectory ToImuTrajectory(const std::vector<StateEstimate>& estimates, const Config& config) {
  Trajectory traj;
  const Eigen::Quaterniond q_B_I = config.imu.q_B_I.normalized();
  for (const auto& e : estimates) {
    const PoseWI pose = ImuPose(e.x, q_B_I);
    TrajectoryPose p;
    p.t_s = e.t_ns * kNsToS;
    p.p = pose.p_W_I;
    p.q = pose.q_W_I;
    traj.poses.push_back(p);
  }
  return traj;
}

json::Value Summary(const RunResult& r, const FlightLog& log) {
  json::Value s = json::Value::object();
  s["estimator"] = r.estimator;
  s["log"] = log.root.string();
  json::Value counts = json::Value::object();
  counts["imu_samples"] = static_cast<int64_t>(r.imu_seconds.size());  // used (--duration may cut the log)
  counts["imu_samples_in_log"] = static_cast<int64_t>(log.imu.size());
  counts["frames"] = static_cast<int64_t>(r.frames.size());
  FrameReport tot;
  int vision_updates = 0;
  for (const auto& rep : r.reports) {
    tot.matched += rep.matched;
    tot.inliers += rep.inliers;
    tot.rejected_gate += rep.rejected_gate;
    tot.rejected_ransac += rep.rejected_ransac;
    tot.behind_camera += rep.behind_camera;
    tot.initialised += rep.initialised;
    tot.deleted += rep.deleted;
    tot.evicted += rep.evicted;
    tot.converted += rep.converted;
    vision_updates += rep.vision_update ? 1 : 0;
  }
  counts["frames_with_vision_update"] = static_cast<int64_t>(vision_updates);
  counts["observations_matched"] = static_cast<int64_t>(tot.matched);
  counts["observations_used"] = static_cast<int64_t>(tot.inliers);
  counts["rejected_chi2_gate"] = static_cast<int64_t>(tot.rejected_gate);
  counts["rejected_ransac"] = static_cast<int64_t>(tot.rejected_ransac);
  counts["not_projectable"] = static_cast<int64_t>(tot.behind_camera);
  counts["features_initialised"] = static_cast<int64_t>(tot.initialised);
  counts["features_deleted"] = static_cast<int64_t>(tot.deleted);
  counts["features_evicted"] = static_cast<int64_t>(tot.evicted);
  counts["features_converted_to_euclidean"] = static_cast<int64_t>(tot.converted);
  s["counts"] = counts;
  json::Value est_counts = json::Value::object();
  for (const auto& [name, value] : r.estimator_counters) est_counts[name] = value;
  s["estimator_counters"] = est_counts;

  json::Value events_by_kind = json::Value::object();
  std::map<std::string, int64_t> n_by_kind;
  for (const auto& e : r.events) ++n_by_kind[e.kind];
  for (const char* k : {"imu_gap", "dropped_image", "no_features", "all_outliers"})
    events_by_kind[k] = n_by_kind.count(k) ? n_by_kind[k] : int64_t{0};
  s["degraded"] = events_by_kind;
  json::Value events = json::Value::array();
  for (const auto& e : r.events) {
    json::Value ev = json::Value::object();
    ev["kind"] = e.kind;
    ev["t_ns"] = e.t_ns;
    ev["detail"] = e.detail;
    events.push_back(ev);
  }
  s["events"] = events;

  const auto timing = [](const std::vector<double>& v) {
    json::Value t = json::Value::object();
    t["count"] = static_cast<int64_t>(v.size());
    t["median_ms"] = 1e3 * eval::Percentile(v, 0.5);
    t["p90_ms"] = 1e3 * eval::Percentile(v, 0.9);
    t["p99_ms"] = 1e3 * eval::Percentile(v, 0.99);
    t["max_ms"] = 1e3 * eval::Percentile(v, 1.0);
    return t;
  };
  json::Value t = json::Value::object();
  t["per_image"] = timing(r.frame_seconds);
  t["per_imu_sample"] = timing(r.imu_seconds);
  t["log_seconds"] = r.log_seconds;
  t["wall_seconds"] = r.wall_seconds;
  t["realtime_factor"] = r.wall_seconds > 0 ? r.log_seconds / r.wall_seconds : 0.0;
  s["timing"] = t;
  json::Value w = json::Value::array();
  for (const auto& x : r.warnings) w.push_back(x);
  s["warnings"] = w;
  return s;
}

void WriteRunFolder(const RunResult& result, const FlightLog& log, const Config& config,
                    const std::filesystem::path& out_dir,
                    const std::vector<std::pair<std::string, std::string>>& extra_files) {
  io::OutputFolder out(out_dir, "run", {log.root, config.source_file});
  const std::filesystem::path& dir = out.staging();
  const std::vector<StateEstimate>& est = result.imu_rate.empty() ? result.frames : result.imu_rate;
  WriteTrajectoryTum(ToImuTrajectory(est, config), dir / "trajectory.tum");
  if (!result.online.empty()) WriteTrajectoryTum(ToImuTrajectory(result.online, config), dir / "trajectory_online.tum");

  std::ostringstream st;
  st << "#t_ns,p_W_B_x,p_W_B_y,p_W_B_z,v_B_x,v_B_y,v_B_z,q_W_B_w,q_W_B_x,q_W_B_y,q_W_B_z,"
        "w_B_x,w_B_y,w_B_z,b_g_x,b_g_y,b_g_z,b_a_x,b_a_y,b_a_z";
  for (const char* b : {"p", "v", "theta", "w", "bg", "ba"})
    for (const char* a : {"x", "y", "z"}) st << ",var_" << b << "_" << a;
  st << "\n";
  for (const auto& e : result.frames) {
    st << e.t_ns;
    const AmbientVector<double> a = e.x.ToAmbient();
    for (int k = 0; k < Ambient::kDim; ++k) st << "," << io::FormatDouble(a[k]);
    for (int k = 0; k < Tangent::kDim; ++k) st << "," << io::FormatDouble(e.P(k, k));
    st << "\n";
  }
  io::WriteFileAtomic(dir / "states.csv", st.str());

  std::ostringstream tm;
  tm << "#kind,index,seconds\n";
  for (size_t k = 0; k < result.frame_seconds.size(); ++k)
    tm << "image," << k << "," << io::FormatDouble(result.frame_seconds[k]) << "\n";
  for (size_t k = 0; k < result.imu_seconds.size(); ++k)
    tm << "imu," << k << "," << io::FormatDouble(result.imu_seconds[k]) << "\n";
  io::WriteFileAtomic(dir / "timing.csv", tm.str());
  json::WriteFile(Summary(result, log), dir / "summary.json");
  WriteConfig(config, dir / "config.yaml");
  for (const auto& [name, text] : extra_files) io::WriteFileAtomic(dir / name, text);
  out.Commit();
}

}  // namespace vif
