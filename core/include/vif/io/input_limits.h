#pragma once
/// \file
/// Physical plausibility limits on recorded input. A value beyond them cannot come
/// from a quadrotor flight log, so the reader refuses it, naming the file and line,
/// before an estimator turns it into a non-finite state or a meaningless pose.

namespace vif {

/// Limits the log readers apply (YAML: the `limits` map of the config).
struct InputLimits {
  double max_accel_m_s2 = 160.0;  ///< largest |a| of an IMU sample (m/s²; ~16 g)
  double max_gyro_rad_s = 35.0;   ///< largest |ω| of an IMU sample (rad/s; ~2000 deg/s)
  double max_position_m = 1e4;    ///< largest |p| of a ground-truth position (m)
  double max_speed_m_s = 100.0;   ///< largest |v| of a ground-truth velocity (m/s)
  /// A feature pixel may lie at most this far outside the image [0, width] x [0, height] (px).
  double pixel_margin_px = 100.0;
  /// Largest forward step between consecutive stamps of one stream (IMU, cam0,
  /// features0, ground truth) (s).
  double max_time_jump_s = 3600.0;
};

}  // namespace vif
