// The Smoother's window slide: what leaves is recorded (fixed-lag output, the joint
// covariance for the next prediction) and folded by square-root marginalisation into a
// prior on what stays.

#include <algorithm>
#include <cmath>
#include <set>

#include "square_root_marginalization.h"
#include "vif/core/feature_models.h"
#include "vif/factors/accel_drag_factor.h"
#include "vif/factors/gyro_factor.h"
#include "vif/factors/reprojection_euclidean_factor.h"
#include "vif/factors/reprojection_inverse_depth_factor.h"
#include "vif/smoother/marginal_covariance.h"
#include "vif/smoother/smoother.h"
#include "window_graph.h"

namespace vif {

void Smoother::MarginalizeOldNodes() {
  if (graph_->nodes.size() < 2) return;
  if (options_.filter_equivalent) {
    MarginalizeNodesBefore(graph_->nodes.size() - 1);
    return;
  }
  // Once the window has first held startup_frames image nodes, the oldest image node
  // leaves, with the nodes up to the next one, until window_frames remain; then the nodes
  // before the oldest image node. One image at a time gives the same prior as all at once,
  // at a fraction of the work when many leave (the startup, IMU-rate states).
  const int window = config_.smoother.window_frames;
  const auto frame_index = [&](int which) -> size_t {
    int seen = 0;
    for (size_t i = 0; i < graph_->nodes.size(); ++i)
      if (graph_->nodes[i]->is_frame && ++seen == which) return i;
    return graph_->nodes.size();
  };
  const auto frames = [&] {
    return std::count_if(graph_->nodes.begin(), graph_->nodes.end(), [](const auto& n) { return n->is_frame; });
  };
  const bool started = counters_.nodes_marginalized > 0;
  // Frames are dropped once the start's errors are corrected, as nodes are marginalised:
  // a joined interval is linearised at the values its first node has then.
  if (config_.smoother.keyframes && (started || frames() >= config_.smoother.startup_frames)) DropOldNonKeyframes();
  if (frames() < window || (!started && frames() < config_.smoother.startup_frames)) return;
  while (frames() > window) MarginalizeNodesBefore(frame_index(2));
  MarginalizeNodesBefore(frame_index(1));
}

void Smoother::MarginalizeNodesBefore(size_t keep_from) {
  if (keep_from == 0 || keep_from >= graph_->nodes.size()) return;
  std::vector<int64_t> serials;
  std::set<int64_t> leaving;
  for (size_t i = 0; i < keep_from; ++i) {
    serials.push_back(graph_->nodes[i]->serial);
    leaving.insert(graph_->nodes[i]->serial);
  }
  std::vector<int64_t> feature_keys;
  for (const auto& [key, f] : graph_->features) {
    bool any_kept = false;
    for (int64_t s : f->observed_by) any_kept = any_kept || !leaving.count(s);
    // Filter-equivalent: features live as in the EKF, until their failed matches. A
    // Euclidean feature stays too when lost features are kept (UpdateFrame evicts them).
    if (any_kept || f->landmark || options_.filter_equivalent || KeepsWhenLost(*f)) continue;
    feature_keys.push_back(key);
  }
  if (options_.filter_equivalent) {
    Marginalize(serials, feature_keys);
    return;
  }
  RecordLeavingFrames(serials, feature_keys);
  for (size_t i = 0; i < keep_from; ++i) RecordDroppedFramesOf(*graph_->nodes[i]);
  // Marginalising leaves the marginals of what stays as they were: the joint covariance
  // just computed holds until the window next changes.
  JointCovariance kept = std::move(joint_);
  Marginalize(serials, feature_keys);
  joint_ = std::move(kept);
}

bool Smoother::IsKeyframe(const Node& node, bool needs_features, int shared, double mean_parallax_px) const {
  const SmootherConfig& c = config_.smoother;
  if (!c.keyframes || options_.filter_equivalent || last_keyframe_serial_ < 0 || needs_features) return true;
  if (node.t_ns - last_keyframe_ns_ >= std::llround(c.keyframe_max_interval_s * 1e9)) return true;
  return shared > 0 && mean_parallax_px >= c.keyframe_parallax_px;
}

void Smoother::DropOldNonKeyframes() {
  // Oldest first, so that each dropped frame's older neighbour is one that stays.
  size_t first_recent = graph_->nodes.size();
  int recent = 0;
  for (size_t i = graph_->nodes.size(); i-- > 0 && recent < config_.smoother.recent_frames;)
    if (graph_->nodes[i]->is_frame && ++recent == config_.smoother.recent_frames) first_recent = i;
  for (size_t i = 0; i < first_recent;) {
    Node& n = *graph_->nodes[i];
    if (!n.is_frame || n.keyframe) {
      ++i;
    } else if (DropFrame(i)) {
      --first_recent;
    } else {
      n.keyframe = true;
      ++i;
    }
  }
}

void Smoother::RecordDroppedFramesOf(const Node& anchor) {
  const State a = State::FromAmbient(anchor.x.data());
  for (auto it = dropped_.begin(); it != dropped_.end();) {
    if (it->anchor_serial != anchor.serial) {
      ++it;
      continue;
    }
    // T_W_F = T_W_A (T_W_A⁰)⁻¹ T_W_F⁰: the frame's pose relative to the anchor as at the drop.
    StateEstimate e = it->at_drop;
    const Eigen::Quaterniond q_rel = a.q_W_B * it->anchor_at_drop.q_W_B.conjugate();
    e.x.p_W_B = a.p_W_B + q_rel * (e.x.p_W_B - it->anchor_at_drop.p_W_B);
    e.x.q_W_B = (q_rel * e.x.q_W_B).normalized();
    RecordSmoothed(std::move(e));
    it = dropped_.erase(it);
  }
}

namespace {

/// The IMU steps and readings of an interval residual; false for any other residual.
bool IntervalOf(const ceres::CostFunction& cost, std::vector<ImuStep>* steps, std::vector<IntervalReading>* readings) {
  if (const auto* p = dynamic_cast<const ProcessFactor*>(&cost)) {
    *steps = p->steps();
    readings->clear();
    return true;
  }
  if (const auto* q = dynamic_cast<const InertialIntervalFactor*>(&cost)) {
    *steps = q->steps();
    *readings = q->readings();
    return true;
  }
  return false;
}

bool IsVisionResidual(const ceres::CostFunction& cost) {
  return dynamic_cast<const ReprojectionInverseDepthFactor*>(&cost) ||
         dynamic_cast<const ReprojectionEuclideanFactor*>(&cost);
}

bool IsReadingResidual(const ceres::CostFunction& cost) {
  return dynamic_cast<const GyroFactor*>(&cost) || dynamic_cast<const AccelDragFactor*>(&cost);
}

}  // namespace

bool Smoother::DropFrame(size_t i) {
  if (i == 0 || i + 1 >= graph_->nodes.size()) return false;
  Node& node = *graph_->nodes[i];
  const int64_t prev = graph_->nodes[i - 1]->serial, next = graph_->nodes[i + 1]->serial;
  const auto touches_node = [&](const Residual& r) {
    return std::any_of(r.blocks.begin(), r.blocks.end(),
                       [&](const BlockRef& b) { return b.kind == BlockKind::kNode && b.key == node.serial; });
  };
  std::vector<size_t> vision_idx;
  std::vector<ImuStep> steps_in, steps_out;
  std::vector<IntervalReading> readings_in, readings_out;
  int n_in = 0, n_out = 0, n_reading = 0;
  for (size_t j = 0; j < graph_->residuals.size(); ++j) {
    const Residual& r = *graph_->residuals[j];
    const auto on = [&](size_t k, int64_t serial) {
      return r.blocks.size() > k && r.blocks[k].kind == BlockKind::kNode && r.blocks[k].key == serial;
    };
    if (!touches_node(r)) continue;
    const bool pair = r.blocks.size() == 2;
    if (pair && on(0, prev) && on(1, node.serial) && IntervalOf(*r.cost, &steps_in, &readings_in)) {
      ++n_in;
    } else if (pair && on(0, node.serial) && on(1, next) && IntervalOf(*r.cost, &steps_out, &readings_out)) {
      ++n_out;
    } else if (r.blocks.size() == 1 && IsReadingResidual(*r.cost)) {
      ++n_reading;
    } else if (pair && on(0, node.serial) && r.blocks[1].kind == BlockKind::kFeature && IsVisionResidual(*r.cost)) {
      vision_idx.push_back(j);
    } else {
      return false;
    }
  }
  if (n_in != 1 || n_out != 1 || n_reading != (node.reading ? 2 : 0)) return false;
  // Its vision goes first; the marginals are then those the window keeps.
  graph_->RemoveResiduals(vision_idx);
  for (auto& [key, f] : graph_->features) f->observed_by.erase(node.serial);
  // One factorisation for the frame's fixed-lag covariance and for the newest node's and
  // the features' joint marginal (the next image's prediction): joining the intervals
  // below is the frame's marginalisation, which leaves the others' marginals as they are.
  std::vector<double*> targets = {node.x.data(), graph_->nodes.back()->x.data()};
  std::vector<int64_t> keys;
  for (const auto& [key, f] : graph_->features) {
    keys.push_back(key);
    targets.push_back(f->y.data());
  }
  const auto P = MarginalCovariance(*graph_->problem, graph_->BlocksInOrder(), targets);
  if (!P) ++counters_.covariance_failures;
  // The fixed-lag output, made when its older neighbour leaves (RecordDroppedFramesOf).
  DroppedFrame d;
  d.anchor_serial = prev;
  d.anchor_at_drop = State::FromAmbient(graph_->nodes[i - 1]->x.data());
  d.at_drop.t_ns = node.t_ns;
  d.at_drop.x = State::FromAmbient(node.x.data());
  if (P) d.at_drop.P = P->topLeftCorner<Tangent::kDim, Tangent::kDim>();
  dropped_.push_back(d);
  // One interval over both, with the frame's reading inside it.
  const int k_in = static_cast<int>(steps_in.size());
  std::vector<ImuStep> steps = steps_in;
  steps.insert(steps.end(), steps_out.begin(), steps_out.end());
  std::vector<IntervalReading> readings = readings_in;
  if (node.reading) {
    readings.push_back({k_in - 1, node.reading->w_B, node.reading->a_xy_B});
    ++counters_.imu_readings_in_intervals;
  }
  for (IntervalReading z : readings_out) {
    z.after_step += k_in;
    readings.push_back(z);
  }
  std::unique_ptr<ceres::CostFunction> joined = MakeInterval(steps, readings, d.anchor_at_drop);
  std::vector<size_t> inertial_idx;  // all that touches the frame now
  for (size_t j = 0; j < graph_->residuals.size(); ++j)
    if (touches_node(*graph_->residuals[j])) inertial_idx.push_back(j);
  graph_->RemoveResiduals(inertial_idx);
  AddResidual(std::move(joined), nullptr, {{BlockKind::kNode, prev}, {BlockKind::kNode, next}});
  // The batch's final solve has the original intervals and readings.
  graph_->residuals.back()->summary = true;
  graph_->RemoveNode(node.serial);
  prediction_.valid = false;
  covariance_stale_ = true;
  if (P) KeepJointCovariance(*P, Tangent::kDim, std::move(keys));
  ++counters_.frames_dropped;
  counters_.observations_dropped += static_cast<int64_t>(vision_idx.size());
  return true;
}

void Smoother::RecordSmoothed(StateEstimate e) {
  const auto at = std::upper_bound(history_.begin(), history_.end(), e.t_ns,
                                   [](int64_t t, const StateEstimate& h) { return t < h.t_ns; });
  history_.insert(at, std::move(e));
}

bool Smoother::KeepsWhenLost(const Feature& f) const {
  return config_.smoother.keep_lost_features && !options_.filter_equivalent && f.dim == 3 && !f.landmark;
}

bool Smoother::EvictOldestLostFeature() {
  const Feature* victim = nullptr;
  for (const auto& [key, f] : graph_->features) {
    if (!f->observed_by.empty() || !KeepsWhenLost(*f) ||
        std::find(leaving_features_.begin(), leaving_features_.end(), key) != leaving_features_.end())
      continue;
    if (!victim || f->last_seen_ns < victim->last_seen_ns) victim = f.get();
  }
  if (!victim) return false;
  Marginalize({}, {victim->key});
  return true;
}

void Smoother::Marginalize(const std::vector<int64_t>& node_serials, const std::vector<int64_t>& feature_keys) {
  const window::Fold fold = window::CollectFold(*graph_, [&](const BlockRef& b) {
    const auto& v = b.kind == BlockKind::kNode ? node_serials : feature_keys;
    return std::find(v.begin(), v.end(), b.key) != v.end();
  });
  Eigen::MatrixXd A;
  Eigen::VectorXd r;
  graph_->LinearizeRows(fold.residuals, fold.Order(), &A, &r);
  const Eigen::MatrixXd prior_rows = window::FoldLeadingColumns(A, r, fold.LeavingDim(*graph_));
  graph_->RemoveResiduals(fold.residuals);
  AddMarginalizationPrior(prior_rows, fold.kept);
  for (int64_t key : feature_keys) {
    graph_->RemoveFeature(key);
    ++counters_.features_marginalized;
  }
  for (int64_t s : node_serials) {
    graph_->RemoveNode(s);
    ++counters_.nodes_marginalized;
  }
}

void Smoother::RelinearizeNewestNode() {
  const int64_t newest = graph_->nodes.back()->serial;
  const window::Fold fold =
      window::CollectFold(*graph_, [&](const BlockRef& b) { return b.kind == BlockKind::kNode && b.key == newest; });
  Eigen::MatrixXd A;
  Eigen::VectorXd r;
  const std::vector<BlockRef> blocks = fold.Order();
  graph_->LinearizeRows(fold.residuals, blocks, &A, &r);
  const Eigen::MatrixXd rows = window::FoldLeadingColumns(A, r, 0);  // nothing leaves: only compressed
  graph_->RemoveResiduals(fold.residuals);
  AddMarginalizationPrior(rows, blocks);
}

void Smoother::AddMarginalizationPrior(const Eigen::MatrixXd& rows, const std::vector<BlockRef>& blocks) {
  const int n = static_cast<int>(rows.cols()) - 1;
  // Nothing left for the kept blocks (the leaving ones absorbed every row): no prior.
  if (rows.rows() == 0 || n == 0 || rows.leftCols(n).cwiseAbs().maxCoeff() == 0) return;
  std::vector<PriorBlock> prior_blocks;
  for (const auto& blk : blocks) prior_blocks.push_back(PriorBlockAt(blk));
  auto prior = std::make_unique<MarginalizationPriorFactor>(prior_blocks, rows.leftCols(n), rows.col(n));
  if (!prior->prior().FullRank()) ++counters_.prior_rank_deficiencies;
  AddResidual(std::move(prior), nullptr, blocks);
  graph_->residuals.back()->summary = true;
}

void Smoother::RecordLeavingFrames(const std::vector<int64_t>& serials,
                                   const std::vector<int64_t>& leaving_feature_keys) {
  std::vector<const Node*> frames;
  for (int64_t s : serials)
    if (const Node& n = graph_->NodeBySerial(s); n.is_frame) frames.push_back(&n);
  if (frames.empty()) return;
  std::vector<double*> targets;
  for (const Node* n : frames) targets.push_back(const_cast<double*>(n->x.data()));
  // With the newest node and the features that stay, in the same factorisation: their
  // joint marginal is what the next image's feature prediction needs (kept in joint_).
  const bool with_newest = graph_->nodes.back()->serial != frames.back()->serial;
  std::vector<int64_t> kept_keys;
  if (with_newest) {
    targets.push_back(graph_->nodes.back()->x.data());
    for (const auto& [key, f] : graph_->features) {
      if (std::find(leaving_feature_keys.begin(), leaving_feature_keys.end(), key) != leaving_feature_keys.end())
        continue;
      kept_keys.push_back(key);
      targets.push_back(f->y.data());
    }
  }
  const auto P = MarginalCovariance(*graph_->problem, graph_->BlocksInOrder(), targets);
  if (!P) ++counters_.covariance_failures;
  for (size_t i = 0; i < frames.size(); ++i) {
    StateEstimate e;
    e.t_ns = frames[i]->t_ns;
    e.x = State::FromAmbient(frames[i]->x.data());
    if (P) e.P = P->block<Tangent::kDim, Tangent::kDim>(Tangent::kDim * i, Tangent::kDim * i);
    RecordSmoothed(e);
  }
  if (with_newest && P)
    KeepJointCovariance(*P, Tangent::kDim * static_cast<Eigen::Index>(frames.size()), std::move(kept_keys));
}

void Smoother::KeepJointCovariance(const Eigen::MatrixXd& P, Eigen::Index k0, std::vector<int64_t> feature_keys) {
  newest_covariance_ = P.block<Tangent::kDim, Tangent::kDim>(k0, k0);
  covariance_stale_ = false;
  joint_.valid = true;
  joint_.newest_serial = graph_->nodes.back()->serial;
  joint_.feature_keys = std::move(feature_keys);
  joint_.P = P.bottomRightCorner(P.rows() - k0, P.cols() - k0);
}

WindowInformation Smoother::Information() {
  std::vector<BlockRef> order;
  for (const auto& n : graph_->nodes) order.push_back({BlockKind::kNode, n->serial});
  for (const auto& [key, f] : graph_->features) order.push_back({BlockKind::kFeature, key});
  std::vector<size_t> all(graph_->residuals.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  Eigen::MatrixXd A;
  Eigen::VectorXd r;
  graph_->LinearizeRows(all, order, &A, &r);
  WindowInformation info;
  info.H = A.transpose() * A;
  info.N = Eigen::MatrixXd::Zero(A.cols(), 4);
  const Eigen::Vector3d e_z = Eigen::Vector3d::UnitZ();
  Eigen::Index row = 0;
  for (const auto& n : graph_->nodes) {
    const State x = State::FromAmbient(n->x.data());
    info.N.block<3, 3>(row + Tangent::kP, 0).setIdentity();
    // Yaw ψ about z of W: p -> R_z p, R_WB -> R_z R_WB (right perturbation R_WBᵀ e_z ψ);
    // velocity, rates and biases are in B and stay.
    info.N.block<3, 1>(row + Tangent::kP, 3) = e_z.cross(x.p_W_B);
    info.N.block<3, 1>(row + Tangent::kTheta, 3) = x.q_W_B.conjugate() * e_z;
    row += Tangent::kDim;
  }
  for (const auto& [key, f] : graph_->features) {
    info.N.block<3, 3>(row, 0).setIdentity();
    info.N.block<3, 1>(row, 3) = e_z.cross(Eigen::Vector3d(f->y.head<3>()));
    if (f->dim == 6) {
      // The ray's angles follow m -> R_z m: δm = e_z × m = M δ(θ, φ) with M = ∂m/∂(θ, φ),
      // whose columns are orthogonal, |∂m/∂φ| = 1; on either branch of the angles.
      Eigen::Matrix<double, 3, 2> M;
      const Eigen::Vector3d m = InverseDepthRay<double>(f->y[3], f->y[4], &M);
      const Eigen::Vector3d dm = e_z.cross(m);
      info.N(row + 3, 3) = M.col(0).dot(dm) / M.col(0).squaredNorm();
      info.N(row + 4, 3) = M.col(1).dot(dm);
    }
    row += f->dim;
  }
  return info;
}

}  // namespace vif
