#pragma once
/// \file
/// The sliding-window smoother (and full batch) in Ceres, on the same core models
/// as the EKF through the factors of factors/.
///
/// Graph. Vehicle states ("nodes", 19 numbers, StateManifold) at image stamps and,
/// with `state_stride` n > 0, at every n-th IMU stamp; between consecutive nodes an
/// InertialIntervalFactor over the IMU steps in between, which also carries the gyro
/// and accel-drag readings at the IMU stamps inside the interval (drag model), so no
/// reading is thrown away at any state rate; GyroFactor and AccelDragFactor on each
/// node at an IMU stamp (readings failing the χ² gate against their prediction are
/// counted and left out, as the EKF does); a ZeroVelocityFactor on nodes while the vehicle
/// stands still; reprojection factors from each image's node to inverse-depth features
/// (6 numbers, with an InverseDepthAnchorFactor for what the first sight fixes), where
/// observations failing the χ² gate against their predicted pixel and S (PredictFeatures)
/// are counted as FrameReport::rejected_gate and left out (when it refuses three in four
/// of an image's matched features or more, none of the image is used and it is reported
/// as all outliers, as the EKF's RANSAC would find no support); new features while fewer
/// than `smoother.min_tracked` are matched; once a feature's depth is
/// settled (the EKF's linearity-index rule, features.linearity_threshold) and its anchor
/// node has left the window, it becomes a Euclidean point (3 numbers) by a change of
/// variables at the current values, with the same reprojection residuals (the
/// filter-equivalent mode keeps inverse depth, and its tests turn the EKF's conversion
/// off too); a
/// StatePriorFactor on the first node; a MarginalizationPriorFactor for what left.
///
/// Consistency. When the gate refuses most of the matched features for several images in
/// a row (a diverging estimate, or images of garbage), the window distrusts S: it then
/// lets the gate decide only images that agree with the state beyond chance, uses any
/// other only on its 1-point RANSAC consensus on the predicted pixels (the EKF's,
/// OnePointRansac), and holds the images it refuses against its inverse-depth features,
/// until images agree with the state again (factors/src/smoother/vision_consistency.h;
/// counted as vision_distrust_episodes and images_without_consensus, the refused images
/// reported as all outliers). Not in the filter-equivalent mode.
///
/// Window. The latest `window_frames` image nodes and the nodes between them. When an
/// image node leaves, every node older than the new oldest image node is marginalised
/// by Schur complement, with every feature that has no observation left in the window,
/// except, with `smoother.keep_lost_features`, the Euclidean ones: a lost feature stays in
/// the state, held by the prior, and takes new observations when it is matched again, as
/// the EKF keeps its features out of view. It leaves (is marginalised) to make room for a
/// new feature once the window holds `smoother.max_features` (the one seen longest ago; 0
/// uses `features.max_in_state`), or after
/// `features.max_failed_associations` images predicted in view without a match, the EKF's
/// rules. With `smoother.keyframes`, the image nodes before the `recent_frames` newest are
/// keyframes only (IsKeyframe): any other frame is dropped, its vision residuals with it,
/// and its two intervals and its reading joined into one interval between its neighbours
/// (DropFrame), its marginalisation once its vision is gone (exact for a linear model);
/// its fixed-lag output follows its older neighbour. The prior keeps its linearisation point
/// (first-estimate Jacobians). At the start the
/// window grows to `startup_frames` image nodes before it first marginalises (down to
/// `window_frames`), so the initial estimate's errors are corrected before a poor
/// linearisation point is frozen into the prior; the solves until then run to the
/// `startup_max_iterations` / `startup_function_tolerance` stopping rule. Batch mode runs
/// the same window online and keeps every factor it folds; Finish() then solves all of
/// them together (without the marginalisation priors, which only summarised them),
/// starting from the window's estimates, with the features of a track that came back
/// after leaving the window joined to its first Euclidean point (`smoother.batch_join_tracks`).
///
/// Outputs. Current() is the newest (online) state with its marginal covariance.
/// Smoothed() is the fixed-lag smoother's output: every image node as it leaves the
/// window (so smoothed by the `window_frames - 1` images after it), with its marginal
/// covariance at that moment, and the nodes still in the window at Finish(); in batch
/// mode, every image node of the final solve.
///
/// Filter-equivalent mode: one Gauss-Newton iteration per measurement step, no robust
/// loss, every node but the newest marginalised after each step, and each vision
/// residual linearised once at the predicted values (as the EKF linearises its
/// measurement); before a second update on the same node (zero velocity or vision after
/// the IMU reading at that stamp) the node's residuals are folded into a linear prior at
/// the updated values, as the EKF resets its error state (Γ = J_r(δθ)) after each update;
/// an image's new features are added after its tracked features' step, at the updated
/// node, as the EKF initialises them from its updated state (their residuals vanish
/// there, so they take no step); the smoother then computes the EKF's linear algebra in
/// information form.
///
/// One persistent ceres::Problem; blocks and residuals are added and removed as the
/// window slides (the batch builds one more for its final solve).

#include <ceres/problem.h>

#include <cstdint>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "vif/core/config.h"
#include "vif/core/feature_models.h"
#include "vif/factors/inertial_interval_factor.h"
#include "vif/factors/marginalization_prior_factor.h"
#include "vif/factors/process_factor.h"
#include "vif/factors/state_manifold.h"
#include "vif/pipeline/estimator.h"

namespace vif {

namespace window {
struct Node;
struct Feature;
struct Residual;
enum class BlockKind;
struct BlockRef;
class Graph;
}  // namespace window

struct SmootherOptions {
  bool batch = false;              ///< full batch over the whole log
  bool filter_equivalent = false;  ///< the EKF-equivalent configuration (see file comment)
  bool vision = true;
  double sigma_anchor_m =
      1e-4;  ///< anchor residual σ of inverse-depth features (m); smaller is stiffer and slower to converge
};

/// What the smoother folded, dropped or noticed (summary.json).
struct SmootherCounters {
  int64_t solves = 0;
  int64_t iterations = 0;
  /// Solves that ended at their iteration cap (smoother.max_iterations, or the startup or
  /// batch cap) before the stopping rule held: their estimate is not converged.
  int64_t solves_at_iteration_cap = 0;
  int64_t nodes_marginalized = 0;
  int64_t features_marginalized = 0;
  int64_t features_converted = 0;            ///< inverse-depth features turned Euclidean (depth settled)
  int64_t imu_readings_in_intervals = 0;     ///< gyro/accel readings folded into interval factors
  int64_t observations_not_projectable = 0;  ///< behind the camera at creation: not added
  int64_t prior_rank_deficiencies = 0;       ///< marginal priors that were rank-deficient
  int64_t covariance_failures = 0;           ///< marginal covariances not computable (last kept)
  int64_t imu_readings_gated = 0;            ///< readings refused by the χ² gate (not added)
  int64_t standstill_updates = 0;            ///< zero-velocity factors added
  int64_t lost_features_rematched = 0;       ///< kept lost features matched again (keep_lost_features)
  int64_t features_joined = 0;               ///< batch: features of a returning track joined to its earlier point
  /// Times the gate refused most of the matched features for several images in a row, so
  /// that the window distrusted its S (VisionConsistency).
  int64_t vision_distrust_episodes = 0;
  int64_t images_without_consensus = 0;  ///< images refused, while distrusting S, for want of a consensus
  int64_t frames_dropped = 0;            ///< smoother.keyframes: frames dropped once no longer recent
  int64_t observations_dropped = 0;      ///< ... and the vision residuals that went with them
};

class VisionConsistency;

/// The window's linearised information at its current values (Smoother::Information).
struct WindowInformation {
  /// AᵀA of every residual in the window (the priors' too), whitened and IRLS-weighted, in
  /// tangent coordinates: the nodes in time order, then the features by key.
  Eigen::MatrixXd H;
  /// The directions visual-inertial odometry cannot observe, at the same values and in the
  /// same coordinates: columns translation along x, y, z of W, and yaw about its z axis
  /// (gravity).
  Eigen::MatrixXd N;
};

class Smoother : public Estimator {
 public:
  Smoother(const Config& config, const SmootherOptions& options = {});
  ~Smoother() override;

  std::string Name() const override;
  void Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) override;
  void Propagate(const BodyImu<double>& u, double dt) override;
  void UpdateImu(const BodyImu<double>& u) override;
  /// A ZeroVelocityFactor on a node at the current time (made from the pending steps).
  void UpdateStandstill(double sigma_v_m_s) override;
  FrameReport UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) override;
  StateEstimate Current() const override;
  void Finish() override;
  std::vector<StateEstimate> Smoothed() const override;
  std::vector<FeaturePrediction> PredictFeatures() override;
  /// smoother.min_tracked (features.min_tracked when 0, and in the filter-equivalent mode).
  std::optional<int> MinTracked() const override;
  std::vector<std::pair<std::string, int64_t>> Counters() const override;
  std::vector<std::string> ConfigWarnings() const override;

  /// Adds a known Euclidean landmark with a prior (equivalence tests, known maps).
  void AddEuclideanLandmark(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X);
  const SmootherCounters& counters() const { return counters_; }
  /// The window's information and its unobservable directions at the current values
  /// (consistency diagnostics: a consistent window has NᵀHN ≈ 0).
  WindowInformation Information();
  /// The nodes (states) in the window now.
  int window_nodes() const;

 private:
  using Node = window::Node;
  using Feature = window::Feature;
  using Residual = window::Residual;
  using BlockKind = window::BlockKind;
  using BlockRef = window::BlockRef;

  Node& AddNode(int64_t t_ns, bool is_frame);
  /// A new node at t from the newest one and the pending IMU steps (process factor).
  Node& AddNodeFromPending(int64_t t_ns, bool is_frame);
  /// A vision residual; in the filter-equivalent mode replaced by its linearisation at
  /// the current (predicted) values, as the EKF linearises it once.
  void AddVisionResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                         std::vector<BlockRef> blocks);
  /// The interval factor over `steps` (InertialIntervalFactor with `readings` inside it,
  /// ProcessFactor without), linearised at x_lin; `x_end`: its prediction from x_lin.
  std::unique_ptr<ceres::CostFunction> MakeInterval(const std::vector<ImuStep>& steps,
                                                    const std::vector<IntervalReading>& readings, const State& x_lin,
                                                    State* x_end = nullptr) const;
  /// GyroFactor and AccelDragFactor on one node (drag model).
  void AddReadingFactors(int64_t serial, const Eigen::Vector3d& w_B, const Eigen::Vector2d& a_xy_B);
  /// A block's current value as a PriorBlock (its linearisation point).
  PriorBlock PriorBlockAt(const BlockRef& b);
  void AddResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                   std::vector<BlockRef> blocks);
  void Solve(int max_iterations, double function_tolerance);
  void MarginalizeOldNodes();
  /// smoother.keyframes: whether the image on `node` is a keyframe: it must start new
  /// features, or its matched features (`shared` of them seen in the last keyframe) moved
  /// `mean_parallax_px` since, or the last keyframe is too long ago.
  bool IsKeyframe(const Node& node, bool needs_features, int shared, double mean_parallax_px) const;
  /// smoother.keyframes: drops every image node that is neither a keyframe nor among the
  /// `recent_frames` newest (DropFrame); one that cannot be dropped becomes a keyframe.
  void DropOldNonKeyframes();
  /// Removes nodes_[i] with its vision residuals, and joins its two intervals and its
  /// reading into one interval between nodes_[i-1] and nodes_[i+1], linearised at the
  /// values of nodes_[i-1], the frame's anchor for its fixed-lag output. False, with nothing
  /// changed, when another residual holds it (a prior, a feature's anchor, a zero velocity).
  bool DropFrame(size_t i);
  /// Adds `e` to history_ in time order.
  void RecordSmoothed(StateEstimate e);
  /// Records the frames dropped next to `anchor` (about to leave the window): each at its
  /// pose relative to the anchor as at its drop, moved with the anchor since, its velocity,
  /// rates, biases and covariance as at the drop.
  void RecordDroppedFramesOf(const Node& anchor);
  /// Marginalises nodes_[0, keep_from) and the features left without an observation
  /// (recording the image nodes among them in history_ first).
  void MarginalizeNodesBefore(size_t keep_from);
  void Marginalize(const std::vector<int64_t>& node_serials, const std::vector<int64_t>& feature_keys);
  /// Whether `f` stays in the state when no frame in the window sees it any more
  /// (smoother.keep_lost_features: a Euclidean feature, outside the filter-equivalent mode).
  bool KeepsWhenLost(const Feature& f) const;
  /// Marginalises the lost feature (no observation in the window) seen longest ago, to make
  /// room for a new one; false when there is none.
  bool EvictOldestLostFeature();
  /// Filter-equivalent: folds every residual on the newest node into one linear prior at
  /// the current values, so that the next update's step and covariance start from them,
  /// as the EKF's do after its error-state reset. Without it the prior stays at the values
  /// before the first update and its rotation Jacobian is J_r⁻¹ of both steps composed
  /// instead of Γ₂Γ₁ (second order in δθ: 1.4e-6 relative after a 1e-2 rad reading update).
  void RelinearizeNewestNode();
  /// A MarginalizationPriorFactor with rows [J r0] on `blocks`, linearised at their current
  /// values (none when J is empty or zero).
  void AddMarginalizationPrior(const Eigen::MatrixXd& rows, const std::vector<BlockRef>& blocks);
  /// Converts the inverse-depth features whose linearity index (features.linearity_threshold,
  /// the EKF's rule) says their depth is settled; needs joint_ (counted in `report`).
  void ConvertSettledFeatures(FrameReport* report);
  /// Replaces inverse-depth feature `key` (its anchor residual already folded) by its
  /// Euclidean point: the same reprojection residuals in X_W, and the priors holding y
  /// folded into one prior on X_W and their other blocks after the change of variables
  /// y -> (x0, X_W) and the marginalisation of the anchor x0 (exact at the current values).
  void ConvertToEuclidean(int64_t key);
  void UpdateCovariance() const;
  /// Keeps, from a marginal covariance P whose rows from k0 on are the newest node and then
  /// `feature_keys`' features, the newest node's covariance and joint_ (the next prediction).
  void KeepJointCovariance(const Eigen::MatrixXd& P, Eigen::Index k0, std::vector<int64_t> feature_keys);
  /// Records the image nodes among `serials` (about to be marginalised) in history_,
  /// with their marginal covariances; also refreshes the newest node's covariance.
  /// `leaving_feature_keys`: features marginalised with them. When the newest node is not
  /// among them, also fills joint_.
  void RecordLeavingFrames(const std::vector<int64_t>& serials, const std::vector<int64_t>& leaving_feature_keys);
  /// Brings prediction_ up to the end of pending_: the newest node's estimate and
  /// marginal covariance propagated over the pending IMU steps.
  void UpdatePrediction();
  /// The χ² gate on one reading (drag model) at the end of pending_, against
  /// prediction_: true to use it.
  bool AcceptReading(const BodyImu<double>& u);
  /// The 1-point RANSAC consensus (OnePointRansac at VisionConsistency's threshold and
  /// support) of the observations `observed` (track id, pixel) on predicted_, every one
  /// tried as the hypothesis in order: indices into `observed`, ascending. Observations
  /// without a prediction are in none.
  std::vector<size_t> Consensus(const std::vector<std::pair<int64_t, Eigen::Vector2d>>& observed) const;

  Config config_;
  SmootherOptions options_;
  ProcessModelParams model_;
  CameraExtrinsics extrinsics_;
  double gyro_sigma_ = 0;
  StateManifold manifold_;
  /// The window's graph and its bookkeeping (nodes, features, residuals, the problem).
  std::unique_ptr<window::Graph> graph_;
  std::vector<ImuStep> pending_;                   ///< IMU steps since the newest node
  std::vector<IntervalReading> pending_readings_;  ///< readings at the stamps inside pending_
  std::vector<int64_t> leaving_features_;
  int imu_since_node_ = 0;
  /// A dropped frame waiting for its older neighbour (the anchor) to leave the window.
  struct DroppedFrame {
    int64_t anchor_serial = -1;
    State anchor_at_drop;
    StateEstimate at_drop;
  };
  std::vector<DroppedFrame> dropped_;
  int64_t last_keyframe_serial_ = -1;  ///< smoother.keyframes
  int64_t last_keyframe_ns_ = 0;
  int64_t t_ns_ = 0;
  int64_t next_serial_ = 0;
  double imu_gate_ = 0;     ///< χ² (5 dof) bound of smoother.imu_gate_probability
  double vision_gate_ = 0;  ///< χ² (2 dof) bound of smoother.vision_gate_probability
  /// One predicted feature: its pixel and S, and its linearisation in the joint state of
  /// Predicted::P.
  struct PredictedFeature {
    FeaturePrediction prediction;
    Eigen::Matrix<double, 2, Eigen::Dynamic> H;  ///< ∂uv/∂[δx, δy]: the vehicle's 18 columns, then the feature's
    Eigen::Index offset = 0;                     ///< the feature's first row in P
    int dim = 6;
    Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();  ///< its parameters at the prediction
  };
  /// PredictFeatures' last answer, by track id, and the stamp it was for: the vision gate
  /// of the image at that stamp, and what its consensus needs (Consensus).
  struct Predicted {
    int64_t t_ns = -1;
    std::map<int64_t, PredictedFeature> by_id;
    State x;            ///< the newest node predicted to the stamp
    Eigen::MatrixXd P;  ///< joint covariance of x and the features (by key)
  } predicted_;
  struct Prediction {
    State x;
    TangentMatrix P = TangentMatrix::Zero();
    size_t steps = 0;  ///< pending_ steps applied
    bool valid = false;
  } prediction_;
  /// The joint marginal covariance of the newest node and the features (by key, in that
  /// order) from the last marginalisation; any new residual or solve invalidates it.
  struct JointCovariance {
    bool valid = false;
    int64_t newest_serial = -1;
    std::vector<int64_t> feature_keys;
    Eigen::MatrixXd P;
  } joint_;
  mutable TangentMatrix newest_covariance_ = TangentMatrix::Zero();
  mutable bool covariance_stale_ = false;           ///< computed on demand in Current()
  std::vector<StateEstimate> history_;              ///< smoothed image nodes (see Outputs above)
  mutable SmootherCounters counters_;               ///< mutable: covariance failures are counted in Current()
  std::unique_ptr<VisionConsistency> consistency_;  ///< whether S still explains the images
};

}  // namespace vif
