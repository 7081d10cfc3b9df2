#include "vif/sim/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "vif/core/camera.h"
#include "vif/core/error.h"
#include "vif/io/csv.h"
#include "vif/io/euroc.h"
#include "vif/io/output_folder.h"
#include "vif/io/trajectory_io.h"
#include "vif/sim/quadrotor.h"

namespace vif::sim {
namespace {

namespace fs = std::filesystem;

/// Independent random streams, one per purpose, so that e.g. a different landmark
/// density does not change the IMU noise.
enum class Stream : uint32_t { kLandmarks = 1, kImu = 2, kPixels = 3 };

std::mt19937_64 MakeStream(uint64_t seed, Stream stream) {
  std::seed_seq seq{static_cast<uint32_t>(seed & 0xffffffffu), static_cast<uint32_t>(seed >> 32),
                    static_cast<uint32_t>(stream)};
  return std::mt19937_64(seq);
}

/// Three standard normal draws, x then y then z.
Eigen::Vector3d Gauss3(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const double x = n(rng);
  const double y = n(rng);
  const double z = n(rng);
  return {x, y, z};
}

/// Margins of the room grown around a recorded flight (m).
constexpr double kReplayRoomHorizontalMargin = 2.0;
constexpr double kReplayRoomVerticalMargin = 1.0;

/// Integer-nanosecond periods of the integrator, the IMU and the camera.
struct Timing {
  int64_t step_ns = 0;
  int64_t imu_period_ns = 0;
  int64_t substeps = 0;       ///< integration steps per IMU period
  int64_t camera_stride = 0;  ///< IMU samples per camera frame
};

/// Checks the config (its own validation plus the simulator's rate rules) and derives
/// the timing. \throws ConfigError with every problem.
Timing CheckAndTime(const Config& config) {
  const std::string file = config.source_file.empty() ? std::string("<config>") : config.source_file.string();
  std::vector<ConfigIssue> issues = ValidateConfig(config, file);
  Timing t;
  if (issues.empty()) {
    t.step_ns = std::llround(1e9 / config.sim.integration_rate_hz);
    t.imu_period_ns = std::llround(1e9 / config.imu.rate_hz);
    if (t.step_ns <= 0 || t.imu_period_ns < t.step_ns || t.imu_period_ns % t.step_ns != 0)
      issues.push_back({file, "sim.integration_rate_hz",
                        "must be a multiple of imu.rate_hz with integer-ns periods (got " +
                            io::FormatDouble(config.sim.integration_rate_hz) + " Hz for a " +
                            io::FormatDouble(config.imu.rate_hz) + " Hz IMU)"});
    else
      t.substeps = t.imu_period_ns / t.step_ns;
    t.camera_stride = std::max<int64_t>(1, std::llround(config.imu.rate_hz / config.camera.rate_hz));
    if (config.sim.trajectory != "aggressive" && config.sim.trajectory != "replay")
      issues.push_back(
          {file, "sim.trajectory", "unknown trajectory '" + config.sim.trajectory + "' (aggressive or replay)"});
    if (config.sim.trajectory == "replay" && config.sim.replay_file.empty())
      issues.push_back({file, "sim.replay_file", "a replay needs a trajectory file"});
  }
  if (!issues.empty()) throw ConfigError(std::move(issues));
  return t;
}

/// The effective config: camera rate snapped to the IMU stamps, duration as flown.
Config EffectiveConfig(const Config& config, const Timing& timing, double duration_s) {
  Config out = config;
  out.camera.rate_hz = config.imu.rate_hz / static_cast<double>(timing.camera_stride);
  out.sim.duration_s = duration_s;
  return out;
}

/// Feature statistics over all images.
void CountFeatures(const std::vector<FeatureFrame>& frames, SimulationStats* stats) {
  size_t total = 0;
  stats->min_features_per_image = frames.empty() ? 0 : std::numeric_limits<size_t>::max();
  for (const FeatureFrame& f : frames) {
    total += f.observations.size();
    stats->min_features_per_image = std::min(stats->min_features_per_image, f.observations.size());
  }
  stats->mean_features_per_image =
      frames.empty() ? 0.0 : static_cast<double>(total) / static_cast<double>(frames.size());
}

/// Renders the images at `stamps` (camera poses given) into `log`.
void AddVision(const Config& config, const Box& room, const std::vector<int64_t>& stamps,
               const std::vector<CameraPose>& poses, FlightLog* log, SimulationStats* stats) {
  std::mt19937_64 landmark_rng = MakeStream(config.sim.seed, Stream::kLandmarks);
  std::mt19937_64 pixel_rng = MakeStream(config.sim.seed, Stream::kPixels);
  log->landmarks = GenerateLandmarks(room, config.sim.landmark_density_per_m2, landmark_rng);
  log->images.clear();
  log->features.clear();
  for (size_t i = 0; i < stamps.size(); ++i) {
    log->images.push_back({stamps[i], std::to_string(stamps[i]) + ".png"});
    log->features.push_back(
        ObserveLandmarks(config.camera, config.sim, poses[i], log->landmarks, stamps[i], pixel_rng));
  }
  stats->room = room;
  stats->images = stamps.size();
  stats->landmarks = log->landmarks.size();
  CountFeatures(log->features, stats);
}

/// The synthetic flight (aggressive or replay): dynamics, IMU, ground truth, vision.
Simulation Fly(const Config& config, const Timing& timing, const Reference& ref, const Box& room, int64_t start_ns,
               double duration_s) {
  const double k1 = config.sim.k1;
  const GeometricController controller(ref, k1);
  const Eigen::Quaterniond q_I_B = config.imu.q_B_I.conjugate();
  const double dt_imu = static_cast<double>(timing.imu_period_ns) * 1e-9;
  const double dt_step = static_cast<double>(timing.step_ns) * 1e-9;
  const double sqrt_dt = std::sqrt(dt_imu);
  const ImuConfig& imu = config.imu;
  const SimConfig& sc = config.sim;

  const int64_t n_imu =
      static_cast<int64_t>(std::floor(duration_s * 1e9 / static_cast<double>(timing.imu_period_ns))) + 1;
  Simulation sim;
  sim.log.imu.reserve(static_cast<size_t>(n_imu));
  sim.log.ground_truth.reserve(static_cast<size_t>(n_imu));
  SimulationStats& stats = sim.stats;
  stats.min_camera_margin_m = std::numeric_limits<double>::infinity();
  std::vector<int64_t> camera_stamps;
  std::vector<CameraPose> camera_poses;

  std::mt19937_64 imu_rng = MakeStream(sc.seed, Stream::kImu);
  Eigen::Vector3d b_g = sc.initial_gyro_bias;
  Eigen::Vector3d b_a = sc.initial_accel_bias;
  RigidBodyState x = StateOnReference(ref, 0.0);

  for (int64_t k = 0; k < n_imu; ++k) {
    for (int64_t s = 0; s < timing.substeps; ++s) {
      const double t_s = static_cast<double>((k * timing.substeps + s) * timing.step_ns) * 1e-9;
      const ControlInput u = controller.Compute(x, t_s);

      const Eigen::Vector3d f_B = SpecificForceB(x, u, k1);
      stats.max_accel_g = std::max(stats.max_accel_g, AccelerationW(x, u, k1).norm() / kGravity);
      stats.max_specific_force_g = std::max(stats.max_specific_force_g, f_B.norm() / kGravity);
      stats.max_rate_deg_s = std::max(stats.max_rate_deg_s, x.w_B.norm() * 180.0 / M_PI);
      stats.max_speed_m_s = std::max(stats.max_speed_m_s, x.v_W.norm());
      stats.max_tracking_error_m = std::max(stats.max_tracking_error_m, (ref.Evaluate(t_s).p_W - x.p_W_B).norm());
      const CameraPose camera = CameraPoseOf(config.camera, x.p_W_B, x.q_W_B);
      stats.min_camera_margin_m = std::min(stats.min_camera_margin_m, room.Margin(camera.p_W_C));

      if (s == 0) {
        const int64_t t_ns = start_ns + k * timing.imu_period_ns;
        ImuSample m;
        m.t_ns = t_ns;
        m.w_I = q_I_B * x.w_B + b_g + imu.gyro_noise_density / sqrt_dt * Gauss3(imu_rng);
        m.w_I += sc.vibration_gyro_std * Gauss3(imu_rng);
        m.a_I = q_I_B * f_B + b_a + imu.accel_noise_density / sqrt_dt * Gauss3(imu_rng);
        m.a_I += sc.vibration_accel_std * Gauss3(imu_rng);
        sim.log.imu.push_back(m);

        GroundTruthState gt;
        gt.t_ns = t_ns;
        gt.p_W_I = x.p_W_B;
        gt.q_W_I = x.q_W_B * config.imu.q_B_I;
        gt.v_W = x.v_W;
        gt.b_g = b_g;
        gt.b_a = b_a;
        sim.log.ground_truth.push_back(gt);

        b_g += imu.gyro_random_walk * sqrt_dt * Gauss3(imu_rng);
        b_a += imu.accel_random_walk * sqrt_dt * Gauss3(imu_rng);

        if (k % timing.camera_stride == 0) {
          camera_stamps.push_back(t_ns);
          camera_poses.push_back(camera);
        }
        if (k == n_imu - 1) break;  // the last sample ends the flight
      }
      x = Rk4Step(x, u, k1, dt_step);
    }
  }
  stats.duration_s = static_cast<double>(n_imu - 1) * dt_imu;
  stats.imu_samples = sim.log.imu.size();
  sim.config = EffectiveConfig(config, timing, stats.duration_s);
  AddVision(sim.config, room, camera_stamps, camera_poses, &sim.log, &stats);
  return sim;
}

Simulation SimulateFromLog(const Config& config, const Timing& timing, const fs::path& root) {
  if (!fs::is_directory(root))
    throw InputError(root.string(), 0, "no such log folder (--from-log wants an ASL folder holding mav0/)");
  LogReadOptions read_options;
  read_options.max_imu_gap_s = config.imu.max_gap_s;
  read_options.limits = config.limits;
  FlightLog real = ReadFlightLog(root, read_options);
  if (real.ground_truth.size() < 2)
    throw InputError((root / "mav0/state_groundtruth_estimate0/data.csv").string(), 0,
                     "synthetic vision from a real log needs its ground truth (at least 2 states)");

  Simulation sim;
  sim.source_log = root;
  sim.log.imu = std::move(real.imu);
  sim.log.ground_truth = std::move(real.ground_truth);
  sim.log.warnings = std::move(real.warnings);
  const std::vector<GroundTruthState>& gt = sim.log.ground_truth;

  std::vector<Eigen::Vector3d> positions;
  positions.reserve(gt.size());
  for (const GroundTruthState& s : gt) positions.push_back(s.p_W_I);
  const Box room = RoomAround(positions, kReplayRoomHorizontalMargin, kReplayRoomVerticalMargin);

  // Camera frames at every N-th IMU stamp inside the ground truth's span.
  const Eigen::Quaterniond q_I_B = config.imu.q_B_I.conjugate();
  std::vector<int64_t> stamps;
  std::vector<CameraPose> poses;
  for (size_t i = 0; i < sim.log.imu.size(); i += static_cast<size_t>(timing.camera_stride)) {
    const int64_t t_ns = sim.log.imu[i].t_ns;
    const std::optional<GroundTruthState> s = InterpolateGroundTruth(gt, t_ns);
    if (!s) continue;
    stamps.push_back(t_ns);
    poses.push_back(CameraPoseOf(config.camera, s->p_W_I, s->q_W_I * q_I_B));
  }
  if (stamps.empty()) throw InputError(root.string(), 0, "the IMU and the ground truth do not overlap in time");

  SimulationStats& stats = sim.stats;
  stats.duration_s = static_cast<double>(sim.log.imu.back().t_ns - sim.log.imu.front().t_ns) * 1e-9;
  stats.imu_samples = sim.log.imu.size();
  sim.config = EffectiveConfig(config, timing, stats.duration_s);
  AddVision(sim.config, room, stamps, poses, &sim.log, &stats);
  return sim;
}

std::string Numbers(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + io::FormatDouble(v[i]);
  return s + "]";
}

std::string TransformYaml(const Eigen::Matrix3d& R, const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << "T_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      const double v = r < 3 ? (c < 3 ? R(r, c) : p(r)) : (c < 3 ? 0.0 : 1.0);
      s << io::FormatDouble(v) << (r == 3 && c == 3 ? "" : ", ");
    }
    if (r < 3) s << "\n         ";
  }
  s << "]\n";
  return s.str();
}

}  // namespace

Simulation Simulate(const Config& config, const SimulationRequest& request) {
  const Timing timing = CheckAndTime(config);
  if (request.from_log) return SimulateFromLog(config, timing, *request.from_log);

  if (config.sim.trajectory == "aggressive") {
    const Eigen::Vector3d half = 0.5 * config.sim.room_size_m;
    const Box room{-half, half};
    const AggressiveIndoorReference ref(room, config.sim.duration_s);
    return Fly(config, timing, ref, room, request.start_time_ns, config.sim.duration_s);
  }
  const std::string file = config.sim.replay_file.string();
  const Trajectory recorded = ReadTrajectory(config.sim.replay_file);
  const SplineReference ref(recorded.poses, config.imu.q_B_I, file);
  std::vector<Eigen::Vector3d> positions;
  for (const TrajectoryPose& p : recorded.poses) positions.push_back(p.p);
  const Box room = RoomAround(positions, kReplayRoomHorizontalMargin, kReplayRoomVerticalMargin);
  const int64_t start_ns = std::llround(recorded.poses.front().t_s * 1e6) * 1000;
  Simulation sim = Fly(config, timing, ref, room, start_ns, std::min(config.sim.duration_s, ref.duration()));
  sim.stats.replay_fit_rms_m = ref.fit_rms_m();
  return sim;
}

void WriteSimulation(const Simulation& sim, const fs::path& out_dir, const std::vector<fs::path>& more_inputs,
                     const std::function<void(const fs::path& dir)>& also) {
  std::vector<fs::path> inputs = more_inputs;
  inputs.push_back(sim.config.source_file);
  inputs.push_back(sim.config.sim.replay_file);
  if (sim.source_log) inputs.push_back(*sim.source_log);
  io::OutputFolder out(out_dir, "simulate", inputs);
  const fs::path& dir = out.staging();
  WriteFlightLog(sim.log, dir);
  const fs::path imu_yaml = dir / "mav0/imu0/sensor.yaml";
  const fs::path source_imu_yaml = sim.source_log ? *sim.source_log / "mav0/imu0/sensor.yaml" : fs::path();
  if (!source_imu_yaml.empty() && fs::exists(source_imu_yaml))
    io::WriteFileAtomic(imu_yaml, io::ReadTextFile(source_imu_yaml));
  else
    io::WriteFileAtomic(imu_yaml, ImuSensorYaml(sim.config.imu));
  std::error_code ec;
  fs::create_directories(dir / "mav0/cam0", ec);  // a log without images has no cam0 yet
  io::WriteFileAtomic(dir / "mav0/cam0/sensor.yaml", CameraSensorYaml(sim.config.camera, sim.config.imu));
  WriteConfig(sim.config, dir / "sim_config.yaml");
  if (also) also(dir);
  out.Commit();
}

std::vector<Landmark> GenerateLandmarks(const Box& room, double density_per_m2, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d lo = room.min_W, size = room.size();
  std::vector<Landmark> out;
  // Each face: the fixed axis, its value, and the two free axes.
  struct Face {
    int fixed;
    double value;
  };
  const Face faces[] = {{2, lo.z()},         {2, room.max_W.z()}, {0, lo.x()},
                        {0, room.max_W.x()}, {1, lo.y()},         {1, room.max_W.y()}};
  for (const Face& f : faces) {
    const int a = (f.fixed + 1) % 3, b = (f.fixed + 2) % 3;
    const auto count = static_cast<int64_t>(std::llround(density_per_m2 * size[a] * size[b]));
    for (int64_t i = 0; i < count; ++i) {
      Landmark l;
      l.id = static_cast<int64_t>(out.size());
      l.p_W[f.fixed] = f.value;
      l.p_W[a] = lo[a] + size[a] * unit(rng);
      l.p_W[b] = lo[b] + size[b] * unit(rng);
      out.push_back(l);
    }
  }
  return out;
}

CameraPose CameraPoseOf(const CameraConfig& camera, const Eigen::Vector3d& p_W_B, const Eigen::Quaterniond& q_W_B) {
  CameraPose c;
  c.p_W_C = p_W_B + q_W_B * camera.p_B_C;
  c.q_W_C = (q_W_B * camera.q_B_C).normalized();
  return c;
}

FeatureFrame ObserveLandmarks(const CameraConfig& camera, const SimConfig& sim, const CameraPose& pose,
                              const std::vector<Landmark>& landmarks, int64_t t_ns, std::mt19937_64& rng) {
  const CameraIntrinsics& cam = camera.intrinsics;
  const Eigen::Matrix3d R_C_W = pose.q_W_C.conjugate().toRotationMatrix();
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  FeatureFrame frame;
  frame.t_ns = t_ns;
  for (const Landmark& l : landmarks) {
    const Eigen::Vector3d h_C = R_C_W * (l.p_W - pose.p_W_C);
    if (h_C.norm() > sim.max_landmark_range_m) continue;
    Eigen::Vector2d uv;
    if (!Project<double>(cam, h_C, &uv) || !cam.InImage(uv.x(), uv.y())) continue;
    // Far outside the lens's field of view a distortion polynomial can fold back into
    // the image; keep only pixels that undistort to the point's own bearing.
    Eigen::Vector2d n;
    const Eigen::Vector2d n_true = h_C.head<2>() / h_C.z();
    if (!Undistort(cam, uv, &n) || (n - n_true).norm() > 1e-6 * (1.0 + n_true.norm())) continue;
    const double du = gauss(rng), dv = gauss(rng);
    const bool outlier = unit(rng) < sim.outlier_fraction;
    if (outlier) {
      uv = Eigen::Vector2d(unit(rng) * (cam.width - 1), unit(rng) * (cam.height - 1));
    } else {
      uv += sim.pixel_noise_px * Eigen::Vector2d(du, dv);
      if (!cam.InImage(uv.x(), uv.y())) continue;
    }
    frame.observations.push_back({l.id, uv});
  }
  return frame;
}

std::optional<GroundTruthState> InterpolateGroundTruth(const std::vector<GroundTruthState>& gt, int64_t t_ns) {
  if (gt.empty() || t_ns < gt.front().t_ns || t_ns > gt.back().t_ns) return std::nullopt;
  const auto after =
      std::lower_bound(gt.begin(), gt.end(), t_ns, [](const GroundTruthState& s, int64_t t) { return s.t_ns < t; });
  if (after->t_ns == t_ns) return *after;
  const GroundTruthState& a = *(after - 1);
  const GroundTruthState& b = *after;
  const double w = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  GroundTruthState s;
  s.t_ns = t_ns;
  s.p_W_I = (1 - w) * a.p_W_I + w * b.p_W_I;
  s.q_W_I = a.q_W_I.slerp(w, b.q_W_I).normalized();
  s.v_W = (1 - w) * a.v_W + w * b.v_W;
  s.b_g = (1 - w) * a.b_g + w * b.b_g;
  s.b_a = (1 - w) * a.b_a + w * b.b_a;
  return s;
}

Box RoomAround(const std::vector<Eigen::Vector3d>& positions, double horizontal_m, double vertical_m) {
  Box box;
  if (positions.empty()) return box;
  box.min_W = box.max_W = positions.front();
  for (const Eigen::Vector3d& p : positions) {
    box.min_W = box.min_W.cwiseMin(p);
    box.max_W = box.max_W.cwiseMax(p);
  }
  const Eigen::Vector3d grow(horizontal_m, horizontal_m, vertical_m);
  box.min_W -= grow;
  box.max_W += grow;
  return box;
}

std::string ImuSensorYaml(const ImuConfig& imu) {
  std::ostringstream s;
  s << "%YAML:1.0\n"
       "# Simulated IMU (vif simulate), EuRoC layout.\n"
       "sensor_type: imu\n"
       "comment: vif simulated IMU\n\n"
       "# Sensor extrinsics wrt. the body-frame (EuRoC's body frame is the IMU).\n"
    << TransformYaml(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero())
    << "rate_hz: " << io::FormatDouble(imu.rate_hz) << "\n\n"
    << "gyroscope_noise_density: " << io::FormatDouble(imu.gyro_noise_density) << "     # [ rad / s / sqrt(Hz) ]\n"
    << "gyroscope_random_walk: " << io::FormatDouble(imu.gyro_random_walk) << "       # [ rad / s^2 / sqrt(Hz) ]\n"
    << "accelerometer_noise_density: " << io::FormatDouble(imu.accel_noise_density) << "  # [ m / s^2 / sqrt(Hz) ]\n"
    << "accelerometer_random_walk: " << io::FormatDouble(imu.accel_random_walk) << "    # [ m / s^3 / sqrt(Hz) ]\n";
  return s.str();
}

std::string CameraSensorYaml(const CameraConfig& camera, const ImuConfig& imu) {
  const CameraIntrinsics& c = camera.intrinsics;
  const Eigen::Matrix3d R_I_B = imu.q_B_I.conjugate().toRotationMatrix();
  const Eigen::Matrix3d R_I_C = R_I_B * camera.q_B_C.toRotationMatrix();
  const Eigen::Vector3d p_I_C = R_I_B * camera.p_B_C;
  std::string distortion = "none";
  if (c.distortion == Distortion::kRadTan) distortion = "radial-tangential";
  if (c.distortion == Distortion::kEquidistant) distortion = "equidistant";
  std::ostringstream s;
  s << "%YAML:1.0\n"
       "# Simulated camera (vif simulate), EuRoC layout; T_BS is the camera pose in the IMU frame.\n"
       "sensor_type: camera\n"
       "comment: vif simulated camera\n\n"
    << TransformYaml(R_I_C, p_I_C) << "\n"
    << "rate_hz: " << io::FormatDouble(camera.rate_hz) << "\n"
    << "resolution: [" << c.width << ", " << c.height << "]\n"
    << "camera_model: pinhole\n"
    << "intrinsics: " << Numbers({c.fx, c.fy, c.cx, c.cy}) << " #fu, fv, cu, cv\n"
    << "distortion_model: " << distortion << "\n"
    << "distortion_coefficients: " << Numbers({c.k[0], c.k[1], c.k[2], c.k[3]}) << "\n";
  return s.str();
}

}  // namespace vif::sim
