#include "vif/smoother/smoother.h"

#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <optional>
#include <set>

#include "vif/core/chi2.h"
#include "vif/core/error.h"
#include "vif/core/feature_selection.h"
#include "vif/core/imu_models.h"
#include "vif/core/vehicle_update.h"
#include "vif/factors/accel_drag_factor.h"
#include "vif/factors/gyro_factor.h"
#include "vif/factors/inverse_depth_anchor_factor.h"
#include "vif/factors/marginalization_prior_factor.h"
#include "vif/factors/reprojection_euclidean_factor.h"
#include "vif/factors/reprojection_inverse_depth_factor.h"
#include "vif/factors/robust_loss.h"
#include "vif/factors/state_prior_factor.h"
#include "vif/factors/zero_velocity_factor.h"
#include "vif/smoother/marginal_covariance.h"
#include "vision_consistency.h"
#include "window_graph.h"

namespace vif {

Smoother::Smoother(const Config& config, const SmootherOptions& options)
    : config_(config), options_(options), model_(ProcessModelParams::FromConfig(config)) {
  extrinsics_.R_B_C = config.camera.q_B_C.normalized().toRotationMatrix();
  extrinsics_.p_B_C = config.camera.p_B_C;
  gyro_sigma_ = config.imu.gyro_noise_density * std::sqrt(config.imu.rate_hz);
  vision_gate_ = config.smoother.vision_gate_probability < 1 ? Chi2Quantile(config.smoother.vision_gate_probability, 2)
                                                             : std::numeric_limits<double>::infinity();
  imu_gate_ = config.smoother.imu_gate_probability < 1 ? Chi2Quantile(config.smoother.imu_gate_probability, 5)
                                                       : std::numeric_limits<double>::infinity();
  graph_ = std::make_unique<window::Graph>(options.batch);
  consistency_ = std::make_unique<VisionConsistency>(
      vision_gate_, static_cast<double>(config.camera.intrinsics.width) * config.camera.intrinsics.height);
}

Smoother::~Smoother() = default;

int Smoother::window_nodes() const { return static_cast<int>(graph_->nodes.size()); }

std::string Smoother::Name() const {
  if (options_.batch) return "batch";
  return options_.filter_equivalent ? "smoother-filter-equivalent" : "smoother";
}

Smoother::Node& Smoother::AddNode(int64_t t_ns, bool is_frame) {
  auto n = std::make_unique<Node>();
  n->serial = next_serial_++;
  n->t_ns = t_ns;
  n->is_frame = is_frame;
  graph_->nodes.push_back(std::move(n));
  prediction_.valid = false;
  covariance_stale_ = true;
  Node& node = *graph_->nodes.back();
  graph_->problem->AddParameterBlock(node.x.data(), Ambient::kDim, &manifold_);
  return node;
}

void Smoother::AddResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                           std::vector<BlockRef> blocks) {
  joint_.valid = false;
  graph_->AddResidual(std::move(cost), std::move(loss), std::move(blocks));
}

void Smoother::AddVisionResidual(std::unique_ptr<ceres::CostFunction> cost, std::unique_ptr<ceres::LossFunction> loss,
                                 std::vector<BlockRef> blocks) {
  if (!options_.filter_equivalent) {
    AddResidual(std::move(cost), std::move(loss), std::move(blocks));
    return;
  }
  // The EKF linearises a measurement once, at the predicted state, and keeps that
  // Jacobian in its covariance: the residual becomes its linearisation here.
  Eigen::VectorXd r;
  std::vector<Eigen::MatrixXd> J_t;
  if (!graph_->LinearizeAtCurrent(*cost, blocks, &r, &J_t))
    throw EstimatorError("smoother: a vision residual is not defined at the predicted state");
  std::vector<PriorBlock> prior_blocks;
  int cols = 0;
  for (size_t k = 0; k < blocks.size(); ++k) {
    prior_blocks.push_back(PriorBlockAt(blocks[k]));
    cols += static_cast<int>(J_t[k].cols());
  }
  Eigen::MatrixXd J(r.size(), cols);
  for (size_t k = 0, c = 0; k < J_t.size(); c += J_t[k].cols(), ++k) J.middleCols(c, J_t[k].cols()) = J_t[k];
  AddResidual(std::make_unique<MarginalizationPriorFactor>(prior_blocks, J, r), nullptr, std::move(blocks));
}

PriorBlock Smoother::PriorBlockAt(const BlockRef& b) {
  const double* d = graph_->BlockData(b);
  if (b.kind == BlockKind::kNode) return PriorBlock::StateBlock(Eigen::Map<const AmbientVector<double>>(d));
  return PriorBlock::VectorBlock(Eigen::Map<const Eigen::VectorXd>(d, graph_->features.at(b.key)->dim));
}

void Smoother::Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) {
  t_ns_ = t_ns;
  Node& n = AddNode(t_ns, false);
  x0.ToAmbient(n.x.data());
  AddResidual(StatePriorFactor::FromCovariance(x0, P0), nullptr, {{BlockKind::kNode, n.serial}});
  newest_covariance_ = P0;
  covariance_stale_ = false;
}

void Smoother::Propagate(const BodyImu<double>& u, double dt) {
  pending_.push_back({u, dt});
  t_ns_ += static_cast<int64_t>(std::llround(dt * 1e9));
}

Smoother::Node& Smoother::AddNodeFromPending(int64_t t_ns, bool is_frame) {
  const Node& prev = *graph_->nodes.back();
  const State x_prev = State::FromAmbient(prev.x.data());
  // A reading at the interval's end belongs to the new node itself.
  std::optional<IntervalReading> at_end;
  if (!pending_readings_.empty() && pending_readings_.back().after_step == static_cast<int>(pending_.size()) - 1) {
    at_end = pending_readings_.back();
    pending_readings_.pop_back();
  }
  State x_pred;
  std::unique_ptr<ceres::CostFunction> interval = MakeInterval(pending_, pending_readings_, x_prev, &x_pred);
  counters_.imu_readings_in_intervals += static_cast<int64_t>(pending_readings_.size());
  const int64_t prev_serial = prev.serial;
  // Between solves the running prediction has already taken in the readings it accepted:
  // a better first value for the node than the bare prediction, and it goes on from here.
  // (Filter-equivalent: the node starts at the bare prediction, as the EKF linearises.)
  const bool carry = !options_.filter_equivalent && prediction_.valid && prediction_.steps == pending_.size();
  const Prediction carried = prediction_;
  Node& node = AddNode(t_ns, is_frame);
  (carry ? carried.x : x_pred).ToAmbient(node.x.data());
  if (carry) {
    prediction_ = carried;
    prediction_.steps = 0;
  }
  AddResidual(std::move(interval), nullptr, {{BlockKind::kNode, prev_serial}, {BlockKind::kNode, node.serial}});
  pending_.clear();
  pending_readings_.clear();
  if (at_end) AddReadingFactors(node.serial, at_end->w_B, at_end->a_xy_B);
  // Filter-equivalent: predict first (marginalise the old node at its filtered value,
  // as the EKF does), then update, so no old node is ever smoothed.
  if (options_.filter_equivalent) MarginalizeOldNodes();
  return *graph_->nodes.back();
}

std::unique_ptr<ceres::CostFunction> Smoother::MakeInterval(const std::vector<ImuStep>& steps,
                                                            const std::vector<IntervalReading>& readings,
                                                            const State& x_lin, State* x_end) const {
  if (readings.empty()) {
    auto process = std::make_unique<ProcessFactor>(model_, steps, x_lin);
    if (x_end) *x_end = process->Predict(x_lin);
    return process;
  }
  const IntervalReadingNoise noise{gyro_sigma_, config_.model.accel_xy_sigma, model_.k1};
  auto interval = std::make_unique<InertialIntervalFactor>(model_, steps, readings, noise, x_lin);
  if (x_end) *x_end = interval->Predict(x_lin);
  return interval;
}

void Smoother::AddReadingFactors(int64_t serial, const Eigen::Vector3d& w_B, const Eigen::Vector2d& a_xy_B) {
  for (auto& n : graph_->nodes)
    if (n->serial == serial) n->reading = IntervalReading{0, w_B, a_xy_B};
  AddResidual(std::make_unique<GyroFactor>(w_B, gyro_sigma_), nullptr, {{BlockKind::kNode, serial}});
  AddResidual(std::make_unique<AccelDragFactor>(a_xy_B, model_.k1, config_.model.accel_xy_sigma), nullptr,
              {{BlockKind::kNode, serial}});
}

void Smoother::UpdateImu(const BodyImu<double>& u) {
  const bool drag = model_.kind == ProcessModelKind::kDrag;
  const int stride = config_.smoother.state_stride;
  ++imu_since_node_;
  const bool new_node = options_.filter_equivalent || (stride > 0 && imu_since_node_ >= stride);
  const bool use = drag && AcceptReading(u);
  if (!new_node || pending_.empty()) {
    if (!use) return;
    if (pending_.empty()) {
      AddReadingFactors(graph_->nodes.back()->serial, u.w_B, u.a_B.head<2>());
    } else {
      pending_readings_.push_back({static_cast<int>(pending_.size()) - 1, u.w_B, u.a_B.head<2>()});
    }
    return;
  }
  const Node& node = AddNodeFromPending(t_ns_, false);
  imu_since_node_ = 0;
  if (use) AddReadingFactors(node.serial, u.w_B, u.a_B.head<2>());
  if (options_.filter_equivalent) {
    Solve(1, config_.smoother.function_tolerance);
    covariance_stale_ = true;
    MarginalizeOldNodes();
  }
}

void Smoother::UpdateStandstill(double sigma_v_m_s) {
  if (!pending_.empty()) {
    AddNodeFromPending(t_ns_, false);
    imu_since_node_ = 0;
  } else if (options_.filter_equivalent) {
    RelinearizeNewestNode();  // its second update: from the updated values, as the EKF's
  }
  AddResidual(std::make_unique<ZeroVelocityFactor>(sigma_v_m_s), nullptr,
              {{BlockKind::kNode, graph_->nodes.back()->serial}});
  ++counters_.standstill_updates;
  if (options_.filter_equivalent) {
    // The EKF applies it as its own update.
    Solve(1, config_.smoother.function_tolerance);
    covariance_stale_ = true;
    MarginalizeOldNodes();
  }
}

std::optional<int> Smoother::MinTracked() const {
  return options_.filter_equivalent ? config_.features.min_tracked : WindowMinTracked(config_);
}

FrameReport Smoother::UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) {
  FrameReport report;
  // The χ² gate needs each feature's predicted pixel and S at this stamp: the front end
  // asked for them already when it tracked this image; known associations ask here.
  const bool gate = options_.vision && !std::isinf(vision_gate_) && !obs.empty();
  if (gate && predicted_.t_ns != t_ns) PredictFeatures();
  // The matched features' νᵀS⁻¹ν say whether S still explains the images; while it does
  // not, the gate picks an image's inliers only where chance would not explain them, and
  // otherwise its consensus does.
  const bool judge = gate && !options_.filter_equivalent;
  const bool distrusting = judge && consistency_->distrusting();
  const bool updated_node = pending_.empty();  // the reading at this stamp has updated it
  if (!updated_node) {
    AddNodeFromPending(t_ns, true);
    imu_since_node_ = 0;
  } else {
    graph_->nodes.back()->is_frame = true;
  }
  Node& node = *graph_->nodes.back();
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const double sigma_px = config_.camera.pixel_sigma;
  const auto loss = [&]() -> std::unique_ptr<ceres::LossFunction> {
    if (options_.filter_equivalent) return nullptr;
    return MakeLoss(config_.smoother.loss, config_.smoother.loss_scale_px / sigma_px);
  };

  node.keyframe = !options_.vision;  // without vision every frame stays (IsKeyframe below otherwise)
  std::vector<bool> tracked(obs.size(), false);
  std::vector<int64_t> initialised_now;
  if (options_.vision) {
    struct Accepted {
      size_t obs_index;
      Feature* feature;
      std::unique_ptr<ceres::CostFunction> cost;
      bool refused_by_gate;  // while S is distrusted, the consensus may take it still
    };
    std::vector<Accepted> accepted;
    for (size_t i = 0; i < obs.size(); ++i) {
      const auto it = graph_->live_keys.find(obs[i].id);
      if (it == graph_->live_keys.end()) continue;
      Feature& f = *graph_->features.at(it->second);
      ++report.matched;
      bool refused_by_gate = false;
      if (gate) {
        const auto p = predicted_.by_id.find(obs[i].id);
        if (p != predicted_.by_id.end()) {
          const FeaturePrediction& fp = p->second.prediction;
          const Eigen::Vector2d nu = obs[i].uv - fp.uv;
          const double nis = nu.dot(fp.S.ldlt().solve(nu));
          refused_by_gate = judge ? !consistency_->Judge(nis, fp.S) : nis > vision_gate_;
          if (refused_by_gate && !distrusting) {
            ++report.rejected_gate;
            continue;
          }
        }
      }
      std::unique_ptr<ceres::CostFunction> cost;
      if (f.dim == 6)
        cost = std::make_unique<ReprojectionInverseDepthFactor>(obs[i].uv, cam, extrinsics_, sigma_px);
      else
        cost = std::make_unique<ReprojectionEuclideanFactor>(obs[i].uv, cam, extrinsics_, sigma_px);
      double r[2];
      const double* params[2] = {node.x.data(), f.y.data()};
      if (!cost->Evaluate(params, r, nullptr)) {
        ++report.behind_camera;
        ++counters_.observations_not_projectable;
        continue;
      }
      accepted.push_back({i, &f, std::move(cost), refused_by_gate});
    }
    constexpr int kPassedOneIn = 4;  // the image is refused when under 1 in 4 pass
    const int judged = static_cast<int>(accepted.size()) + report.rejected_gate;
    if (distrusting) {
      // S distrusted: the gate decides an image only when it agrees with the state beyond
      // chance; any other is used on its consensus, as the EKF's RANSAC decides, and
      // without one not at all.
      const bool agrees = consistency_->Agrees();
      std::vector<bool> use(accepted.size(), false);
      if (agrees) {
        for (size_t k = 0; k < accepted.size(); ++k) use[k] = !accepted[k].refused_by_gate;
      } else {
        std::vector<std::pair<int64_t, Eigen::Vector2d>> observed;
        for (const Accepted& a : accepted) observed.emplace_back(obs[a.obs_index].id, obs[a.obs_index].uv);
        for (const size_t k : Consensus(observed)) use[k] = true;
      }
      std::vector<Accepted> kept;
      for (size_t k = 0; k < accepted.size(); ++k) {
        if (use[k])
          kept.push_back(std::move(accepted[k]));
        else
          ++(agrees ? report.rejected_gate : report.rejected_ransac);
      }
      accepted = std::move(kept);
      if (accepted.empty() && judged >= VisionConsistency::kMinJudged) {
        report.all_outliers = true;
        ++counters_.images_without_consensus;
      }
    } else if (!options_.filter_equivalent && judged >= VisionConsistency::kMinJudged &&
               kPassedOneIn * static_cast<int>(accepted.size()) < judged) {
      // As the EKF's RANSAC finding no support: when the gate refuses three in four of the
      // matched features or more, the image disagrees with the state (a burst of outliers),
      // and nothing of it is used, not even the few that passed by chance, which would
      // otherwise seed new features on outliers; its refusals are not held against the
      // features either, so they are there to match again when the burst ends.
      report.all_outliers = true;
      report.rejected_gate = judged;
      accepted.clear();
    }
    if (judge) {
      consistency_->EndImage();
      counters_.vision_distrust_episodes = consistency_->episodes();
    }
    int shared_with_keyframe = 0;  // matched in the last keyframe too
    double parallax_sum_px = 0;
    std::vector<std::pair<Feature*, Eigen::Vector2d>> matched_now;
    for (Accepted& a : accepted) {
      Feature& f = *a.feature;
      const Eigen::Vector2d& uv = obs[a.obs_index].uv;
      if (f.keyframe_serial >= 0 && f.keyframe_serial == last_keyframe_serial_) {
        ++shared_with_keyframe;
        parallax_sum_px += (uv - f.keyframe_uv).norm();
      }
      matched_now.emplace_back(&f, uv);
      AddVisionResidual(std::move(a.cost), loss(), {{BlockKind::kNode, node.serial}, {BlockKind::kFeature, f.key}});
      if (f.observed_by.empty() && KeepsWhenLost(f)) ++counters_.lost_features_rematched;
      f.observed_by.insert(node.serial);
      f.last_seen_ns = t_ns;
      f.failed = 0;
      f.unconfirmed = false;
      tracked[a.obs_index] = true;
      ++report.inliers;
    }
    // Filter-equivalent: the tracked features' update first, then the new features from
    // the updated node, as the EKF initialises them after its update (from the pre-update
    // node and in the same step, their parameters and cross covariance follow the node's
    // step only to first order: 3.2e-5 σ after two images, 2e-6 relative covariance).
    if (options_.filter_equivalent && report.inliers > 0) {
      if (updated_node) RelinearizeNewestNode();
      Solve(1, config_.smoother.function_tolerance);
      covariance_stale_ = true;
    }
    const State x = State::FromAmbient(node.x.data());
    // New inverse-depth features when fewer than the minimum are tracked.
    int n_tracked = static_cast<int>(std::count(tracked.begin(), tracked.end(), true));
    std::vector<bool> candidate(obs.size());
    for (size_t i = 0; i < obs.size(); ++i) candidate[i] = !graph_->live_keys.count(obs[i].id);
    const double rho0 = 1.0 / config_.features.mean_depth_m;
    const double sigma_rho = InverseDepthSigma(rho0, config_.features.min_depth_m);
    int n_active = static_cast<int>(graph_->features.size());
    const int min_tracked = *MinTracked();
    const int max_features = options_.filter_equivalent ? config_.features.max_in_state : WindowMaxFeatures(config_);
    node.keyframe = IsKeyframe(node, n_tracked < min_tracked && !report.all_outliers, shared_with_keyframe,
                               shared_with_keyframe > 0 ? parallax_sum_px / shared_with_keyframe : 0.0);
    if (node.keyframe) {
      last_keyframe_serial_ = node.serial;
      last_keyframe_ns_ = t_ns;
      for (auto& [f, uv] : matched_now) {
        f->keyframe_serial = node.serial;
        f->keyframe_uv = uv;
      }
    }
    for (const size_t pick : SpreadNewFeatures(obs, tracked, candidate)) {
      if (n_tracked >= min_tracked || report.all_outliers) break;
      if (n_active >= max_features) {
        if (!EvictOldestLostFeature()) break;
        ++report.evicted;
        --n_active;
      }
      const auto init = InitInverseDepth(x, extrinsics_, cam, obs[pick].uv, rho0);
      if (!init) continue;
      auto f = std::make_unique<Feature>();
      f->key = graph_->next_feature_key++;
      f->id = obs[pick].id;
      f->y = init->y;
      f->unconfirmed = distrusting;
      graph_->problem->AddParameterBlock(f->y.data(), 6);
      const int64_t key = f->key;
      f->observed_by.insert(node.serial);
      f->last_seen_ns = t_ns;
      f->keyframe_serial = node.serial;
      f->keyframe_uv = obs[pick].uv;
      graph_->live_keys[f->id] = key;
      graph_->features[key] = std::move(f);
      AddVisionResidual(
          std::make_unique<InverseDepthAnchorFactor>(extrinsics_, rho0, sigma_rho, options_.sigma_anchor_m), nullptr,
          {{BlockKind::kNode, node.serial}, {BlockKind::kFeature, key}});
      AddVisionResidual(std::make_unique<ReprojectionInverseDepthFactor>(obs[pick].uv, cam, extrinsics_, sigma_px),
                        nullptr, {{BlockKind::kNode, node.serial}, {BlockKind::kFeature, key}});
      ++report.initialised;
      ++n_tracked;
      ++n_active;
      initialised_now.push_back(obs[pick].id);
    }
  }
  if (options_.filter_equivalent && options_.vision) {
    // As the EKF: a feature not matched in max_failed_associations images is deleted
    // (here marginalised, after this image's update).
    std::set<int64_t> seen(initialised_now.begin(), initialised_now.end());
    for (size_t i = 0; i < obs.size(); ++i)
      if (tracked[i]) seen.insert(obs[i].id);
    for (auto& [key, f] : graph_->features) {
      if (f->dim != 6) continue;
      f->failed = seen.count(f->id) ? 0 : f->failed + 1;
      if (f->failed >= config_.features.max_failed_associations) leaving_features_.push_back(key);
    }
  }
  if (options_.vision && !options_.filter_equivalent && config_.smoother.keep_lost_features &&
      predicted_.t_ns == t_ns && (!report.all_outliers || distrusting)) {
    // As the EKF: a feature predicted in view but not matched (or refused by the gate) in
    // max_failed_associations images is deleted (marginalised after this image's solve).
    // While S is distrusted, an image refused for want of a consensus counts against the
    // inverse-depth features, whose depth no image settled: those seeded on garbage go,
    // rather than holding every later image to them (their tracks may go on for seconds),
    // and the window seeds new ones from its state. The Euclidean points stay, to be
    // matched again when the images agree with the state.
    std::set<int64_t> matched;
    for (size_t i = 0; i < obs.size(); ++i)
      if (tracked[i]) matched.insert(obs[i].id);
    for (auto& [key, f] : graph_->features) {
      if (f->landmark || matched.count(f->id) || !predicted_.by_id.count(f->id)) continue;
      if (report.all_outliers && f->dim != 6) continue;
      if (++f->failed >= config_.features.max_failed_associations) leaving_features_.push_back(key);
    }
  }
  report.vision_update = report.inliers > 0;
  if (options_.filter_equivalent) {
    // Updated above; a new feature's residuals vanish at its initial values (no step), as
    // the EKF's augmentation leaves its state as it is.
    if (report.initialised > 0) covariance_stale_ = true;
  } else {
    if (counters_.nodes_marginalized == 0) {
      Solve(config_.smoother.startup_max_iterations, config_.smoother.startup_function_tolerance);
    } else {
      Solve(config_.smoother.max_iterations, config_.smoother.function_tolerance);
    }
    covariance_stale_ = true;
    MarginalizeOldNodes();
    ConvertSettledFeatures(&report);
  }
  // Those the window's slide marginalised already have gone.
  leaving_features_.erase(std::remove_if(leaving_features_.begin(), leaving_features_.end(),
                                         [&](int64_t key) { return !graph_->features.count(key); }),
                          leaving_features_.end());
  if (!leaving_features_.empty()) {
    report.deleted += static_cast<int>(leaving_features_.size());
    Marginalize({}, leaving_features_);
    leaving_features_.clear();
    covariance_stale_ = true;
  }
  report.in_state = static_cast<int>(graph_->features.size());
  return report;
}

void Smoother::AddEuclideanLandmark(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X) {
  auto f = std::make_unique<Feature>();
  f->key = graph_->next_feature_key++;
  f->id = id;
  f->dim = 3;
  f->landmark = true;
  f->y.head<3>() = X_W;
  graph_->problem->AddParameterBlock(f->y.data(), 3);
  const int64_t key = f->key;
  graph_->live_keys[id] = key;
  graph_->features[key] = std::move(f);
  const Eigen::Matrix3d L = P_X.llt().matrixL();
  const Eigen::Matrix3d S = L.inverse();
  std::vector<PriorBlock> blocks = {PriorBlock::VectorBlock(X_W)};
  AddResidual(std::make_unique<MarginalizationPriorFactor>(blocks, S, Eigen::Vector3d::Zero()), nullptr,
              {{BlockKind::kFeature, key}});
}

void Smoother::Solve(int max_iterations, double function_tolerance) {
  ceres::Solver::Options o;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = function_tolerance;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.linear_solver_type = options_.batch ? config_.smoother.batch_linear_solver : config_.smoother.linear_solver;
  if (options_.filter_equivalent) {
    // One plain Gauss-Newton step: an LM damping of 1e-16 is none at all.
    o.linear_solver_type = ceres::DENSE_QR;
    o.initial_trust_region_radius = 1e16;
    o.max_trust_region_radius = 1e16;
    o.min_lm_diagonal = 1e-32;
    o.jacobi_scaling = false;
    // Always the step: no convergence test may end the solve before it (a zero-velocity
    // update on a filter already at rest has a tiny gradient).
    o.function_tolerance = 0;
    o.gradient_tolerance = 0;
    o.parameter_tolerance = 0;
  }
  ceres::Solver::Summary s;
  joint_.valid = false;
  ceres::Solve(o, graph_->problem.get(), &s);
  prediction_.valid = false;
  ++counters_.solves;
  counters_.iterations += static_cast<int64_t>(s.iterations.size()) - 1;
  if (s.termination_type == ceres::NO_CONVERGENCE && !options_.filter_equivalent) ++counters_.solves_at_iteration_cap;
}

void Smoother::UpdateCovariance() const {
  if (!covariance_stale_) return;
  covariance_stale_ = false;
  const auto P = MarginalCovariance(*graph_->problem, graph_->BlocksInOrder(), {graph_->nodes.back()->x.data()});
  if (P)
    newest_covariance_ = *P;
  else
    ++counters_.covariance_failures;  // keeps the last good covariance
}

StateEstimate Smoother::Current() const {
  UpdateCovariance();
  StateEstimate e;
  e.t_ns = graph_->nodes.back()->t_ns;
  e.x = State::FromAmbient(graph_->nodes.back()->x.data());
  e.P = newest_covariance_;
  return e;
}

void Smoother::Finish() {
  if (options_.filter_equivalent) return;
  if (!options_.batch) {
    // The nodes still in the window are smoothed by what the window holds, solved to
    // the batch's stopping rule (the online solves stop early to keep up).
    Solve(config_.smoother.batch_max_iterations, config_.smoother.batch_function_tolerance);
    std::vector<int64_t> serials;
    for (const auto& n : graph_->nodes) serials.push_back(n->serial);
    covariance_stale_ = false;
    RecordLeavingFrames(serials, {});
    for (const auto& n : graph_->nodes) RecordDroppedFramesOf(*n);
    return;
  }
  // The full batch: a fresh problem with every original factor (the folded ones and the
  // window's) from the sliding window's estimates; the marginalisation priors only
  // summarised the folded factors and are left out.
  std::move(graph_->nodes.begin(), graph_->nodes.end(), std::back_inserter(graph_->archived_nodes));
  graph_->nodes = std::move(graph_->archived_nodes);
  // Dropped frames were archived before older keyframes left: time order again.
  std::sort(graph_->nodes.begin(), graph_->nodes.end(),
            [](const auto& a, const auto& b) { return a->serial < b->serial; });
  for (auto& [key, f] : graph_->archived_features) graph_->features[key] = std::move(f);
  graph_->archived_features.clear();
  for (auto& r : graph_->residuals)
    if (!r->summary) graph_->archived_residuals.push_back(std::move(r));
  graph_->residuals.clear();
  // A track that comes back after its feature left the window is a new feature there; the
  // batch joins them again, since the track id says it is the same point: every feature
  // of a track with a Euclidean one becomes the first Euclidean one (its observations
  // Euclidean reprojections of that point, below). Tracks never settled stay apart, and so
  // do features seeded while the window distrusted its S and never used since: their one
  // pixel may be anything, and joined it would be an outlier of the point.
  std::map<int64_t, std::vector<int64_t>> keys_of_track;
  if (config_.smoother.batch_join_tracks)
    for (const auto& [key, f] : graph_->features)
      if (!f->landmark && !f->unconfirmed) keys_of_track[f->id].push_back(key);
  std::map<int64_t, int64_t> joined;  // feature key -> the key it becomes
  for (const auto& [id, keys] : keys_of_track) {
    const auto point =
        std::find_if(keys.begin(), keys.end(), [&](int64_t k) { return graph_->features.at(k)->dim == 3; });
    if (keys.size() < 2 || point == keys.end()) continue;
    for (int64_t k : keys)
      if (k != *point) joined[k] = *point;
  }
  for (auto& r : graph_->archived_residuals)
    for (BlockRef& b : r->blocks)
      if (const auto it = joined.find(b.key); b.kind == BlockKind::kFeature && it != joined.end()) b.key = it->second;
  for (const auto& [key, point] : joined) graph_->features.erase(key);
  counters_.features_joined = static_cast<int64_t>(joined.size());
  // A feature the window converted to Euclidean keeps that parametrisation: its
  // observations folded before the conversion become Euclidean reprojections, and its
  // anchor residual, which only fixed the free anchor, goes.
  const auto on_converted_feature = [&](const Residual& r) {
    if (r.blocks.size() != 2 || r.blocks[1].kind != BlockKind::kFeature) return false;
    const Feature& f = *graph_->features.at(r.blocks[1].key);
    return f.dim == 3 && !f.landmark;
  };
  std::vector<std::unique_ptr<Residual>> all;
  for (auto& r : graph_->archived_residuals) {
    const bool on_converted = on_converted_feature(*r);
    if (on_converted && dynamic_cast<const InverseDepthAnchorFactor*>(r->cost.get())) continue;
    if (const auto* rep = dynamic_cast<const ReprojectionInverseDepthFactor*>(r->cost.get()); on_converted && rep)
      r->cost = std::make_unique<ReprojectionEuclideanFactor>(rep->uv_px(), config_.camera.intrinsics, extrinsics_,
                                                              config_.camera.pixel_sigma);
    all.push_back(std::move(r));
  }
  graph_->archived_residuals.clear();
  graph_->problem = window::Graph::MakeProblem();
  for (const auto& n : graph_->nodes) graph_->problem->AddParameterBlock(n->x.data(), Ambient::kDim, &manifold_);
  for (const auto& [key, f] : graph_->features) graph_->problem->AddParameterBlock(f->y.data(), f->dim);
  // Each inverse-depth feature starts anchored exactly at its first camera: the window
  // estimated node and feature at different moments, and the anchor residual is stiff.
  for (const auto& r : all)
    if (dynamic_cast<const InverseDepthAnchorFactor*>(r->cost.get()))
      graph_->features.at(r->blocks[1].key)->y.head<3>() =
          CameraCentre(State::FromAmbient(graph_->NodeBySerial(r->blocks[0].key).x.data()), extrinsics_);
  for (auto& r : all) AddResidual(std::move(r->cost), std::move(r->loss), std::move(r->blocks));
  Solve(config_.smoother.batch_max_iterations, config_.smoother.batch_function_tolerance);
  history_.clear();
  for (const auto& n : graph_->nodes) {
    if (!n->is_frame) continue;
    StateEstimate e;
    e.t_ns = n->t_ns;
    e.x = State::FromAmbient(n->x.data());
    history_.push_back(e);
  }
}

std::vector<StateEstimate> Smoother::Smoothed() const { return history_; }

void Smoother::UpdatePrediction() {
  if (!prediction_.valid) {
    UpdateCovariance();
    prediction_.x = State::FromAmbient(graph_->nodes.back()->x.data());
    prediction_.P = newest_covariance_;
    prediction_.steps = 0;
    prediction_.valid = true;
  }
  for (; prediction_.steps < pending_.size(); ++prediction_.steps) {
    const ImuStep& st = pending_[prediction_.steps];
    PredictStateAndCovariance(model_, &prediction_.x, &prediction_.P, st.u, st.dt);
  }
}

bool Smoother::AcceptReading(const BodyImu<double>& u) {
  if (std::isinf(imu_gate_)) return true;
  UpdatePrediction();
  const ImuReadingPrediction pred = PredictImuReading(prediction_.x, prediction_.P, u.w_B, u.a_B.head<2>(), model_.k1,
                                                      gyro_sigma_, config_.model.accel_xy_sigma);
  const Eigen::LLT<Eigen::Matrix<double, 5, 5>> llt(pred.S);
  if (llt.info() != Eigen::Success || pred.nu.dot(llt.solve(pred.nu)) > imu_gate_) {
    ++counters_.imu_readings_gated;
    return false;
  }
  // The prediction follows the readings it accepts (as the EKF does), so the next one is
  // gated against an angular rate that is current, not one from the last node.
  UpdateVehicleState<5>(&prediction_.x, &prediction_.P, pred.nu, pred.PHt, llt);
  return true;
}

std::vector<std::pair<std::string, int64_t>> Smoother::Counters() const {
  return {{"solves", counters_.solves},
          {"iterations", counters_.iterations},
          {"solves_at_iteration_cap", counters_.solves_at_iteration_cap},
          {"nodes_marginalized", counters_.nodes_marginalized},
          {"features_marginalized", counters_.features_marginalized},
          {"features_converted", counters_.features_converted},
          {"imu_readings_in_intervals", counters_.imu_readings_in_intervals},
          {"observations_not_projectable", counters_.observations_not_projectable},
          {"prior_rank_deficiencies", counters_.prior_rank_deficiencies},
          {"covariance_failures", counters_.covariance_failures},
          {"imu_readings_gated", counters_.imu_readings_gated},
          {"standstill_updates", counters_.standstill_updates},
          {"lost_features_rematched", counters_.lost_features_rematched},
          {"features_joined", counters_.features_joined},
          {"vision_distrust_episodes", counters_.vision_distrust_episodes},
          {"images_without_consensus", counters_.images_without_consensus},
          {"frames_dropped", counters_.frames_dropped},
          {"observations_dropped", counters_.observations_dropped}};
}

std::vector<std::string> Smoother::ConfigWarnings() const {
  std::vector<std::string> w;
  const ceres::LinearSolverType solver =
      options_.batch ? config_.smoother.batch_linear_solver : config_.smoother.linear_solver;
  if (config_.smoother.state_stride > 0 && solver == ceres::DENSE_SCHUR)
    w.push_back(std::string("smoother.") + (options_.batch ? "batch_linear_solver" : "linear_solver") +
                " DENSE_SCHUR with state_stride " + std::to_string(config_.smoother.state_stride) +
                ": the states' reduced system is dense and grows with the IMU-rate states (stride 1: 2.6 s per "
                "image measured, against 0.2 s with SPARSE_NORMAL_CHOLESKY)");
  return w;
}

}  // namespace vif
