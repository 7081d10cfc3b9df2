#pragma once
/// \file
/// The window's graph and its bookkeeping, apart from the estimator that decides what
/// enters and leaves it: the Ceres problem, the nodes (states) in time order, the features
/// by key, the residuals with the blocks they join, and, in batch mode, what the window
/// folded. It evaluates and linearises the residuals; it never decides.

#include <ceres/cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>

#include <Eigen/Core>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include "vif/core/state.h"
#include "vif/factors/inertial_interval_factor.h"

namespace vif::window {

enum class BlockKind { kNode, kFeature };

/// One parameter block of the window: a node by its serial or a feature by its key.
struct BlockRef {
  BlockKind kind;
  int64_t key;  ///< node serial or Feature::key
};

struct Node {
  int64_t serial = 0;
  int64_t t_ns = 0;
  AmbientVector<double> x;
  bool is_frame = false;
  bool keyframe = false;  ///< smoother.keyframes: stays when no longer recent
  /// The gyro and accel-drag reading at the node's own stamp, when its factors are in
  /// the window (a dropped frame's reading moves into the joined interval).
  std::optional<IntervalReading> reading;
};

struct Feature {
  int64_t key = 0;  ///< unique over the run (a track id can come back after its feature left)
  int64_t id = 0;   ///< the observations' track id
  int dim = 6;      ///< 6 inverse depth, 3 Euclidean
  Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();
  std::set<int64_t> observed_by;  ///< node serials with a residual on this feature
  /// Images without a match: filter-equivalent, consecutive ones; with
  /// smoother.keep_lost_features, those where it was predicted in view (reset by a match).
  int failed = 0;
  int64_t last_seen_ns = 0;  ///< stamp of its last matched observation
  /// Its pixel in the last keyframe that matched it (smoother.keyframes: the parallax).
  int64_t keyframe_serial = -1;
  Eigen::Vector2d keyframe_uv = Eigen::Vector2d::Zero();
  bool landmark = false;  ///< a known landmark (AddEuclideanLandmark): never leaves the window
  /// Seeded while the window distrusted its S (VisionConsistency) and not used in an image
  /// since: its one pixel may be anything, so the batch does not join it to its track.
  bool unconfirmed = false;
};

struct Residual {
  ceres::ResidualBlockId id = nullptr;
  std::unique_ptr<ceres::CostFunction> cost;
  std::unique_ptr<ceres::LossFunction> loss;
  std::vector<BlockRef> blocks;
  bool summary = false;  ///< a marginalisation prior: summarises folded factors (not in the batch's final solve)
};

/// The graph. Nodes, features and residuals are owned here; the Ceres problem holds
/// pointers to their values and does not own the cost, loss or manifold objects.
class Graph {
 public:
  /// `archive_folded`: the full batch's window, which keeps every original factor it
  /// removes (RemoveResiduals) for the final solve over everything.
  explicit Graph(bool archive_folded);
  ~Graph();

  /// A problem that owns none of its costs, losses or manifolds, with fast removal.
  static std::unique_ptr<ceres::Problem> MakeProblem();
  static void AddUniqueBlock(std::vector<BlockRef>* blocks, const BlockRef& b);

  double* BlockData(const BlockRef& b);
  const Node& NodeBySerial(int64_t serial) const;
  int TangentSize(const BlockRef& b) const;
  /// Every parameter block of the problem: nodes in time order, then features by key.
  std::vector<double*> BlocksInOrder() const;

  void AddResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                   std::vector<BlockRef> blocks);
  /// Takes node `serial` (no residual may hold it any more) out of the problem, the window
  /// and every feature's observed_by; with archive_folded, keeps it for the final solve.
  void RemoveNode(int64_t serial);
  /// The same for feature `key`, which also leaves live_keys.
  void RemoveFeature(int64_t key);
  /// Removes residuals[i] for the given indices from the problem and the list; with
  /// archive_folded, `archive` keeps the original factors among them (not the summaries).
  void RemoveResiduals(const std::vector<size_t>& indices, bool archive = true);

  /// Residual and tangent Jacobians (one per block) of `cost` at the blocks' current
  /// values; false where the cost is not defined there.
  bool LinearizeAtCurrent(const ceres::CostFunction& cost, const std::vector<BlockRef>& blocks, Eigen::VectorXd* r,
                          std::vector<Eigen::MatrixXd>* J_t);
  /// The whitened (and, with a robust loss, IRLS-weighted) Jacobian rows A and residuals
  /// r of residuals[res_idx] at the current values, in tangent coordinates, with the
  /// columns of the blocks in `order`.
  void LinearizeRows(const std::vector<size_t>& res_idx, const std::vector<BlockRef>& order, Eigen::MatrixXd* A,
                     Eigen::VectorXd* r);

  std::unique_ptr<ceres::Problem> problem = MakeProblem();
  std::vector<std::unique_ptr<Node>> nodes;              ///< in time order, the window
  std::map<int64_t, std::unique_ptr<Feature>> features;  ///< by Feature::key
  std::map<int64_t, int64_t> live_keys;                  ///< track id -> key of the features in the window
  int64_t next_feature_key = 0;
  std::vector<std::unique_ptr<Residual>> residuals;
  // Batch: what the window folded, kept for the final solve over everything.
  std::vector<std::unique_ptr<Node>> archived_nodes;
  std::map<int64_t, std::unique_ptr<Feature>> archived_features;
  std::vector<std::unique_ptr<Residual>> archived_residuals;

 private:
  /// Node `serial` in `nodes`; throws InternalError when it is not in the window.
  std::vector<std::unique_ptr<Node>>::const_iterator FindNode(int64_t serial) const;

  bool archive_folded_;
};

}  // namespace vif::window
