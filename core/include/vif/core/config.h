#pragma once
/// \file
/// The run configuration: sensor rig, models, feature management, initialisation,
/// estimator and simulator options, loaded from YAML.
///
/// `Config{}` is the simulated AR.Drone rig (config/ardrone_sim.yaml says the same
/// in YAML): 320x240 front camera with a ~93° lens at 7 Hz, 200 Hz ADIS16448-like IMU
/// with I = B. Every key missing from a file takes the default written here (the
/// field's initialiser); config.cc declares each key once, in a table per section that
/// the reader, the validator and ConfigToYaml share.
///
/// YAML layout: one map per struct (`imu`, `camera`, `model`, `features`, `init`,
/// `ekf`, `smoother`, `frontend`, `sim`, `limits`), keys named like the fields.
/// Rotations are given either as `R_X_Y` (3x3, row-major, 9 numbers) or `q_X_Y` (`[w, x, y, z]`, Hamilton),
/// never both. Vectors are YAML sequences. The intrinsics map is
/// `{width, height, fx, fy, cx, cy, distortion: none|radtan|equidistant, coefficients: [4]}`.
///
/// EuRoC import: `imu.sensor_yaml` and `camera.sensor_yaml` name ASL sensor.yaml files;
/// `$LOG` in them stands for the log folder given to LoadConfig (relative: to the working directory),
/// other relative paths are relative to the config file's folder. Keys given beside `sensor_yaml` override it.
/// EuRoC's body frame is its IMU frame: cam0's `T_BS` is taken as \f$ T_{I C} \f$
/// (composed with imu0's `T_BS` when that is not the identity), then
/// \f$ R_{BC} = R_{BI} R_{IC} \f$, \f$ p_{BC} = R_{BI}\, p_{IC} \f$ (origin of B = origin of I).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <ceres/types.h>

#include "vif/core/camera.h"
#include "vif/core/error.h"
#include "vif/core/model_config.h"
#include "vif/core/robust_loss_kind.h"
#include "vif/io/input_limits.h"

namespace vif {

/// The camera: intrinsics and extrinsics relative to the body frame B.
struct CameraConfig {
  /// Defaults: 320x240, radtan (k1 = -0.03, k2 = 0.002) with fx = fy = 156.7 px, which gives a
  /// horizontal field of view of 2·46.5° = 93° (tan 46.5° = 1.0538 distorts to 1.0213 = 160/156.7).
  CameraIntrinsics intrinsics = DefaultIntrinsics();
  double rate_hz = 7.0;  ///< nominal frame rate (Hz)
  /// Rotation camera C -> body B. Default: front camera, z_C = x_B, x_C = -y_B, y_C = -z_B.
  /// YAML: `R_B_C` (row-major) or `q_B_C` (wxyz).
  Eigen::Quaterniond q_B_C = DefaultFrontCamera();
  Eigen::Vector3d p_B_C{0.08, 0.0, 0.0};  ///< camera optical centre in B (m)
  double pixel_sigma = 0.5;               ///< feature measurement σ per pixel axis (px)

  /// The default intrinsics described above.
  static CameraIntrinsics DefaultIntrinsics() {
    CameraIntrinsics c;
    c.width = 320;
    c.height = 240;
    c.fx = c.fy = 156.7;
    c.cx = 159.5;
    c.cy = 119.5;
    c.distortion = Distortion::kRadTan;
    c.k = {{-0.03, 0.002, 0.0, 0.0}};
    return c;
  }
  /// The default front-camera rotation described above: the columns of R_B_C are
  /// the camera axes in B, x_C = -y_B, y_C = -z_B, z_C = x_B.
  static Eigen::Quaterniond DefaultFrontCamera() {
    Eigen::Matrix3d R_B_C;
    R_B_C << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    return Eigen::Quaterniond(R_B_C);
  }
};

/// Feature management (paper §4) and inverse-depth initialisation.
struct FeatureConfig {
  int min_tracked = 10;              ///< detect new features when fewer are tracked
  int max_in_state = 30;             ///< cap on features in the state (FIFO eviction)
  int max_failed_associations = 5;   ///< delete a feature after this many failed matches
  double mean_depth_m = 2.0;         ///< ρ0 = 1 / mean_depth_m at first sight (m)
  double min_depth_m = 0.8;          ///< σ_ρ chosen so that [min depth, ∞) lies within 2σ (m)
  double linearity_threshold = 0.1;  ///< convert ID -> Euclidean below this linearity index
  bool convert_to_euclidean = true;  ///< allow ID -> Euclidean conversion at all
};

/// Initialisation of the state and its covariance (1σ values).
struct InitConfig {
  bool from_ground_truth = false;     ///< start from the log's ground truth (tests, debugging)
  double static_window_s = 1.0;       ///< length of the static window for bias/attitude init (s)
  double static_max_gyro_std = 0.05;  ///< largest gyro std per axis to call a window static (rad/s)
  double static_max_accel_std = 0.5;  ///< largest accel std per axis to call a window static (m/s²)
  /// Zero-velocity updates at each image while the log's initial standstill lasts
  /// (pipeline/standstill.h): a log that starts at rest stays at rest until the window
  /// means of accel or gyro leave their starting values by these margins. For logs that
  /// start on the ground (EuRoC); off by default, as the simulator's flight starts hovering.
  bool standstill_zero_velocity = false;
  double standstill_window_s = 0.2;           ///< averaging window (s)
  double standstill_max_accel_change = 0.25;  ///< m/s²
  double standstill_max_gyro_change = 0.03;   ///< rad/s
  double standstill_sigma_v = 0.01;           ///< σ of the zero-velocity measurement per axis (m/s)
  double sigma_p = 0.01;                      ///< position (m)
  double sigma_v = 0.1;                       ///< body velocity (m/s)
  double sigma_roll_pitch_deg = 2.0;          ///< roll and pitch (deg)
  double sigma_yaw_deg = 0.1;                 ///< yaw (deg); E's heading is the start heading
  double sigma_w = 0.05;                      ///< angular velocity (rad/s)
  double sigma_bg = 0.01;                     ///< gyro bias (rad/s)
  double sigma_ba = 0.1;                      ///< accelerometer bias (m/s²)
};

/// EKF options.
struct EkfConfig {
  double chi2_probability = 0.999;  ///< Mahalanobis gate probability, in (0, 1)
  bool ransac = true;               ///< 1-point RANSAC on feature updates
  int ransac_iterations = 20;
  double ransac_threshold_px = 2.0;  ///< inlier threshold (px)
  uint64_t seed = 1;                 ///< RANSAC random seed
  bool output_imu_rate = false;      ///< write a pose per IMU sample, not per image
};

/// How the image front end associates features. YAML: `patch` | `orb`.
enum class FrontendMatcher {
  kPatch,  ///< patch descriptors found by active search inside the predicted ellipse
  kOrb,    ///< ORB descriptors matched without a motion prior
};

/// Every FrontendMatcher, in the order the valid names are listed in messages.
inline constexpr FrontendMatcher kFrontendMatchers[] = {FrontendMatcher::kPatch, FrontendMatcher::kOrb};

/// `patch` or `orb`.
std::string ToString(FrontendMatcher matcher);

/// Inverse of ToString. \throws InputError (no file) naming the valid values.
FrontendMatcher ParseFrontendMatcher(const std::string& name);

/// Sliding-window smoother options.
struct SmootherConfig {
  int window_frames = 10;  ///< camera frames in the window (>= 1)
  /// Keyframes: the window holds the `recent_frames` newest frames and, before them,
  /// keyframes only. A frame is a keyframe when it must start new features (fewer than
  /// `min_tracked` matched), when its features moved `keyframe_parallax_px` on average
  /// since the last keyframe, or `keyframe_max_interval_s` after it. Any other frame is
  /// dropped once it is no longer recent: its vision residuals go, and its IMU intervals
  /// and readings are joined into one interval between its neighbours (nothing of the
  /// IMU is lost). false: the window holds consecutive frames.
  bool keyframes = false;
  int recent_frames = 3;                 ///< newest frames kept whether keyframes or not (>= 1)
  double keyframe_parallax_px = 10.0;    ///< mean pixel motion since the last keyframe that makes one
  double keyframe_max_interval_s = 1.0;  ///< a keyframe at least this often (s)
  /// The window first marginalises once it holds max(window_frames, startup_frames) image
  /// nodes, so the initial estimate's errors are corrected over that many frames before any
  /// linearisation point is frozen into a prior (>= 0).
  int startup_frames = 20;
  int state_stride = 0;  ///< also keep every n-th IMU state between frames; 0: states at frames only
  /// The window's linear solver, YAML in Ceres' spelling: `DENSE_SCHUR` | `SPARSE_NORMAL_CHOLESKY` | `SPARSE_SCHUR`.
  ceres::LinearSolverType linear_solver = ceres::DENSE_SCHUR;
  /// The full batch's linear solver, one of the same three.
  ceres::LinearSolverType batch_linear_solver = ceres::SPARSE_NORMAL_CHOLESKY;
  /// A safety cap on each window solve's iterations; the stopping rule below ends them.
  /// A solve cut off before it converged is not caught up by the next image's: each goes on
  /// from where the last stopped, and the drift is frozen into the prior (summary.json
  /// counts `solves_at_iteration_cap`).
  int max_iterations = 50;
  /// Stop when an iteration lowers the cost by less than this fraction (Ceres'
  /// function_tolerance); the iteration cap still applies. No wall-time cap.
  double function_tolerance = 1e-5;
  int batch_max_iterations = 50;           ///< the full batch's final solve
  double batch_function_tolerance = 1e-6;  ///< ... and its stopping rule
  /// The window's solves before its first marginalisation (nothing is frozen yet, and
  /// the start's errors are largest): run to this cap and stopping rule, so that no
  /// half-converged estimate becomes the first prior's linearisation point.
  int startup_max_iterations = 50;
  double startup_function_tolerance = 1e-6;
  RobustLoss loss = RobustLoss::kHuber;  ///< robust loss on the vision residuals
  double loss_scale_px = 2.0;            ///< robust loss scale (px)
  /// χ² gate on each IMU reading (gyro + accel-drag, 5 dof) against its prediction,
  /// as the EKF gates it; 1 would accept every reading. In (0, 1].
  double imu_gate_probability = 0.999;
  /// χ² gate on each matched observation (2 dof) against its predicted pixel and
  /// innovation covariance S, as the EKF gates it; 1 accepts every observation. In (0, 1].
  double vision_gate_probability = 0.999;
  /// A Euclidean feature whose last observation leaves the window stays in the window's
  /// state, held by the marginalisation prior, so that it is matched again when it comes
  /// back into view, as the EKF keeps its features (features.max_in_state counts it; the
  /// oldest seen makes room for a new one; features.max_failed_associations images
  /// without a match while predicted in view delete it). false: it is marginalised with
  /// its last frame.
  bool keep_lost_features = true;
  /// The window initialises new features while fewer than this many are matched in an
  /// image; 0 uses features.min_tracked (the EKF's), as the filter-equivalent mode always
  /// does. The window pays about linearly per feature (the Schur complement eliminates
  /// them), the EKF quadratically, so the window carries more; features.max_in_state
  /// still caps the features in the state unless smoother.max_features is set.
  int min_tracked = 20;
  /// The window's cap on features in its state, tracked and kept lost ones together (the
  /// oldest seen lost one makes room for a new one); 0 uses features.max_in_state (the
  /// EKF's), as the filter-equivalent mode always does. A kept feature closes a loop when
  /// its track comes back, and costs the window prior columns and solve time (semi-real
  /// V1_01: 14 ms per image at 30 features, 45 ms at 100), so a run that compares both
  /// estimators can give the window a map of its own size. >= the window's min_tracked.
  int max_features = 0;
  /// The full batch joins the features of one track id that the window kept apart (the
  /// track came back after its feature had left) into its first Euclidean point, so the
  /// track's later observations close the loop to it. Turn off for a tracker that reuses
  /// track ids for different points.
  bool batch_join_tracks = true;
};

/// The image front end (frontend/, paper §4): FAST detection spread over a grid, a
/// patch descriptor kept from first sight, active search by NCC inside the
/// `search_sigma` ellipse of the predicted innovation covariance S; or, as the
/// paper's "SbID" comparison, ORB descriptors matched without a motion prior.
struct FrontendConfig {
  FrontendMatcher matcher = FrontendMatcher::kPatch;  ///< patch (active search) | orb (no motion prior)
  int patch_size = 11;                                ///< side of the square patch descriptor (px, odd, >= 5)
  int fast_threshold = 20;                            ///< FAST intensity threshold (gray levels)
  int grid_cols = 8;                                  ///< detection buckets across the image
  int grid_rows = 6;                                  ///< detection buckets down the image
  double search_sigma = 3.0;                          ///< search inside the search_sigma-σ ellipse of S
  double max_search_radius_px = 40;                   ///< cap on the half-size of the search region (px)
  double min_ncc = 0.8;                               ///< smallest normalised cross-correlation of a match, (0, 1)
  bool warp_patch = true;                             ///< warp the patch by the predicted image motion
  int orb_features = 500;                             ///< ORB keypoints detected per image (orb matcher)
};

/// Simulator options (the truth side; model.* is what the estimators assume).
struct SimConfig {
  double duration_s = 60.0;
  uint64_t seed = 1;
  std::string trajectory = "aggressive";                    ///< | replay
  std::filesystem::path replay_file;                        ///< ASL ground-truth csv or TUM file for `replay`
  double integration_rate_hz = 1000.0;                      ///< truth integration rate (Hz)
  double k1 = 0.3;                                          ///< true rotor-drag coefficient (1/s)
  Eigen::Vector3d room_size_m{4.0, 4.0, 3.0};               ///< Vicon-room-sized box (m)
  double landmark_density_per_m2 = 3.0;                     ///< landmarks per m² of wall, floor and ceiling
  double pixel_noise_px = 0.5;                              ///< σ of simulated pixel noise (px)
  double outlier_fraction = 0.0;                            ///< fraction of observations replaced by outliers, [0, 1)
  double vibration_accel_std = 0.0;                         ///< extra white accel noise from rotor vibration (m/s²)
  double vibration_gyro_std = 0.0;                          ///< extra white gyro noise from rotor vibration (rad/s)
  Eigen::Vector3d initial_gyro_bias{0.003, -0.002, 0.001};  ///< true b_g at t = 0 (rad/s)
  Eigen::Vector3d initial_accel_bias{0.05, -0.03, 0.02};    ///< true b_a at t = 0 (m/s²)
  double max_landmark_range_m = 8.0;                        ///< landmarks farther than this are not observed (m)
};

/// The whole configuration of a run.
struct Config {
  ImuConfig imu;
  CameraConfig camera;
  ModelConfig model;
  FeatureConfig features;
  InitConfig init;
  EkfConfig ekf;
  SmootherConfig smoother;
  FrontendConfig frontend;
  SimConfig sim;
  InputLimits limits;                 ///< plausibility limits on the log (YAML: `limits`)
  std::filesystem::path source_file;  ///< the file it was loaded from (empty for defaults)
};

/// The window's features wanted matched per image: smoother.min_tracked, or
/// features.min_tracked (the EKF's) when it is 0.
int WindowMinTracked(const Config& c);
/// The window's cap on its features: smoother.max_features, or features.max_in_state (the
/// EKF's) when it is 0.
int WindowMaxFeatures(const Config& c);

/// Loads and validates a YAML config. `log_dir` is what `$LOG` expands to.
/// \throws InputError on YAML syntax errors (file, line) or unreadable files,
/// \throws ConfigError with every problem found (unknown keys, wrong types, bad values).
Config LoadConfig(const std::filesystem::path& file,
                  const std::optional<std::filesystem::path>& log_dir = std::nullopt);

/// As LoadConfig, from text; `name_for_errors` names it in messages, relative paths
/// are relative to the current directory.
Config LoadConfigFromString(const std::string& yaml, const std::string& name_for_errors,
                            const std::optional<std::filesystem::path>& log_dir = std::nullopt);

/// Every key a config file may give, as paths from the top level (`imu.rate_hz`,
/// `camera.intrinsics.fx`), in the order ConfigToYaml writes them, with the spellings
/// ConfigToYaml never writes: a section's `sensor_yaml` import first in it, a rotation's
/// matrix form (`imu.R_B_I`) after its quaternion (`imu.q_B_I`).
std::vector<std::string> ConfigKeyPaths();

/// Validates a config built in code; returns every problem (empty when valid).
/// `file` names the source in the issues.
std::vector<ConfigIssue> ValidateConfig(const Config& config, const std::string& file = "<config>");

/// First line of every config vif writes (ConfigToYaml): how a config output is
/// recognised as vif's own before it is replaced.
inline constexpr const char* kConfigHeaderLine = "# vif effective configuration (every key; reload with LoadConfig)";

/// The effective config as YAML text (every key, numbers in their shortest round-trip
/// form, no sensor_yaml indirection; `sim.replay_file` only when set);
/// LoadConfigFromString of it gives back the same numbers bit-exactly.
std::string ConfigToYaml(const Config& config);

/// Writes ConfigToYaml atomically (temp file + rename).
/// \throws InputError when the file cannot be written.
void WriteConfig(const Config& config, const std::filesystem::path& file);

}  // namespace vif
