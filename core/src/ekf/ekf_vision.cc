// The EKF's vision update: prediction, χ² gating, 1-point RANSAC, the joint
// update, and feature management (undelayed initialisation, deletion, FIFO
// eviction, inverse-depth -> Euclidean conversion).
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "vif/core/feature_selection.h"
#include "vif/core/one_point_ransac.h"
#include "vif/ekf/ekf.h"

namespace vif {

struct Ekf::Prediction {
  int index = 0;  ///< into features_
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 18> H_x;
  Eigen::Matrix<double, 2, 6> H_f = Eigen::Matrix<double, 2, 6>::Zero();
  int offset = 0;
  int dim = 0;
  /// P Hᵀ (N x 2) at the covariance the prediction was gated with; empty when not computed.
  Eigen::Matrix<double, Eigen::Dynamic, 2> pht;
  Eigen::Matrix2d S = Eigen::Matrix2d::Zero();  ///< H P Hᵀ + R, with pht
};

bool Ekf::Predict(const MapFeature& f, Prediction* out) const {
  out->offset = f.offset;
  out->dim = f.dim();
  return PredictFeaturePixel(x_, extrinsics_, config_.camera.intrinsics, f.param, f.dim(), &out->uv, &out->H_x,
                             &out->H_f);
}

namespace {

/// P Hᵀ for one prediction's sparse H (vehicle block and one feature block), N x 2.
template <typename Pred>
Eigen::Matrix<double, Eigen::Dynamic, 2> PHt(const Eigen::MatrixXd& P, const Pred& p) {
  return P.leftCols<18>() * p.H_x.transpose() + P.middleCols(p.offset, p.dim) * p.H_f.leftCols(p.dim).transpose();
}

/// H X for one prediction's sparse H and an N x k matrix X.
template <typename Pred, typename Mat>
Eigen::MatrixXd HTimes(const Pred& p, const Mat& X) {
  return p.H_x * X.template topRows<18>() + p.H_f.leftCols(p.dim) * X.middleRows(p.offset, p.dim);
}

}  // namespace

std::vector<FeaturePrediction> Ekf::PredictFeatures() {
  FlushCrossTerms();
  std::vector<FeaturePrediction> out;
  const double r = config_.camera.pixel_sigma * config_.camera.pixel_sigma;
  for (const auto& f : features_) {
    Prediction p;
    if (!Predict(f, &p) || !config_.camera.intrinsics.InImage(p.uv.x(), p.uv.y())) continue;
    FeaturePrediction fp;
    fp.id = f.id;
    fp.uv = p.uv;
    fp.S = HTimes(p, PHt(P_, p));
    fp.S = 0.5 * (fp.S + fp.S.transpose());
    fp.S.diagonal().array() += r;
    out.push_back(fp);
  }
  return out;
}

bool Ekf::VisionUpdate(const std::vector<Prediction>& preds, const std::vector<Eigen::Vector2d>& z) {
  const int m = 2 * static_cast<int>(preds.size());
  const int n = static_cast<int>(P_.rows());
  if (m == 0) return false;
  Eigen::MatrixXd PHt_all(n, m);
  Eigen::VectorXd nu(m);
  for (size_t i = 0; i < preds.size(); ++i) {
    if (preds[i].pht.rows() == n)
      PHt_all.middleCols<2>(2 * i) = preds[i].pht;
    else
      PHt_all.middleCols<2>(2 * i) = PHt(P_, preds[i]);
    nu.segment<2>(2 * i) = z[i] - preds[i].uv;
  }
  Eigen::MatrixXd S(m, m);
  for (size_t i = 0; i < preds.size(); ++i) S.middleRows<2>(2 * i) = HTimes(preds[i], PHt_all);
  S = 0.5 * (S + S.transpose());
  const double r = config_.camera.pixel_sigma * config_.camera.pixel_sigma;
  S.diagonal().array() += r;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) return false;
  const Eigen::MatrixXd L = llt.matrixU().solve<Eigen::OnTheRight>(PHt_all);  // PHt U⁻¹
  const Eigen::VectorXd w = llt.matrixL().solve(nu);                          // U⁻ᵀ ν
  const Eigen::VectorXd dx = L * w;
  ApplyCorrection(dx);
  P_.selfadjointView<Eigen::Lower>().rankUpdate(L, -1.0);
  P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();
  ResetRotationCovariance(dx.segment<3>(Tangent::kTheta));
  CheckCovarianceHealth();
  return true;
}

FrameReport Ekf::UpdateFrame(int64_t t_ns, const std::vector<FeatureObservation>& obs) {
  FrameReport report;
  std::vector<bool> tracked(obs.size(), false);
  if (!options_.vision) {
    report.in_state = static_cast<int>(features_.size());
    return report;
  }
  FlushCrossTerms();
  const CameraIntrinsics& cam = config_.camera.intrinsics;

  std::unordered_map<int64_t, size_t> obs_of_id;
  for (size_t i = 0; i < obs.size(); ++i) obs_of_id[obs[i].id] = i;

  // 1. Predict every feature; pair it with its observation; χ² gate each pair.
  std::vector<Prediction> cand;
  std::vector<size_t> cand_obs;
  std::vector<bool> attempted(features_.size(), false);
  for (size_t fi = 0; fi < features_.size(); ++fi) {
    Prediction p;
    p.index = static_cast<int>(fi);
    if (!Predict(features_[fi], &p)) {
      if (obs_of_id.count(features_[fi].id)) ++report.behind_camera;
      continue;
    }
    const auto it = obs_of_id.find(features_[fi].id);
    if (it == obs_of_id.end()) {
      if (cam.InImage(p.uv.x(), p.uv.y())) attempted[fi] = true;  // expected but not found
      continue;
    }
    attempted[fi] = true;
    ++report.matched;
    p.pht = PHt(P_, p);
    p.S = HTimes(p, p.pht);
    p.S.diagonal().array() += config_.camera.pixel_sigma * config_.camera.pixel_sigma;
    const Eigen::Vector2d nu = obs[it->second].uv - p.uv;
    if (nu.dot(p.S.ldlt().solve(nu)) > gate_2dof_) {
      ++report.rejected_gate;
      continue;
    }
    cand.push_back(std::move(p));
    cand_obs.push_back(it->second);
  }

  // 2. 1-point RANSAC (Civera et al. 2010): hypotheses from single features, tried in a
  // random order.
  std::vector<size_t> inliers;  // into cand
  if (config_.ekf.ransac && cand.size() >= 2) {
    std::vector<RansacCandidate> ransac(cand.size());
    for (size_t i = 0; i < cand.size(); ++i) {
      const MapFeature& f = features_[cand[i].index];
      RansacCandidate& c = ransac[i];
      c.dim = f.dim();
      c.param = f.param;
      c.offset = f.offset;
      c.uv_observed_px = obs[cand_obs[i]].uv;
      c.uv_predicted_px = cand[i].uv;
      c.S = cand[i].S;
      c.PHt = cand[i].pht;
    }
    std::vector<size_t> order(cand.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng_);
    order.resize(std::min<size_t>(order.size(), config_.ekf.ransac_iterations));
    // A consensus needs the hypothesis and one more feature it explains.
    inliers = OnePointRansac(x_, ransac, order, extrinsics_, cam, config_.ekf.ransac_threshold_px, 2);
    report.all_outliers = inliers.empty();
  } else {
    for (size_t i = 0; i < cand.size(); ++i) inliers.push_back(i);
  }

  // 3. Update with the low-innovation inliers, then rescue the rest through the gate.
  std::vector<bool> used(cand.size(), false);
  if (!inliers.empty()) {
    std::vector<Prediction> preds;
    std::vector<Eigen::Vector2d> z;
    for (size_t i : inliers) {
      preds.push_back(cand[i]);
      z.push_back(obs[cand_obs[i]].uv);
      used[i] = true;
    }
    report.vision_update = VisionUpdate(preds, z);
    if (report.vision_update && config_.ekf.ransac) {
      std::vector<Prediction> rescue;
      std::vector<Eigen::Vector2d> rz;
      for (size_t i = 0; i < cand.size(); ++i) {
        if (used[i]) continue;
        Prediction p;
        if (!Predict(features_[cand[i].index], &p)) continue;
        const Eigen::Matrix<double, Eigen::Dynamic, 2> pht = PHt(P_, p);
        Eigen::Matrix2d S = HTimes(p, pht);
        S.diagonal().array() += config_.camera.pixel_sigma * config_.camera.pixel_sigma;
        const Eigen::Vector2d nu = obs[cand_obs[i]].uv - p.uv;
        if (nu.dot(S.ldlt().solve(nu)) <= gate_2dof_) {
          rescue.push_back(p);
          rz.push_back(obs[cand_obs[i]].uv);
          used[i] = true;
        }
      }
      if (!rescue.empty()) VisionUpdate(rescue, rz);
    }
  }
  for (size_t i = 0; i < cand.size(); ++i) {
    if (used[i] && report.vision_update) {
      ++report.inliers;
      tracked[cand_obs[i]] = true;
      features_[cand[i].index].failed = 0;
      ++features_[cand[i].index].updates;
      attempted[cand[i].index] = false;
    } else {
      ++report.rejected_ransac;
    }
  }
  for (size_t fi = 0; fi < features_.size(); ++fi)
    if (attempted[fi]) ++features_[fi].failed;
  // A map that explains none of the observations for as many images as a feature may fail
  // associations is stale as a whole (the vehicle estimate has left it): drop every feature
  // so that ManageFeatures initialises a new map from this image.
  all_outlier_images_ = report.all_outliers ? all_outlier_images_ + 1 : 0;
  if (all_outlier_images_ >= config_.features.max_failed_associations) {
    std::vector<int> all(features_.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    report.deleted += static_cast<int>(all.size());
    RemoveFeatures(all);
    all_outlier_images_ = 0;
    ++feature_resets_;
  }
  ManageFeatures(t_ns, obs, tracked, &report);
  report.in_state = static_cast<int>(features_.size());
  return report;
}

void Ekf::AddInverseDepthFeature(int64_t t_ns, const FeatureObservation& ob) {
  const double rho0 = 1.0 / config_.features.mean_depth_m;
  const auto init = InitInverseDepth(x_, extrinsics_, config_.camera.intrinsics, ob.uv, rho0);
  if (!init) return;
  const double sigma_rho = InverseDepthSigma(rho0, config_.features.min_depth_m);
  const int n = static_cast<int>(P_.rows());
  const double r = config_.camera.pixel_sigma * config_.camera.pixel_sigma;
  // Cross covariance with everything: J_x P_{x,*}; own block adds pixel and ρ uncertainty.
  const Eigen::MatrixXd cross = init->d_y_d_x * P_.topRows<18>();  // 6 x n
  Eigen::Matrix<double, 6, 6> Pyy = cross.leftCols<18>() * init->d_y_d_x.transpose();
  Pyy += r * init->d_y_d_uv * init->d_y_d_uv.transpose();
  Pyy += sigma_rho * sigma_rho * init->d_y_d_rho * init->d_y_d_rho.transpose();
  P_.conservativeResize(n + 6, n + 6);
  P_.block(n, 0, 6, n) = cross;
  P_.block(0, n, n, 6) = cross.transpose();
  P_.bottomRightCorner<6, 6>() = 0.5 * (Pyy + Pyy.transpose());
  MapFeature f;
  f.id = ob.id;
  f.kind = FeatureKind::kInverseDepth;
  f.param = init->y;
  f.offset = n;
  f.added_ns = t_ns;
  features_.push_back(f);
}

void Ekf::ManageFeatures(int64_t t_ns, const std::vector<FeatureObservation>& obs, const std::vector<bool>& tracked,
                         FrameReport* report) {
  const FeatureConfig& fc = config_.features;
  // Delete features after too many failed association attempts, and inverse-depth
  // features whose inverse depth is no longer positive: such a point lies behind its
  // anchor, and its predicted parallax runs against the camera's motion. Without parallax
  // (a vehicle at rest) small pose errors read as baseline and walk ρ below zero; a map
  // whose majority is such points turns the first motion's velocity around.
  std::vector<int> drop;
  for (size_t i = 0; i < features_.size(); ++i) {
    const MapFeature& f = features_[i];
    const bool behind_anchor = f.kind == FeatureKind::kInverseDepth && !(f.param[5] > 0.0);
    if (behind_anchor) ++features_behind_anchor_;
    if (f.failed >= fc.max_failed_associations || behind_anchor) drop.push_back(static_cast<int>(i));
  }
  report->deleted += static_cast<int>(drop.size());
  RemoveFeatures(drop);

  // Convert inverse-depth features whose linearity index is small enough.
  if (fc.convert_to_euclidean) {
    const Eigen::Vector3d p_W_C = CameraCentre(x_, extrinsics_);
    for (size_t i = 0; i < features_.size(); ++i) {
      const MapFeature& f = features_[i];
      if (f.kind != FeatureKind::kInverseDepth || f.param[5] <= 0) continue;
      const double sigma_rho = std::sqrt(P_(f.offset + 5, f.offset + 5));
      if (LinearityIndex(f.param, sigma_rho, p_W_C) < fc.linearity_threshold) {
        ConvertToEuclidean(static_cast<int>(i));
        ++report->converted;
      }
    }
  }

  // Request new features when fewer than the minimum are tracked.
  int n_tracked = 0;
  for (bool t : tracked) n_tracked += t ? 1 : 0;
  if (n_tracked >= fc.min_tracked) return;
  std::unordered_map<int64_t, bool> in_state;
  for (const auto& f : features_) in_state[f.id] = true;
  std::vector<bool> candidate(obs.size());
  for (size_t i = 0; i < obs.size(); ++i) candidate[i] = !in_state.count(obs[i].id);
  for (const size_t pick : SpreadNewFeatures(obs, tracked, candidate)) {
    if (n_tracked >= fc.min_tracked) break;
    const FeatureObservation& ob = obs[pick];
    if (static_cast<int>(features_.size()) >= fc.max_in_state) {
      // FIFO: evict the oldest feature not tracked in this image.
      int victim = -1;
      for (size_t i = 0; i < features_.size(); ++i) {
        bool seen_now = false;
        for (size_t j = 0; j < obs.size(); ++j)
          if (tracked[j] && obs[j].id == features_[i].id) seen_now = true;
        if (!seen_now && (victim < 0 || features_[i].added_ns < features_[victim].added_ns))
          victim = static_cast<int>(i);
      }
      if (victim < 0) break;
      RemoveFeatures({victim});
      ++report->evicted;
    }
    const size_t before = features_.size();
    AddInverseDepthFeature(t_ns, ob);
    if (features_.size() > before) {
      ++report->initialised;
      ++n_tracked;
    }
  }
}

}  // namespace vif
