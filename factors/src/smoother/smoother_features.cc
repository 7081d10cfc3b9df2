// The Smoother's features between solves: the prediction the front end and the χ² gate
// use, an image's consensus on it, and the conversion of settled inverse-depth features
// to Euclidean points.

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <set>

#include "square_root_marginalization.h"
#include "vif/core/imu_models.h"
#include "vif/core/one_point_ransac.h"
#include "vif/core/vehicle_cross_terms.h"
#include "vif/core/vehicle_update.h"
#include "vif/factors/inverse_depth_anchor_factor.h"
#include "vif/factors/reprojection_euclidean_factor.h"
#include "vif/factors/reprojection_inverse_depth_factor.h"
#include "vif/smoother/marginal_covariance.h"
#include "vif/smoother/smoother.h"
#include "vision_consistency.h"
#include "window_graph.h"

namespace vif {

std::vector<FeaturePrediction> Smoother::PredictFeatures() {
  std::vector<FeaturePrediction> out;
  predicted_.t_ns = t_ns_;
  predicted_.by_id.clear();
  const Node& newest = *graph_->nodes.back();
  State x = State::FromAmbient(newest.x.data());
  std::vector<double*> targets = {const_cast<double*>(newest.x.data())};
  std::vector<const Feature*> feats;
  std::vector<int64_t> keys;
  for (const auto& [key, f] : graph_->features) {
    feats.push_back(f.get());
    keys.push_back(key);
    targets.push_back(f->y.data());
  }
  if (feats.empty()) return out;
  const bool reuse = joint_.valid && joint_.newest_serial == newest.serial && joint_.feature_keys == keys;
  const auto P = reuse ? std::optional<Eigen::MatrixXd>(joint_.P)
                       : MarginalCovariance(*graph_->problem, graph_->BlocksInOrder(), targets);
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
    for (; next_reading < pending_readings_.size() && pending_readings_[next_reading].after_step == static_cast<int>(i);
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
    Eigen::Matrix<double, 6, 1> y = f->y;
    y.head(d) += dy.segment(offset - Tangent::kDim, d);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, Tangent::kDim> d_uv_d_x;
    Eigen::Matrix<double, 2, 6> d_uv_d_y;
    const bool ok = PredictFeaturePixel(x, extrinsics_, cam, y, d, &uv, &d_uv_d_x, &d_uv_d_y);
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
      predicted_.by_id[fp.id] = {fp, H, offset, d, y};
      out.push_back(fp);
    }
    offset += d;
  }
  predicted_.x = x;
  predicted_.P = std::move(P_joint);
  return out;
}

std::vector<size_t> Smoother::Consensus(const std::vector<std::pair<int64_t, Eigen::Vector2d>>& observed) const {
  std::vector<RansacCandidate> candidates;
  std::vector<size_t> observed_index;  // of each candidate
  for (size_t i = 0; i < observed.size(); ++i) {
    const auto p = predicted_.by_id.find(observed[i].first);
    if (p == predicted_.by_id.end()) continue;
    const PredictedFeature& l = p->second;
    RansacCandidate c;
    c.dim = l.dim;
    c.param = l.y;
    c.offset = l.offset;
    c.uv_observed_px = observed[i].second;
    c.uv_predicted_px = l.prediction.uv;
    c.S = l.prediction.S;
    // P Hᵀ of the sparse H: the vehicle's columns and the feature's own.
    c.PHt = predicted_.P.leftCols<Tangent::kDim>() * l.H.leftCols<Tangent::kDim>().transpose() +
            predicted_.P.middleCols(l.offset, l.dim) * l.H.rightCols(l.dim).transpose();
    candidates.push_back(std::move(c));
    observed_index.push_back(i);
  }
  std::vector<size_t> hypotheses(candidates.size());
  for (size_t k = 0; k < hypotheses.size(); ++k) hypotheses[k] = k;
  std::vector<size_t> consensus = OnePointRansac(
      predicted_.x, candidates, hypotheses, extrinsics_, config_.camera.intrinsics,
      VisionConsistency::kConsensusThresholdScale * config_.ekf.ransac_threshold_px, VisionConsistency::kMinSupport);
  for (size_t& k : consensus) k = observed_index[k];
  return consensus;
}

void Smoother::ConvertSettledFeatures(FrameReport* report) {
  if (!config_.features.convert_to_euclidean || options_.filter_equivalent || !joint_.valid) return;
  // The EKF's rule, on the joint marginal just computed: σ_ρ of each inverse-depth
  // feature and the newest camera centre give its linearity index. A feature whose
  // anchor node is still in the window waits: its live anchor residual alone, folded,
  // would be a prior of one row on that node and X_W.
  const Eigen::Vector3d p_W_C = CameraCentre(State::FromAmbient(graph_->nodes.back()->x.data()), extrinsics_);
  std::set<int64_t> anchored;
  for (const auto& r : graph_->residuals)
    if (dynamic_cast<const InverseDepthAnchorFactor*>(r->cost.get())) anchored.insert(r->blocks[1].key);
  std::vector<int64_t> settled;
  Eigen::Index offset = Tangent::kDim;
  for (int64_t key : joint_.feature_keys) {
    const Feature& f = *graph_->features.at(key);
    if (f.dim == 6 && f.y[5] > 0 && !anchored.count(key)) {
      const double sigma_rho = std::sqrt(joint_.P(offset + 5, offset + 5));
      if (LinearityIndex(f.y, sigma_rho, p_W_C) < config_.features.linearity_threshold) settled.push_back(key);
    }
    offset += f.dim;
  }
  if (settled.empty()) return;
  // The conversion is a change of variables at the current values, so the joint marginal
  // follows by the same linear map (AddResidual below would otherwise invalidate it).
  JointCovariance joint = std::move(joint_);
  for (int64_t key : settled) {
    Eigen::Index at = Tangent::kDim;
    for (size_t i = 0; joint.feature_keys[i] != key; ++i) at += graph_->features.at(joint.feature_keys[i])->dim;
    Eigen::Matrix<double, 3, 6> d_X_d_y;
    InverseDepthToEuclidean(graph_->features.at(key)->y, &d_X_d_y);
    joint.P = ConvertFeatureCovariance(joint.P, static_cast<int>(at), d_X_d_y);
    ConvertToEuclidean(key);
    ++report->converted;
    ++counters_.features_converted;
  }
  joint_ = std::move(joint);
}

void Smoother::ConvertToEuclidean(int64_t key) {
  Feature& f = *graph_->features.at(key);
  const Eigen::Matrix<double, 6, 1> y = f.y;
  const Eigen::Vector3d X_W = InverseDepthToEuclidean(y);
  Eigen::Matrix<double, 6, 3> d_y_d_X, d_y_d_x0;
  EuclideanToInverseDepth(X_W, y.head<3>(), &d_y_d_X, &d_y_d_x0, &y);
  const BlockRef feature{BlockKind::kFeature, key};

  // Its reprojection residuals are the same functions of X_W. The rest (the priors
  // holding y, its anchor residual folded into them) are linearised at the current
  // values; in the variables (x0, X_W) the anchor x0 is then seen by nothing else and is
  // marginalised.
  struct Observation {
    Eigen::Vector2d uv;
    std::unique_ptr<ceres::LossFunction> loss;
    std::vector<BlockRef> blocks;
  };
  std::vector<Observation> observations;
  std::vector<size_t> touching, folded;
  std::vector<BlockRef> prior_blocks = {feature};
  for (size_t i = 0; i < graph_->residuals.size(); ++i) {
    Residual& r = *graph_->residuals[i];
    if (std::none_of(r.blocks.begin(), r.blocks.end(),
                     [&](const BlockRef& b) { return b.kind == BlockKind::kFeature && b.key == key; }))
      continue;
    touching.push_back(i);
    if (const auto* rep = dynamic_cast<const ReprojectionInverseDepthFactor*>(r.cost.get())) {
      observations.push_back({rep->uv_px(), std::move(r.loss), r.blocks});
      continue;
    }
    folded.push_back(i);
    for (const auto& b : r.blocks)
      if (!(b.kind == BlockKind::kFeature && b.key == key)) window::Graph::AddUniqueBlock(&prior_blocks, b);
  }
  Eigen::MatrixXd A;
  Eigen::VectorXd r;
  graph_->LinearizeRows(folded, prior_blocks, &A, &r);
  Eigen::MatrixXd A_z(A.rows(), A.cols());
  A_z << A.leftCols<6>() * d_y_d_x0, A.leftCols<6>() * d_y_d_X, A.rightCols(A.cols() - 6);
  const Eigen::MatrixXd prior_rows = window::FoldLeadingColumns(A_z, r, 3);

  // Not archived: the batch's final solve re-expresses the folded ones itself (Finish).
  graph_->RemoveResiduals(touching, false);
  graph_->problem->RemoveParameterBlock(f.y.data());
  f.dim = 3;
  f.y.setZero();
  f.y.head<3>() = X_W;
  graph_->problem->AddParameterBlock(f.y.data(), 3);
  AddMarginalizationPrior(prior_rows, prior_blocks);
  for (auto& o : observations)
    AddResidual(std::make_unique<ReprojectionEuclideanFactor>(o.uv, config_.camera.intrinsics, extrinsics_,
                                                              config_.camera.pixel_sigma),
                std::move(o.loss), std::move(o.blocks));
}

}  // namespace vif
