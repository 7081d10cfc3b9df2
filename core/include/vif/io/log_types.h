#pragma once
/// \file
/// In-memory form of a flight log (ASL/EuRoC folder layout) and of trajectories.
/// Simulated and real logs share these types, so every reader, tool and
/// estimator treats them the same way. Timestamps are integer nanoseconds.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace vif {

/// One IMU sample, in the IMU frame I: `w_I` rad/s, `a_I` specific force m/s².
struct ImuSample {
  int64_t t_ns = 0;
  Eigen::Vector3d w_I = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_I = Eigen::Vector3d::Zero();
};

/// One camera image stamp (cam0/data.csv); `file` is relative to cam0/data/.
struct ImageStamp {
  int64_t t_ns = 0;
  std::string file;
};

/// One feature observation: track id and distorted pixel (px).
struct FeatureObservation {
  int64_t id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
};

/// All feature observations of one image (features0/data.csv grouped by stamp).
struct FeatureFrame {
  int64_t t_ns = 0;
  std::vector<FeatureObservation> observations;
};

/// ASL state ground truth: IMU-frame pose in W, velocity in W, biases in I.
struct GroundTruthState {
  int64_t t_ns = 0;
  Eigen::Vector3d p_W_I = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_W_I = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();
};

/// A simulated landmark in the world frame (m).
struct Landmark {
  int64_t id = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
};

/// A whole flight log as read from (or written to) an ASL folder.
struct FlightLog {
  std::filesystem::path root;                  ///< the folder holding mav0/
  std::vector<ImuSample> imu;                  ///< mav0/imu0/data.csv
  std::vector<ImageStamp> images;              ///< mav0/cam0/data.csv (may be empty)
  std::vector<FeatureFrame> features;          ///< mav0/features0/data.csv (may be empty)
  std::vector<GroundTruthState> ground_truth;  ///< mav0/state_groundtruth_estimate0 (may be empty)
  std::vector<Landmark> landmarks;             ///< mav0/landmarks0/data.csv, simulated logs only
  std::vector<std::string> warnings;           ///< what the reader noticed but accepted
};

/// One pose of a trajectory (TUM or ASL): time in seconds, pose of the tracked frame in W.
struct TrajectoryPose {
  double t_s = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

/// A trajectory, optionally with a 6x6 pose covariance per pose
/// (tangent order [δp (world), δθ (right, body)]) for NEES.
struct Trajectory {
  std::vector<TrajectoryPose> poses;
  std::vector<Eigen::Matrix<double, 6, 6>> covariances;  ///< empty, or one per pose
};

}  // namespace vif
