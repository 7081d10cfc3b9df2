#pragma once
/// \file
/// Reading and writing flight logs in the ASL/EuRoC folder layout, and the
/// EuRoC sensor.yaml files.
///
/// Layout under `root/mav0/` (one header line starting with '#', then rows):
/// - `imu0/data.csv`: `#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y,w_RS_S_z,a_RS_S_x [m s^-2],a_RS_S_y,a_RS_S_z`
/// - `cam0/data.csv`: `#timestamp [ns],filename`
/// - `features0/data.csv`: `#timestamp [ns],feature_id,u [px],v [px]` (distorted pixels; rows
///   with one stamp form one FeatureFrame)
/// - `state_groundtruth_estimate0/data.csv`: 17 columns `t (ns), p_W_I (3, m), q_W_I (w,x,y,z),
///   v_W (3, m/s), b_g (3, rad/s), b_a (3, m/s²)`; any '#' header with 17 columns is accepted
/// - `landmarks0/data.csv`: `#id,x [m],y [m],z [m]` (world frame, simulated logs)
///
/// Every problem is reported with file and line (InputError). Timestamps must strictly
/// increase. Integer nanoseconds are expected; a timestamp written in floating-point
/// notation (e.g. `1.40363657975856E+018`, as spreadsheets write them) is accepted with a
/// warning naming the first such line, since it has lost precision (the warning says how
/// much); if that lost precision makes it equal to or smaller than the previous stamp,
/// it is an error. Lines that are not data rows after the data (a junk trailer) end the
/// file: the rows before them are kept and a warning names the line where the junk starts;
/// a bad line followed by further good rows, or a file whose first data line is bad, is
/// an error. Values beyond the plausibility limits (InputLimits: IMU magnitudes,
/// ground-truth positions and speeds, feature pixels outside the image by more than a
/// margin, forward timestamp jumps) are errors naming the line.

#include <Eigen/Geometry>
#include <filesystem>
#include <string>
#include <vector>

#include "vif/core/camera.h"
#include "vif/core/config.h"
#include "vif/io/input_limits.h"
#include "vif/io/log_types.h"

namespace vif {

/// Options of ReadFlightLog.
struct LogReadOptions {
  bool require_imu = true;      ///< a missing mav0/imu0/data.csv is an error
  double max_imu_gap_s = 0.02;  ///< a larger gap between IMU samples is a warning (s)
  InputLimits limits;           ///< plausibility limits on every stream
  /// Feature pixels are checked against this image (with limits.pixel_margin_px); 0: unchecked.
  int image_width = 0;
  int image_height = 0;
};

/// The read options a run with `config` uses: its IMU gap, limits and image size.
LogReadOptions LogReadOptionsFor(const Config& config);

/// Reads the log under `root` (which holds mav0/). imu0 is required (unless
/// `options.require_imu` is false); cam0, features0, ground truth and landmarks are
/// read when present. Non-fatal findings go to FlightLog::warnings, among them feature
/// stamps with no cam0 image (the runner uses cam0's stamps when there is a cam0).
/// \throws InputError naming file and line.
FlightLog ReadFlightLog(const std::filesystem::path& root, const LogReadOptions& options = {});

/// Writes `log` under `root/mav0/`: imu0/data.csv always, cam0/data.csv when there are
/// images, features0 when there are features, state_groundtruth_estimate0 when there is
/// ground truth, landmarks0 when there are landmarks. Numbers are written in shortest
/// round-trip form, so ReadFlightLog gives back the same doubles bit-exactly. Each file
/// is written to a temporary file and renamed. \throws InputError when a file cannot be written.
void WriteFlightLog(const FlightLog& log, const std::filesystem::path& root);

/// Reads one imu0/data.csv. Gaps larger than `max_gap_s` and accepted oddities are
/// appended to `warnings` (may be null). \throws InputError.
std::vector<ImuSample> ReadImuCsv(const std::filesystem::path& file, double max_gap_s,
                                  std::vector<std::string>* warnings, const InputLimits& limits = {});

/// Reads one cam0/data.csv. Listed files missing from an existing data/ folder are a
/// warning; with no data/ folder the list is stamps only (no warning). \throws InputError.
std::vector<ImageStamp> ReadImageCsv(const std::filesystem::path& file, std::vector<std::string>* warnings,
                                     const InputLimits& limits = {});

/// Reads one features0/data.csv, grouping rows by stamp; stamps must not decrease and
/// the rows of one stamp must be contiguous. With `width` and `height` > 0, a pixel more
/// than limits.pixel_margin_px outside that image is an error. \throws InputError.
std::vector<FeatureFrame> ReadFeatureCsv(const std::filesystem::path& file, std::vector<std::string>* warnings,
                                         const InputLimits& limits = {}, int width = 0, int height = 0);

/// Reads an ASL state ground-truth csv (17 columns), e.g. state_groundtruth_estimate0/data.csv.
/// The quaternion must be unit within 1e-3 and is normalised. \throws InputError.
std::vector<GroundTruthState> ReadGroundTruthCsv(const std::filesystem::path& file, std::vector<std::string>* warnings,
                                                 const InputLimits& limits = {});

/// Reads a landmarks0/data.csv; ids must be unique. \throws InputError.
std::vector<Landmark> ReadLandmarkCsv(const std::filesystem::path& file, std::vector<std::string>* warnings);

/// An EuRoC imu0/sensor.yaml. `T_B_S` is the sensor pose in EuRoC's body frame.
struct ImuSensorInfo {
  double rate_hz = 0;
  double gyro_noise_density = 0;   ///< rad/s/√Hz
  double gyro_random_walk = 0;     ///< rad/s²/√Hz
  double accel_noise_density = 0;  ///< m/s²/√Hz
  double accel_random_walk = 0;    ///< m/s³/√Hz
  Eigen::Isometry3d T_B_S = Eigen::Isometry3d::Identity();
};

/// An EuRoC cam0/sensor.yaml (pinhole; radial-tangential or equidistant distortion).
/// `T_B_S` is the camera pose in EuRoC's body frame (x_B = T_B_S x_S).
struct CameraSensorInfo {
  CameraIntrinsics intrinsics;
  double rate_hz = 0;
  Eigen::Isometry3d T_B_S = Eigen::Isometry3d::Identity();
};

/// Parses an EuRoC imu sensor.yaml (the leading `%YAML:1.0` directive is tolerated).
/// \throws InputError naming the file, the line and the key.
ImuSensorInfo ReadImuSensorYaml(const std::filesystem::path& file);

/// Parses an EuRoC camera sensor.yaml. \throws InputError naming the file, the line and the key.
CameraSensorInfo ReadCameraSensorYaml(const std::filesystem::path& file);

}  // namespace vif
