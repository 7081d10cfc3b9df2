#include "vif/smoother/smoother.h"

#include <ceres/solver.h>

#include <Eigen/Eigenvalues>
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
#include "vif/core/vehicle_cross_terms.h"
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

namespace vif {

struct Smoother::Node {
  int64_t serial = 0;
  int64_t t_ns = 0;
  AmbientVector<double> x;
  bool is_frame = false;
};

struct Smoother::Feature {
  int64_t key = 0;  ///< unique over the run (a track id can come back after its feature left)
  int64_t id = 0;   ///< the observations' track id
  int dim = 6;  ///< 6 inverse depth, 3 Euclidean
  Eigen::Matrix<double, 6, 1> y = Eigen::Matrix<double, 6, 1>::Zero();
  std::set<int64_t> observed_by;  ///< node serials with a residual on this feature
  int failed = 0;                 ///< filter-equivalent: consecutive images without a match
};

struct Smoother::Residual {
  ceres::ResidualBlockId id = nullptr;
  std::unique_ptr<ceres::CostFunction> cost;
  std::unique_ptr<ceres::LossFunction> loss;
  std::vector<BlockRef> blocks;
  bool summary = false;  ///< a marginalisation prior: summarises folded factors (not in the batch's final solve)
};

Smoother::Smoother(const Config& config, const SmootherOptions& options)
    : config_(config), options_(options), model_(ProcessModelParams::FromConfig(config)) {
  extrinsics_.R_B_C = config.camera.q_B_C.normalized().toRotationMatrix();
  extrinsics_.p_B_C = config.camera.p_B_C;
  gyro_sigma_ = config.imu.gyro_noise_density * std::sqrt(config.imu.rate_hz);
  vision_gate_ = config.smoother.vision_gate_probability < 1
                     ? Chi2Quantile(config.smoother.vision_gate_probability, 2)
                     : std::numeric_limits<double>::infinity();
  imu_gate_ = config.smoother.imu_gate_probability < 1
                  ? Chi2Quantile(config.smoother.imu_gate_probability, 5)
                  : std::numeric_limits<double>::infinity();
  problem_ = MakeProblem();
}

std::unique_ptr<ceres::Problem> Smoother::MakeProblem() {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.enable_fast_removal = true;
  return std::make_unique<ceres::Problem>(po);
}

Smoother::~Smoother() = default;

std::string Smoother::Name() const {
  if (options_.batch) return "batch";
  return options_.filter_equivalent ? "smoother-filter-equivalent" : "smoother";
}

Smoother::Node& Smoother::AddNode(int64_t t_ns, bool is_frame) {
  auto n = std::make_unique<Node>();
  n->serial = next_serial_++;
  n->t_ns = t_ns;
  n->is_frame = is_frame;
  nodes_.push_back(std::move(n));
  prediction_.valid = false;
  covariance_stale_ = true;
  Node& node = *nodes_.back();
  problem_->AddParameterBlock(node.x.data(), Ambient::kDim, &manifold_);
  return node;
}

double* Smoother::BlockData(const BlockRef& b) {
  if (b.kind == BlockKind::kFeature) return features_.at(b.key)->y.data();
  return const_cast<double*>(NodeBySerial(b.key).x.data());
}

void Smoother::AddResidual(std::unique_ptr<ceres::CostFunction> cost,
                           std::unique_ptr<ceres::LossFunction> loss, std::vector<BlockRef> blocks) {
  joint_.valid = false;
  auto r = std::make_unique<Residual>();
  std::vector<double*> ptrs;
  for (const auto& b : blocks) ptrs.push_back(BlockData(b));
  r->id = problem_->AddResidualBlock(cost.get(), loss.get(), ptrs);
  r->cost = std::move(cost);
  r->loss = std::move(loss);
  r->blocks = std::move(blocks);
  residuals_.push_back(std::move(r));
}

void Smoother::AddVisionResidual(std::unique_ptr<ceres::CostFunction> cost,
                                 std::unique_ptr<ceres::LossFunction> loss, std::vector<BlockRef> blocks) {
  if (!options_.filter_equivalent) {
    AddResidual(std::move(cost), std::move(loss), std::move(blocks));
    return;
  }
  // The EKF linearises a measurement once, at the predicted state, and keeps that
  // Jacobian in its covariance: the residual becomes its linearisation here.
  Eigen::VectorXd r;
  std::vector<Eigen::MatrixXd> J_t;
  if (!LinearizeAtCurrent(*cost, blocks, &r, &J_t))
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

bool Smoother::LinearizeAtCurrent(const ceres::CostFunction& cost, const std::vector<BlockRef>& blocks,
                                  Eigen::VectorXd* r, std::vector<Eigen::MatrixXd>* J_t) {
  const int rows = cost.num_residuals();
  std::vector<double*> params;
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J_amb;
  std::vector<double*> jac;
  for (size_t k = 0; k < blocks.size(); ++k) {
    params.push_back(BlockData(blocks[k]));
    J_amb.emplace_back(rows, cost.parameter_block_sizes()[k]);
  }
  for (auto& J : J_amb) jac.push_back(J.data());
  r->resize(rows);
  if (!cost.Evaluate(params.data(), r->data(), jac.data())) return false;
  J_t->clear();
  for (size_t k = 0; k < blocks.size(); ++k) {
    if (blocks[k].kind == BlockKind::kNode) J_t->push_back(J_amb[k] * PlusJacobian(State::FromAmbient(params[k])));
    else J_t->push_back(J_amb[k]);
  }
  return true;
}

PriorBlock Smoother::PriorBlockAt(const BlockRef& b) {
  const double* d = BlockData(b);
  if (b.kind == BlockKind::kNode) return PriorBlock::StateBlock(Eigen::Map<const AmbientVector<double>>(d));
  return PriorBlock::VectorBlock(Eigen::Map<const Eigen::VectorXd>(d, features_.at(b.key)->dim));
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
  const Node& prev = *nodes_.back();
  const State x_prev = State::FromAmbient(prev.x.data());
  // A reading at the interval's end belongs to the new node itself.
  std::optional<IntervalReading> at_end;
  if (!pending_readings_.empty() &&
      pending_readings_.back().after_step == static_cast<int>(pending_.size()) - 1) {
    at_end = pending_readings_.back();
    pending_readings_.pop_back();
  }
  std::unique_ptr<ceres::CostFunction> interval;
  State x_pred;
  if (pending_readings_.empty()) {
    auto process = std::make_unique<ProcessFactor>(model_, pending_, x_prev);
    x_pred = process->Predict(x_prev);
    interval = std::move(process);
  } else {
    const IntervalReadingNoise noise{gyro_sigma_, config_.model.accel_xy_sigma, model_.k1};
    counters_.imu_readings_in_intervals += static_cast<int64_t>(pending_readings_.size());
    auto factor = std::make_unique<InertialIntervalFactor>(model_, pending_, pending_readings_, noise, x_prev);
    x_pred = factor->Predict(x_prev);
    interval = std::move(factor);
  }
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
  AddResidual(std::move(interval), nullptr,
              {{BlockKind::kNode, prev_serial}, {BlockKind::kNode, node.serial}});
  pending_.clear();
  pending_readings_.clear();
  if (at_end) AddReadingFactors(node.serial, at_end->w_B, at_end->a_xy_B);
  // Filter-equivalent: predict first (marginalise the old node at its filtered value,
  // as the EKF does), then update, so no old node is ever smoothed.
  if (options_.filter_equivalent) MarginalizeOldNodes();
  return *nodes_.back();
}

void Smoother::AddReadingFactors(int64_t serial, const Eigen::Vector3d& w_B, const Eigen::Vector2d& a_xy_B) {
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
      AddReadingFactors(nodes_.back()->serial, u.w_B, u.a_B.head<2>());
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
  }
  AddResidual(std::make_unique<ZeroVelocityFactor>(sigma_v_m_s), nullptr, {{BlockKind::kNode, nodes_.back()->serial}});
  ++counters_.standstill_updates;
  if (options_.filter_equivalent) {
    // The EKF applies it as its own update.
    Solve(1, config_.smoother.function_tolerance);
    covariance_stale_ = true;
    MarginalizeOldNodes();
  }
}

FrameReport Smoother::UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) {
  FrameReport report;
  // The χ² gate needs each feature's predicted pixel and S at this stamp: the front end
  // asked for them already when it tracked this image; known associations ask here.
  const bool gate = options_.vision && !std::isinf(vision_gate_) && !obs.empty();
  if (gate && predicted_.t_ns != t_ns) PredictFeatures();
  if (!pending_.empty()) {
    AddNodeFromPending(t_ns, true);
    imu_since_node_ = 0;
  } else {
    nodes_.back()->is_frame = true;
  }
  Node& node = *nodes_.back();
  const State x = State::FromAmbient(node.x.data());
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const double sigma_px = config_.camera.pixel_sigma;
  const auto loss = [&]() -> std::unique_ptr<ceres::LossFunction> {
    if (options_.filter_equivalent) return nullptr;
    return MakeLoss(config_.smoother.loss, config_.smoother.loss_scale_px / sigma_px);
  };

  std::vector<bool> tracked(obs.size(), false);
  std::vector<int64_t> initialised_now;
  if (options_.vision) {
    for (size_t i = 0; i < obs.size(); ++i) {
      const auto it = live_keys_.find(obs[i].id);
      if (it == live_keys_.end()) continue;
      Feature& f = *features_.at(it->second);
      ++report.matched;
      if (gate) {
        const auto p = predicted_.by_id.find(obs[i].id);
        if (p != predicted_.by_id.end()) {
          const Eigen::Vector2d nu = obs[i].uv - p->second.uv;
          if (nu.dot(p->second.S.ldlt().solve(nu)) > vision_gate_) {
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
      AddVisionResidual(std::move(cost), loss(), {{BlockKind::kNode, node.serial}, {BlockKind::kFeature, f.key}});
      f.observed_by.insert(node.serial);
      tracked[i] = true;
      ++report.inliers;
    }
    // New inverse-depth features when fewer than the minimum are tracked.
    int n_tracked = static_cast<int>(std::count(tracked.begin(), tracked.end(), true));
    std::vector<bool> candidate(obs.size());
    for (size_t i = 0; i < obs.size(); ++i) candidate[i] = !live_keys_.count(obs[i].id);
    const double rho0 = 1.0 / config_.features.mean_depth_m;
    const double sigma_rho = InverseDepthSigma(rho0, config_.features.min_depth_m);
    int n_active = static_cast<int>(features_.size());
    for (const size_t pick : SpreadNewFeatures(obs, tracked, candidate)) {
      if (n_tracked >= config_.features.min_tracked || n_active >= config_.features.max_in_state) break;
      const auto init = InitInverseDepth(x, extrinsics_, cam, obs[pick].uv, rho0);
      if (!init) continue;
      auto f = std::make_unique<Feature>();
      f->key = next_feature_key_++;
      f->id = obs[pick].id;
      f->y = init->y;
      problem_->AddParameterBlock(f->y.data(), 6);
      const int64_t key = f->key;
      f->observed_by.insert(node.serial);
      live_keys_[f->id] = key;
      features_[key] = std::move(f);
      AddVisionResidual(std::make_unique<InverseDepthAnchorFactor>(extrinsics_, rho0, sigma_rho,
                                                                   options_.sigma_anchor_m),
                        nullptr, {{BlockKind::kNode, node.serial}, {BlockKind::kFeature, key}});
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
    for (auto& [key, f] : features_) {
      if (f->dim != 6) continue;
      f->failed = seen.count(f->id) ? 0 : f->failed + 1;
      if (f->failed >= config_.features.max_failed_associations) leaving_features_.push_back(key);
    }
  }
  report.vision_update = report.inliers > 0;
  // Nothing new to fuse (no vision, or no usable observation): the filter-equivalent
  // mode must not take an extra Gauss-Newton step the EKF does not take.
  const bool added = report.inliers > 0 || report.initialised > 0;
  if (added || !options_.filter_equivalent) {
    Solve(options_.filter_equivalent ? 1 : config_.smoother.max_iterations, config_.smoother.function_tolerance);
    covariance_stale_ = true;
    MarginalizeOldNodes();
  }
  if (!leaving_features_.empty()) {
    report.deleted += static_cast<int>(leaving_features_.size());
    Marginalize({}, leaving_features_);
    leaving_features_.clear();
    covariance_stale_ = true;
  }
  report.in_state = static_cast<int>(features_.size());
  return report;
}

void Smoother::AddEuclideanLandmark(int64_t id, const Eigen::Vector3d& X_W, const Eigen::Matrix3d& P_X) {
  auto f = std::make_unique<Feature>();
  f->key = next_feature_key_++;
  f->id = id;
  f->dim = 3;
  f->y.head<3>() = X_W;
  problem_->AddParameterBlock(f->y.data(), 3);
  const int64_t key = f->key;
  live_keys_[id] = key;
  features_[key] = std::move(f);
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
  const std::string& ls = options_.batch ? config_.smoother.batch_linear_solver : config_.smoother.linear_solver;
  o.linear_solver_type = ls == "SPARSE_SCHUR"  ? ceres::SPARSE_SCHUR
                         : ls == "DENSE_SCHUR" ? ceres::DENSE_SCHUR
                                               : ceres::SPARSE_NORMAL_CHOLESKY;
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
  ceres::Solve(o, problem_.get(), &s);
  prediction_.valid = false;
  ++counters_.solves;
  counters_.iterations += static_cast<int64_t>(s.iterations.size()) - 1;
}

void Smoother::MarginalizeOldNodes() {
  if (nodes_.size() < 2) return;
  if (options_.filter_equivalent) {
    MarginalizeNodesBefore(nodes_.size() - 1);
    return;
  }
  // Once the window has first held startup_frames image nodes, the oldest image node
  // leaves, with the nodes up to the next one, until window_frames remain; then the nodes
  // before the oldest image node. One image at a time gives the same prior as all at once,
  // at a fraction of the work when many leave (the startup, IMU-rate states).
  const int window = config_.smoother.window_frames;
  const auto frame_index = [&](int which) -> size_t {
    int seen = 0;
    for (size_t i = 0; i < nodes_.size(); ++i)
      if (nodes_[i]->is_frame && ++seen == which) return i;
    return nodes_.size();
  };
  const auto frames = [&] {
    return std::count_if(nodes_.begin(), nodes_.end(), [](const auto& n) { return n->is_frame; });
  };
  const bool started = counters_.nodes_marginalized > 0;
  if (frames() < window || (!started && frames() < config_.smoother.startup_frames)) return;
  while (frames() > window) MarginalizeNodesBefore(frame_index(2));
  MarginalizeNodesBefore(frame_index(1));
}

void Smoother::MarginalizeNodesBefore(size_t keep_from) {
  if (keep_from == 0 || keep_from >= nodes_.size()) return;
  std::vector<int64_t> serials;
  std::set<int64_t> leaving;
  for (size_t i = 0; i < keep_from; ++i) {
    serials.push_back(nodes_[i]->serial);
    leaving.insert(nodes_[i]->serial);
  }
  std::vector<int64_t> feature_keys;
  for (const auto& [key, f] : features_) {
    bool any_kept = false;
    for (int64_t s : f->observed_by) any_kept = any_kept || !leaving.count(s);
    // Filter-equivalent: features live as in the EKF, until their failed matches.
    if (!any_kept && f->dim == 6 && !options_.filter_equivalent) feature_keys.push_back(key);
  }
  if (options_.filter_equivalent) {
    Marginalize(serials, feature_keys);
    return;
  }
  RecordLeavingFrames(serials, feature_keys);
  // Marginalising leaves the marginals of what stays as they were: the joint covariance
  // just computed holds until the window next changes.
  JointCovariance kept = std::move(joint_);
  Marginalize(serials, feature_keys);
  joint_ = std::move(kept);
}

void Smoother::Marginalize(const std::vector<int64_t>& node_serials,
                           const std::vector<int64_t>& feature_keys) {
  const auto is_marg = [&](const BlockRef& b) {
    const auto& v = b.kind == BlockKind::kNode ? node_serials : feature_keys;
    return std::find(v.begin(), v.end(), b.key) != v.end();
  };
  // Residuals touching a leaving block, and the blocks they touch (leaving ones first).
  std::vector<size_t> res_idx;
  std::vector<BlockRef> marg_blocks, keep_blocks;
  const auto add_unique = [](std::vector<BlockRef>& v, const BlockRef& b) {
    for (const auto& x : v)
      if (x.kind == b.kind && x.key == b.key) return;
    v.push_back(b);
  };
  for (size_t i = 0; i < residuals_.size(); ++i) {
    const auto& r = *residuals_[i];
    if (std::none_of(r.blocks.begin(), r.blocks.end(), is_marg)) continue;
    res_idx.push_back(i);
    for (const auto& b : r.blocks) add_unique(is_marg(b) ? marg_blocks : keep_blocks, b);
  }
  std::vector<BlockRef> order = marg_blocks;
  order.insert(order.end(), keep_blocks.begin(), keep_blocks.end());
  const auto tangent_size = [&](const BlockRef& b) {
    return b.kind == BlockKind::kNode ? Tangent::kDim : features_.at(b.key)->dim;
  };
  std::vector<int> offset;
  int n = 0;
  for (const auto& b : order) {
    offset.push_back(n);
    n += tangent_size(b);
  }
  int m = 0;
  for (const auto& b : marg_blocks) m += tangent_size(b);

  // The leaving residuals' whitened Jacobian rows A = [A_m A_k] and residuals r, in
  // tangent coordinates at the current values.
  std::vector<Eigen::MatrixXd> row_blocks;
  std::vector<Eigen::VectorXd> res_blocks;
  int total_rows = 0;
  for (size_t ri : res_idx) {
    const Residual& r = *residuals_[ri];
    const int rows = r.cost->num_residuals();
    Eigen::VectorXd res;
    std::vector<Eigen::MatrixXd> J_t;
    if (!LinearizeAtCurrent(*r.cost, r.blocks, &res, &J_t)) continue;
    Eigen::MatrixXd J_all = Eigen::MatrixXd::Zero(rows, n);
    for (size_t k = 0; k < r.blocks.size(); ++k) {
      size_t pos = 0;
      while (!(order[pos].kind == r.blocks[k].kind && order[pos].key == r.blocks[k].key)) ++pos;
      J_all.middleCols(offset[pos], J_t[k].cols()) = J_t[k];
    }
    if (r.loss) {
      // IRLS weight of the robust loss at the current residual.
      double rho[3];
      r.loss->Evaluate(res.squaredNorm(), rho);
      const double w = std::sqrt(std::max(rho[1], 0.0));
      J_all *= w;
      res *= w;
    }
    row_blocks.push_back(std::move(J_all));
    res_blocks.push_back(std::move(res));
    total_rows += rows;
  }
  Eigen::MatrixXd A(total_rows, n);
  Eigen::VectorXd r_all(total_rows);
  for (size_t i = 0, row = 0; i < row_blocks.size(); row += row_blocks[i].rows(), ++i) {
    A.middleRows(row, row_blocks[i].rows()) = row_blocks[i];
    r_all.segment(row, res_blocks[i].size()) = res_blocks[i];
  }

  // Square-root marginalisation: a QR of A_m rotates the rows so that the last ones no
  // longer see the leaving blocks; they are the prior on the kept ones. No Hessian is
  // formed, so the condition number is not squared (tight process noise next to weak
  // marginals would otherwise cost ~1e-7 relative per slide).
  if (n > m && total_rows > 0) {
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A.leftCols(m));
    const int rank = static_cast<int>(qr.rank());
    Eigen::MatrixXd rest(total_rows, n - m + 1);
    rest << A.rightCols(n - m), r_all;
    rest = qr.householderQ().transpose() * rest;
    Eigen::MatrixXd tail = rest.bottomRows(total_rows - rank);
    // Compress to at most n - m rows (plus a constant) with a second QR.
    if (tail.rows() > n - m) {
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr2(tail.leftCols(n - m));
      tail = (qr2.householderQ().transpose() * tail).topRows(n - m).eval();
    }
    std::vector<PriorBlock> blocks;
    for (const auto& blk : keep_blocks) blocks.push_back(PriorBlockAt(blk));
    // Nothing left for the kept blocks (the leaving ones absorbed every row): no prior.
    std::unique_ptr<MarginalizationPriorFactor> prior;
    if (tail.rows() > 0 && tail.leftCols(n - m).cwiseAbs().maxCoeff() > 0) {
      prior = std::make_unique<MarginalizationPriorFactor>(blocks, tail.leftCols(n - m), tail.col(n - m));
      if (!prior->prior().FullRank()) ++counters_.prior_rank_deficiencies;
    }
    RemoveResiduals(res_idx);
    if (prior) {
      AddResidual(std::move(prior), nullptr, keep_blocks);
      residuals_.back()->summary = true;
    }
  } else {
    RemoveResiduals(res_idx);
  }
  for (int64_t key : feature_keys) {
    problem_->RemoveParameterBlock(features_.at(key)->y.data());
    live_keys_.erase(features_.at(key)->id);
    if (options_.batch) archived_features_[key] = std::move(features_.at(key));
    features_.erase(key);
    ++counters_.features_marginalized;
  }
  for (int64_t s : node_serials) {
    for (auto& [id, f] : features_) f->observed_by.erase(s);
    const auto it = std::find_if(nodes_.begin(), nodes_.end(), [&](const auto& nd) { return nd->serial == s; });
    problem_->RemoveParameterBlock((*it)->x.data());
    if (options_.batch) archived_nodes_.push_back(std::move(*it));
    nodes_.erase(it);
    ++counters_.nodes_marginalized;
  }
}

void Smoother::RemoveResiduals(const std::vector<size_t>& indices) {
  std::vector<bool> fold(residuals_.size(), false);
  for (size_t ri : indices) fold[ri] = true;
  std::vector<std::unique_ptr<Residual>> kept;
  for (size_t i = 0; i < residuals_.size(); ++i) {
    if (!fold[i]) {
      kept.push_back(std::move(residuals_[i]));
      continue;
    }
    problem_->RemoveResidualBlock(residuals_[i]->id);
    // The batch keeps every original factor for its final solve.
    if (options_.batch && !residuals_[i]->summary) archived_residuals_.push_back(std::move(residuals_[i]));
  }
  residuals_ = std::move(kept);
}

void Smoother::UpdateCovariance() const {
  if (!covariance_stale_) return;
  covariance_stale_ = false;
  const auto P = MarginalCovariance(*problem_, BlocksInOrder(), {nodes_.back()->x.data()});
  if (P) newest_covariance_ = *P;
  else ++counters_.covariance_failures;  // keeps the last good covariance
}

std::vector<double*> Smoother::BlocksInOrder() const {
  std::vector<double*> blocks;
  for (const auto& n : nodes_) blocks.push_back(const_cast<double*>(n->x.data()));
  for (const auto& [key, f] : features_) blocks.push_back(const_cast<double*>(f->y.data()));
  return blocks;
}

const Smoother::Node& Smoother::NodeBySerial(int64_t serial) const {
  for (const auto& n : nodes_)
    if (n->serial == serial) return *n;
  throw EstimatorError("smoother: internal error, node " + std::to_string(serial) + " is not in the window");
}

void Smoother::RecordLeavingFrames(const std::vector<int64_t>& serials,
                                   const std::vector<int64_t>& leaving_feature_keys) {
  std::vector<const Node*> frames;
  for (int64_t s : serials)
    if (const Node& n = NodeBySerial(s); n.is_frame) frames.push_back(&n);
  if (frames.empty()) return;
  std::vector<double*> targets;
  for (const Node* n : frames) targets.push_back(const_cast<double*>(n->x.data()));
  // With the newest node and the features that stay, in the same factorisation: their
  // joint marginal is what the next image's feature prediction needs (kept in joint_).
  const bool with_newest = nodes_.back()->serial != frames.back()->serial;
  std::vector<int64_t> kept_keys;
  if (with_newest) {
    targets.push_back(nodes_.back()->x.data());
    for (const auto& [key, f] : features_) {
      if (std::find(leaving_feature_keys.begin(), leaving_feature_keys.end(), key) != leaving_feature_keys.end())
        continue;
      kept_keys.push_back(key);
      targets.push_back(f->y.data());
    }
  }
  const auto P = MarginalCovariance(*problem_, BlocksInOrder(), targets);
  if (!P) ++counters_.covariance_failures;
  for (size_t i = 0; i < frames.size(); ++i) {
    StateEstimate e;
    e.t_ns = frames[i]->t_ns;
    e.x = State::FromAmbient(frames[i]->x.data());
    if (P) e.P = P->block<Tangent::kDim, Tangent::kDim>(Tangent::kDim * i, Tangent::kDim * i);
    history_.push_back(e);
  }
  if (with_newest && P) {
    const Eigen::Index k0 = Tangent::kDim * static_cast<Eigen::Index>(frames.size());
    newest_covariance_ = P->block<Tangent::kDim, Tangent::kDim>(k0, k0);
    covariance_stale_ = false;
    joint_.valid = true;
    joint_.newest_serial = nodes_.back()->serial;
    joint_.feature_keys = std::move(kept_keys);
    joint_.P = P->bottomRightCorner(P->rows() - k0, P->cols() - k0);
  }
}

StateEstimate Smoother::Current() const {
  UpdateCovariance();
  StateEstimate e;
  e.t_ns = nodes_.back()->t_ns;
  e.x = State::FromAmbient(nodes_.back()->x.data());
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
    for (const auto& n : nodes_) serials.push_back(n->serial);
    covariance_stale_ = false;
    RecordLeavingFrames(serials, {});
    return;
  }
  // The full batch: a fresh problem with every original factor (the folded ones and the
  // window's) from the sliding window's estimates; the marginalisation priors only
  // summarised the folded factors and are left out.
  std::move(nodes_.begin(), nodes_.end(), std::back_inserter(archived_nodes_));
  nodes_ = std::move(archived_nodes_);
  for (auto& [key, f] : archived_features_) features_[key] = std::move(f);
  archived_features_.clear();
  std::vector<std::unique_ptr<Residual>> all = std::move(archived_residuals_);
  for (auto& r : residuals_)
    if (!r->summary) all.push_back(std::move(r));
  residuals_.clear();
  problem_ = MakeProblem();
  for (const auto& n : nodes_) problem_->AddParameterBlock(n->x.data(), Ambient::kDim, &manifold_);
  for (const auto& [key, f] : features_) problem_->AddParameterBlock(f->y.data(), f->dim);
  // Each inverse-depth feature starts anchored exactly at its first camera: the window
  // estimated node and feature at different moments, and the anchor residual is stiff.
  for (const auto& r : all)
    if (dynamic_cast<const InverseDepthAnchorFactor*>(r->cost.get()))
      features_.at(r->blocks[1].key)->y.head<3>() =
          CameraCentre(State::FromAmbient(NodeBySerial(r->blocks[0].key).x.data()), extrinsics_);
  for (auto& r : all) AddResidual(std::move(r->cost), std::move(r->loss), std::move(r->blocks));
  Solve(config_.smoother.batch_max_iterations, config_.smoother.batch_function_tolerance);
  history_.clear();
  for (const auto& n : nodes_) {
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
    prediction_.x = State::FromAmbient(nodes_.back()->x.data());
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
  const ImuReadingPrediction pred = PredictImuReading(prediction_.x, prediction_.P, u.w_B, u.a_B.head<2>(),
                                                      model_.k1, gyro_sigma_, config_.model.accel_xy_sigma);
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

std::vector<FeaturePrediction> Smoother::PredictFeatures() {
  std::vector<FeaturePrediction> out;
  predicted_.t_ns = t_ns_;
  predicted_.by_id.clear();
  const Node& newest = *nodes_.back();
  State x = State::FromAmbient(newest.x.data());
  std::vector<double*> targets = {const_cast<double*>(newest.x.data())};
  std::vector<const Feature*> feats;
  std::vector<int64_t> keys;
  for (const auto& [key, f] : features_) {
    feats.push_back(f.get());
    keys.push_back(key);
    targets.push_back(f->y.data());
  }
  if (feats.empty()) return out;
  const bool reuse = joint_.valid && joint_.newest_serial == newest.serial && joint_.feature_keys == keys;
  const auto P =
      reuse ? std::optional<Eigen::MatrixXd>(joint_.P) : MarginalCovariance(*problem_, BlocksInOrder(), targets);
  if (!P) {
    ++counters_.covariance_failures;
    return out;
  }
  // The runner asks at the image stamp, before UpdateFrame: predict the newest node over
  // the pending IMU steps and the readings accepted at their stamps, as the EKF does; the
  // static features follow through the cross terms. (Without the readings, the angular
  // rate's random walk alone spreads the attitude, and S, tenfold.)
  Eigen::MatrixXd P_joint = *P;
  const int nf = static_cast<int>(P_joint.cols()) - Tangent::kDim;
  TangentMatrix P_xx = P_joint.topLeftCorner<Tangent::kDim, Tangent::kDim>();
  VehicleCrossTerms cross;
  size_t next_reading = 0;
  for (size_t i = 0; i < pending_.size(); ++i) {
    cross.Propagate(PredictStateAndCovariance(model_, &x, &P_xx, pending_[i].u, pending_[i].dt));
    for (; next_reading < pending_readings_.size() &&
           pending_readings_[next_reading].after_step == static_cast<int>(i);
         ++next_reading) {
      const IntervalReading& z = pending_readings_[next_reading];
      const ImuReadingPrediction pred =
          PredictImuReading(x, P_xx, z.w_B, z.a_xy_B, model_.k1, gyro_sigma_, config_.model.accel_xy_sigma);
      const Eigen::LLT<Eigen::Matrix<double, 5, 5>> llt(pred.S);
      if (llt.info() != Eigen::Success) continue;
      cross.Update<5>(pred.H, pred.nu, llt, UpdateVehicleState<5>(&x, &P_xx, pred.nu, pred.PHt, llt));
    }
  }
  P_joint.topLeftCorner<Tangent::kDim, Tangent::kDim>() = P_xx;
  Eigen::VectorXd dy = Eigen::VectorXd::Zero(nf);
  if (cross.pending()) {
    cross.Flush(P_joint.topRightCorner(Tangent::kDim, nf), P_joint.bottomRightCorner(nf, nf), &dy);
    P_joint.bottomLeftCorner(nf, Tangent::kDim) = P_joint.topRightCorner(Tangent::kDim, nf).transpose();
  }
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const double r = config_.camera.pixel_sigma * config_.camera.pixel_sigma;
  int offset = Tangent::kDim;
  for (const Feature* f : feats) {
    const int d = f->dim;
    Eigen::Matrix<double, 3, Tangent::kDim> d_h_d_x;
    Eigen::Matrix<double, 3, 6> d_h_d_y = Eigen::Matrix<double, 3, 6>::Zero();
    Eigen::Vector3d h_C;
    Eigen::Matrix<double, 6, 1> y = f->y;
    y.head(d) += dy.segment(offset - Tangent::kDim, d);
    if (d == 6) {
      h_C = InverseDepthPointInCamera<double>(x, extrinsics_, y, &d_h_d_x, &d_h_d_y);
    } else {
      Eigen::Matrix3d d_h_d_X;
      h_C = EuclideanPointInCamera<double>(x, extrinsics_, Eigen::Vector3d(y.head<3>()), &d_h_d_x, &d_h_d_X);
      d_h_d_y.leftCols<3>() = d_h_d_X;
    }
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, Tangent::kDim> d_uv_d_x;
    Eigen::Matrix<double, 2, 6> d_uv_d_y;
    const bool ok = ProjectWithJacobians<double, 6>(cam, h_C, &d_h_d_x, &d_h_d_y, &uv, &d_uv_d_x, &d_uv_d_y);
    if (ok && cam.InImage(uv.x(), uv.y())) {
      Eigen::Matrix<double, 2, Eigen::Dynamic> H(2, Tangent::kDim + d);
      H << d_uv_d_x, d_uv_d_y.leftCols(d);
      Eigen::MatrixXd P_xf(Tangent::kDim + d, Tangent::kDim + d);
      P_xf << P_joint.topLeftCorner<Tangent::kDim, Tangent::kDim>(), P_joint.block(0, offset, Tangent::kDim, d),
          P_joint.block(offset, 0, d, Tangent::kDim), P_joint.block(offset, offset, d, d);
      FeaturePrediction fp;
      fp.id = f->id;
      fp.uv = uv;
      fp.S = H * P_xf * H.transpose();
      fp.S = 0.5 * (fp.S + fp.S.transpose()).eval();
      fp.S.diagonal().array() += r;
      predicted_.by_id[fp.id] = fp;
      out.push_back(fp);
    }
    offset += d;
  }
  return out;
}

std::vector<std::pair<std::string, int64_t>> Smoother::Counters() const {
  return {{"solves", counters_.solves},
          {"iterations", counters_.iterations},
          {"nodes_marginalized", counters_.nodes_marginalized},
          {"features_marginalized", counters_.features_marginalized},
          {"imu_readings_in_intervals", counters_.imu_readings_in_intervals},
          {"observations_not_projectable", counters_.observations_not_projectable},
          {"prior_rank_deficiencies", counters_.prior_rank_deficiencies},
          {"covariance_failures", counters_.covariance_failures},
          {"imu_readings_gated", counters_.imu_readings_gated},
          {"standstill_updates", counters_.standstill_updates}};
}

}  // namespace vif
