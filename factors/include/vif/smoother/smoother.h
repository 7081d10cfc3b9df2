#pragma once
/// \file
/// The sliding-window smoother (and full batch) in Ceres, on the same core models
/// as the EKF through the factors of factors/.
///
/// Graph. Vehicle states ("nodes", 19 numbers, StateManifold) at IMU stamps (every
/// `state_stride`-th) and at image stamps; between consecutive nodes a ProcessFactor
/// over the IMU steps in between; GyroFactor and AccelDragFactor on each IMU-stamp node
/// (drag model); reprojection factors from each image's node to inverse-depth features
/// (6 numbers, with an InverseDepthAnchorFactor for what the first sight fixes); a
/// StatePriorFactor on the first node; a MarginalizationPriorFactor for what left.
///
/// Window. The latest `window_frames` image nodes and the nodes between them. When an
/// image node leaves, every node older than the new oldest image node is marginalised
/// by Schur complement, with every feature that has no observation left in the window;
/// the prior keeps its linearisation point (first-estimate Jacobians). Batch mode
/// never marginalises: older nodes are held constant online and everything is solved
/// together in Finish().
///
/// Filter-equivalent mode: one Gauss-Newton iteration per measurement step, no robust
/// loss, and every node but the newest marginalised after each step; the smoother then
/// computes the EKF's linear algebra in information form.
///
/// One persistent ceres::Problem; blocks and residuals are added and removed as the
/// window slides.

#include <ceres/problem.h>

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "vif/core/config.h"
#include "vif/core/feature_models.h"
#include "vif/factors/process_factor.h"
#include "vif/factors/state_manifold.h"
#include "vif/pipeline/estimator.h"

namespace vif {

struct SmootherOptions {
  bool batch = false;              ///< full batch over the whole log
  bool filter_equivalent = false;  ///< the EKF-equivalent configuration (see file comment)
  bool vision = true;
  double sigma_anchor_m = 1e-5;    ///< anchor residual σ of inverse-depth features (m)
};

/// What the smoother folded, dropped or noticed (summary.json).
struct SmootherCounters {
  int64_t solves = 0;
  int64_t iterations = 0;
  int64_t nodes_marginalized = 0;
  int64_t features_marginalized = 0;
  int64_t imu_measurements_skipped_by_stride = 0;  ///< gyro/accel samples between kept states
  int64_t observations_not_projectable = 0;        ///< behind the camera at creation: not added
  int64_t prior_rank_deficiencies = 0;             ///< marginal priors that were rank-deficient
};

class Smoother : public Estimator {
 public:
  Smoother(const Config& config, const SmootherOptions& options = {});
  ~Smoother() override;

  std::string Name() const override;
  void Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) override;
  void Propagate(const BodyImu<double>& u, double dt) override;
  void UpdateImu(const BodyImu<double>& u) override;
  FrameReport UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) override;
  StateEstimate Current() const override;
  void Finish() override;
  std::vector<StateEstimate> Smoothed() const override;

  /// Adds a known Euclidean landmark with a prior (equivalence tests, known maps).
  void AddEuclideanLandmark(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X);
  const SmootherCounters& counters() const { return counters_; }
  int window_nodes() const { return static_cast<int>(nodes_.size()); }

 private:
  struct Node;
  struct Feature;
  struct Residual;
  enum class BlockKind { kNode, kFeature };
  struct BlockRef {
    BlockKind kind;
    int64_t key;  ///< node serial or feature id
  };

  Node& AddNode(int64_t t_ns, bool is_frame);
  /// A new node at t from the newest one and the pending IMU steps (process factor).
  Node& AddNodeFromPending(int64_t t_ns, bool is_frame);
  double* BlockData(const BlockRef& b);
  void AddResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                   std::vector<BlockRef> blocks);
  void Solve(int max_iterations);
  void MarginalizeOldNodes();
  void Marginalize(const std::vector<int64_t>& node_serials, const std::vector<int64_t>& feature_ids);
  void UpdateCovariance() const;

  Config config_;
  SmootherOptions options_;
  ProcessModelParams model_;
  CameraExtrinsics extrinsics_;
  double gyro_sigma_ = 0;
  StateManifold manifold_;
  std::unique_ptr<ceres::Problem> problem_;

  std::vector<std::unique_ptr<Node>> nodes_;           ///< in time order, the window
  std::map<int64_t, std::unique_ptr<Feature>> features_;  ///< by feature id
  std::vector<std::unique_ptr<Residual>> residuals_;
  std::vector<ImuStep> pending_;  ///< IMU steps since the newest node
  int imu_since_node_ = 0;
  int64_t t_ns_ = 0;
  int64_t next_serial_ = 0;
  mutable TangentMatrix newest_covariance_ = TangentMatrix::Zero();
  mutable bool covariance_stale_ = false;  ///< computed on demand in Current()
  std::vector<StateEstimate> history_;  ///< batch: every image node, filled in Finish()
  SmootherCounters counters_;
};

}  // namespace vif
