#pragma once
/// \file
/// The flight simulator: flies a quadrotor (quadrotor.h) along a reference
/// (reference.h), samples a noisy IMU and a camera observing landmarks on the
/// walls, floor and ceiling of a room, and returns everything as a FlightLog
/// (ASL layout) with ground truth.
///
/// Three modes:
/// - `sim.trajectory: aggressive`: the built-in aggressive indoor flight in a
///   `sim.room_size_m` box centred on the start position (W origin and heading =
///   body at start, hovering still for 1.5 s, then flying).
/// - `sim.trajectory: replay`: a recorded trajectory (`sim.replay_file`, TUM or ASL,
///   poses of the IMU frame I) is fitted by a smoothing quintic spline that the
///   controller tracks; W is the recording's world frame.
/// - from a real log (SimulationRequest::from_log): the real IMU and ground truth are
///   kept exactly; only the vision (landmarks, camera stamps, features) is synthetic,
///   rendered from the ground-truth poses interpolated at the camera stamps.
///
/// Sensors. The IMU frame I is related to B by `imu.q_B_I` (same origin).
/// With dt = 1 / imu.rate_hz and n ~ N(0, I):
/// \f$ \tilde a_I = R_{IB} (c\,e_3 + f_B) + b_a + \sigma_a/\sqrt{dt}\, n + \sigma_{va} n \f$,
/// \f$ \tilde\omega_I = R_{IB}\,\omega_B + b_g + \sigma_g/\sqrt{dt}\, n + \sigma_{vg} n \f$,
/// \f$ b_{k+1} = b_k + \sigma_{rw}\sqrt{dt}\, n \f$, starting from `sim.initial_*_bias`
/// (σ_a, σ_g the white-noise densities, σ_rw the random walks of `imu`, σ_v* the
/// `sim.vibration_*_std`). Samples are the integrator state at the IMU stamps exactly.
/// Camera stamps are every N-th IMU stamp, N = round(imu rate / camera rate), so the
/// effective camera rate (written to the effective config) is imu rate / N.
/// A feature is every landmark with \f$ h_C = R_{WC}^T (X - p_{WC}) \f$ in front of the
/// camera, \f$ |h_C| \le \f$ `sim.max_landmark_range_m`, projecting (camera.h) inside the
/// image, plus N(0, pixel_noise_px²) per axis; a fraction `sim.outlier_fraction` of them
/// is replaced by a uniformly random pixel. Feature id = landmark id.
///
/// Determinism: every random stream (landmarks, IMU noise, pixel noise) is its own
/// std::mt19937_64 seeded from (`sim.seed`, stream id), so the same config gives
/// byte-identical output.

#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/io/log_types.h"
#include "vif/sim/reference.h"

namespace vif::sim {

/// What to simulate beyond the config.
struct SimulationRequest {
  /// A real ASL log: keep its IMU and ground truth, add synthetic vision only.
  std::optional<std::filesystem::path> from_log;
  /// Timestamp of the first sample of an aggressive flight (ns). Replays start at
  /// the recording's first pose (rounded to µs); logs keep their own stamps.
  int64_t start_time_ns = 0;
};

/// What the flight looked like (dynamics fields are 0 for from-log runs).
struct SimulationStats {
  double duration_s = 0;
  double max_accel_g = 0;           ///< max |v̇_W| / 9.81 (kinematic acceleration)
  double max_specific_force_g = 0;  ///< max |c e3 + f_B| / 9.81 (what the accelerometer feels)
  double max_rate_deg_s = 0;        ///< max |ω_B| (deg/s)
  double max_speed_m_s = 0;         ///< max |v_W| (m/s)
  double max_tracking_error_m = 0;  ///< max |p_ref − p| (m)
  double min_camera_margin_m = 0;   ///< smallest distance of the camera centre to a room face (m)
  double replay_fit_rms_m = 0;      ///< RMS of the spline fit to the replayed poses (m)
  Box room;                         ///< the box the landmarks are on (W, m)
  size_t imu_samples = 0;
  size_t images = 0;
  size_t landmarks = 0;
  double mean_features_per_image = 0;
  size_t min_features_per_image = 0;
};

/// A finished simulation: the log, the effective config that produced it, statistics.
struct Simulation {
  FlightLog log;
  Config config;  ///< the effective config (camera.rate_hz = effective rate)
  SimulationStats stats;
  /// For from-log runs: the source log folder (its imu0/sensor.yaml is copied).
  std::optional<std::filesystem::path> source_log;
};

/// Runs the simulation described by `config.sim` and `request`.
/// \throws ConfigError for inconsistent rates or unknown trajectory kinds,
/// \throws InputError for unreadable replay files or logs (file, line, what).
Simulation Simulate(const Config& config, const SimulationRequest& request = {});

/// Writes `sim` as an ASL folder at `out_dir`: mav0/{imu0, cam0, features0,
/// state_groundtruth_estimate0, landmarks0}/data.csv, EuRoC-style imu0/sensor.yaml and
/// cam0/sensor.yaml, and the effective config as sim_config.yaml, all or nothing, as an
/// output folder of kind "simulate" (io::OutputFolder): an existing `out_dir` is replaced
/// only when it is empty or a previous simulation, never when it holds or lies inside an
/// input (the config file, the replay file, the --from-log source, or `more_inputs`).
/// `also`, when given, writes more into the folder before it is put in place (the
/// rendered images); its failure leaves `out_dir` as it was.
/// \throws InputError when the rule refuses `out_dir` or writing fails.
void WriteSimulation(const Simulation& sim, const std::filesystem::path& out_dir,
                     const std::vector<std::filesystem::path>& more_inputs = {},
                     const std::function<void(const std::filesystem::path& dir)>& also = {});

/// Landmarks uniformly at random on the six faces of `room`, round(density · area)
/// per face, ids from 0 in order floor, ceiling, x-min, x-max, y-min, y-max walls.
std::vector<Landmark> GenerateLandmarks(const Box& room, double density_per_m2, std::mt19937_64& rng);

/// A camera pose in W: optical centre `p_W_C` (m) and rotation `q_W_C` (C to W).
struct CameraPose {
  Eigen::Vector3d p_W_C = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_W_C = Eigen::Quaterniond::Identity();
};

/// The camera pose of body pose (p_W_B, q_W_B): \f$ p_{WC} = p_{WB} + R_{WB} p_{BC} \f$,
/// \f$ R_{WC} = R_{WB} R_{BC} \f$.
CameraPose CameraPoseOf(const CameraConfig& camera, const Eigen::Vector3d& p_W_B, const Eigen::Quaterniond& q_W_B);

/// The observations of one image taken at `pose` (see the file comment); ordered by id.
FeatureFrame ObserveLandmarks(const CameraConfig& camera, const SimConfig& sim, const CameraPose& pose,
                              const std::vector<Landmark>& landmarks, int64_t t_ns, std::mt19937_64& rng);

/// Ground truth at `t_ns` by linear interpolation of position, velocity and biases and
/// slerp of the orientation between the bracketing states; std::nullopt outside them.
/// `gt` must be sorted by time.
std::optional<GroundTruthState> InterpolateGroundTruth(const std::vector<GroundTruthState>& gt, int64_t t_ns);

/// The box around `positions` grown by `horizontal_m` in x and y and `vertical_m` in z.
Box RoomAround(const std::vector<Eigen::Vector3d>& positions, double horizontal_m, double vertical_m);

/// EuRoC-style imu0/sensor.yaml text for `imu` (T_BS = identity: EuRoC's body is the IMU).
std::string ImuSensorYaml(const ImuConfig& imu);

/// EuRoC-style cam0/sensor.yaml text: pinhole intrinsics, distortion and
/// \f$ T_{BS} = T_{IC} \f$ (R_IC = R_IB R_BC, p_IC = R_IB p_BC), readable by ReadCameraSensorYaml.
std::string CameraSensorYaml(const CameraConfig& camera, const ImuConfig& imu);

}  // namespace vif::sim
