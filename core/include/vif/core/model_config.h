#pragma once
/// \file
/// The parts of the run configuration the process model is made of: the model's kind
/// and parameters (ModelConfig, YAML `model`) and the IMU (ImuConfig, YAML `imu`).
/// Their initialisers are the shipped defaults, which ProcessModelParams{} takes too.
/// config.h gathers them with the rest of the run configuration.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace vif {

/// Which process model the estimators use. YAML: `drag` | `strapdown` | `constvel`.
enum class ProcessModelKind {
  kDrag,       ///< the paper's rotor-drag model (eq. 1); accel x/y are measurements
  kStrapdown,  ///< classic IMU strapdown: the full accelerometer is an input
  kConstVel,   ///< vision-only constant-velocity model (the paper's failing baseline)
};

/// Every ProcessModelKind, in the order the valid names are listed in messages.
inline constexpr ProcessModelKind kProcessModelKinds[] = {ProcessModelKind::kDrag, ProcessModelKind::kStrapdown,
                                                          ProcessModelKind::kConstVel};

/// `drag`, `strapdown` or `constvel`.
std::string ToString(ProcessModelKind kind);

/// Inverse of ToString. \throws InputError (no file) naming the valid values.
ProcessModelKind ParseProcessModelKind(const std::string& name);

/// The IMU (defaults: ADIS16448 as in the EuRoC VI-Sensor, 200 Hz).
struct ImuConfig {
  double rate_hz = 200.0;               ///< nominal sample rate (Hz)
  double gyro_noise_density = 2.0e-4;   ///< gyro white noise (rad/s/√Hz)
  double gyro_random_walk = 2.0e-5;     ///< gyro bias random walk (rad/s²/√Hz)
  double accel_noise_density = 2.0e-3;  ///< accelerometer white noise (m/s²/√Hz)
  double accel_random_walk = 3.0e-3;    ///< accelerometer bias random walk (m/s³/√Hz)
  /// Rotation from the IMU frame I to the thrust-aligned body frame B,
  /// \f$ x_B = R(q_{BI})\, x_I \f$. YAML: `R_B_I` (row-major) or `q_B_I` (wxyz).
  Eigen::Quaterniond q_B_I = Eigen::Quaterniond::Identity();
  double max_gap_s = 0.02;  ///< a larger gap between consecutive samples is an IMU gap (s)
  /// A gap up to this long is bridged by interpolating the samples either side; a longer
  /// one ends the run there, reported as an IMU gap (s, >= max_gap_s).
  double max_bridged_gap_s = 1.0;
};

/// Process and inertial measurement models (models.md, eq. 1, 5, 6).
struct ModelConfig {
  ProcessModelKind kind = ProcessModelKind::kDrag;  ///< YAML: `drag` | `strapdown` | `constvel`
  double k1 = 0.3;                                  ///< rotor-drag coefficient (1/s)
  double gravity = 9.81;                            ///< |g| (m/s²), g_E = [0, 0, -gravity]
  double drag_accel_density = 0.0015;               ///< η_vx, η_vy: uncertainty of v̇_xy (m/s²/√Hz)
  double angular_accel_density = 1.0;               ///< η_ω: random walk of ω (rad/s²/√Hz)
  double position_integration_density = 1e-4;       ///< process noise on ṗ (m/√s)
  double attitude_integration_density = 5e-5;       ///< process noise on q̇ (rad/√s)
  double accel_xy_sigma = 0.028;                    ///< σ of the accel-drag measurement h_a per sample (m/s²)
  double constvel_accel_density = 2.0;              ///< acceleration noise of the const-velocity model (m/s²/√Hz)
};

}  // namespace vif
