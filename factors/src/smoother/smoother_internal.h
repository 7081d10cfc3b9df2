#pragma once
/// \file
/// The Smoother's private types, shared by its source files (smoother.cc: the graph and
/// the solve; smoother_marginalization.cc: what leaves the window; smoother_features.cc:
/// feature prediction and conversion).

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "vif/smoother/smoother.h"

namespace vif {

struct Smoother::Node {
  int64_t serial = 0;
  int64_t t_ns = 0;
  AmbientVector<double> x;
  bool is_frame = false;
  bool keyframe = false;  ///< smoother.keyframes: stays when no longer recent
  /// The gyro and accel-drag reading at the node's own stamp, when its factors are in
  /// the window (a dropped frame's reading moves into the joined interval).
  std::optional<IntervalReading> reading;
};

struct Smoother::Feature {
  int64_t key = 0;  ///< unique over the run (a track id can come back after its feature left)
  int64_t id = 0;   ///< the observations' track id
  int dim = 6;  ///< 6 inverse depth, 3 Euclidean
  Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();
  std::set<int64_t> observed_by;  ///< node serials with a residual on this feature
  /// Images without a match: filter-equivalent, consecutive ones; with
  /// smoother.keep_lost_features, those where it was predicted in view (reset by a match).
  int failed = 0;
  int64_t last_seen_ns = 0;  ///< stamp of its last matched observation
  /// Its pixel in the last keyframe that matched it (smoother.keyframes: the parallax).
  int64_t keyframe_serial = -1;
  Eigen::Vector2d keyframe_uv = Eigen::Vector2d::Zero();
  bool landmark = false;          ///< a known landmark (AddEuclideanLandmark): never leaves the window
  /// Seeded while the window distrusted its S (VisionConsistency) and not used in an image
  /// since: its one pixel may be anything, so the batch does not join it to its track.
  bool unconfirmed = false;
};

struct Smoother::Residual {
  ceres::ResidualBlockId id = nullptr;
  std::unique_ptr<ceres::CostFunction> cost;
  std::unique_ptr<ceres::LossFunction> loss;
  std::vector<BlockRef> blocks;
  bool summary = false;  ///< a marginalisation prior: summarises folded factors (not in the batch's final solve)
};

}  // namespace vif
