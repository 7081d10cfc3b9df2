// Scoring a front end against the geometry of a rendered flight.
#include "vif/frontend/tracking_score.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "vif/core/camera.h"

namespace vif::frontend {

double TrackingScore::median_error_px() const {
  if (errors_px.empty()) return 0.0;
  std::vector<double> e = errors_px;
  const size_t mid = e.size() / 2;
  std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(mid), e.end());
  return e[mid];
}

double TrackingScore::rms_error_px() const {
  if (errors_px.empty()) return 0.0;
  double s = 0;
  for (double x : errors_px) s += x * x;
  return std::sqrt(s / static_cast<double>(errors_px.size()));
}

ScoredSource::ScoredSource(ObservationSource& inner, const RoomRenderer& renderer, const FlightLog& log,
                           const Config& config, double tolerance_px)
    : inner_(inner), renderer_(renderer), log_(log), config_(config), tolerance_px_(tolerance_px) {}

std::vector<FeatureObservation> ScoredSource::Observe(int64_t t_ns, const ImageStamp& image,
                                                      const std::vector<FeaturePrediction>& predictions,
                                                      int new_wanted) {
  std::vector<FeatureObservation> out = inner_.Observe(t_ns, image, predictions, new_wanted);
  const auto pose = TrueCameraPose(log_, config_, t_ns);
  if (!pose) return out;
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const Eigen::Matrix3d R_C_W = pose->q_W_C.normalized().toRotationMatrix().transpose();
  const double border = config_.frontend.patch_size / 2;
  const double k2 = config_.frontend.search_sigma * config_.frontend.search_sigma;
  std::unordered_map<int64_t, const FeatureObservation*> returned;
  for (const auto& o : out) returned[o.id] = &o;
  std::unordered_set<int64_t> predicted;
  for (const auto& p : predictions) {
    predicted.insert(p.id);
    const auto x = X_W_.find(p.id);
    if (x == X_W_.end()) continue;
    Eigen::Vector2d truth;
    const bool visible = Project<double>(cam, R_C_W * (x->second - pose->p_W_C), &truth) &&
                         cam.InImage(truth.x(), truth.y(), border);
    if (visible) {
      ++score_.findable;
      const Eigen::Vector2d d = truth - p.uv;
      const Eigen::Matrix2d S = 0.5 * (p.S + p.S.transpose());
      const bool in_box = std::abs(d.x()) <= config_.frontend.max_search_radius_px &&
                          std::abs(d.y()) <= config_.frontend.max_search_radius_px;
      if (in_box && S.determinant() > 0 && d.dot(S.inverse() * d) <= k2) ++score_.findable_in_region;
    }
    const auto r = returned.find(p.id);
    if (r == returned.end()) continue;
    ++score_.matches;
    if (!visible) continue;
    const double e = (r->second->uv - truth).norm();
    score_.match_errors_px.push_back(e);
    if (e <= tolerance_px_) {
      ++score_.correct;
      score_.errors_px.push_back(e);
    }
  }
  for (const auto& o : out) {
    if (predicted.count(o.id)) continue;
    ++score_.new_features;
    const auto X = renderer_.SurfacePoint(*pose, o.uv);
    if (X) X_W_[o.id] = *X;
    else ++score_.new_off_surface;
  }
  return out;
}

}  // namespace vif::frontend
