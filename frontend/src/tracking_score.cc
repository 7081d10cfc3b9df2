// Scoring a front end against the truth of a rendered flight.
#include "vif/frontend/tracking_score.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <unordered_set>

#include "vif/core/camera.h"
#include "vif/io/csv.h"

namespace vif::frontend {

SurfaceTruth::SurfaceTruth(const sim::Box& room, const FlightLog& log, const Config& config)
    : room_(room), log_(log), config_(config) {}

bool SurfaceTruth::Bind(int64_t id, int64_t t_ns, const Eigen::Vector2d& uv) {
  const auto pose = TrueCameraPose(log_, config_, t_ns);
  if (!pose) return false;
  const auto X = RoomSurfacePoint(config_.camera.intrinsics, room_, *pose, uv);
  if (!X) return false;
  X_W_[id] = *X;
  return true;
}

std::optional<Eigen::Vector2d> SurfaceTruth::Pixel(int64_t id, int64_t t_ns) const {
  const auto x = X_W_.find(id);
  const auto pose = TrueCameraPose(log_, config_, t_ns);
  if (x == X_W_.end() || !pose) return std::nullopt;
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const Eigen::Matrix3d R_C_W = pose->q_W_C.normalized().toRotationMatrix().transpose();
  Eigen::Vector2d uv;
  if (!Project<double>(cam, R_C_W * (x->second - pose->p_W_C), &uv) || !cam.InImage(uv.x(), uv.y()))
    return std::nullopt;
  return uv;
}

void FrameScore::Add(const FrameScore& o) {
  predicted += o.predicted;
  returned += o.returned;
  matches += o.matches;
  correct += o.correct;
  correct_findable += o.correct_findable;
  findable += o.findable;
  findable_in_region += o.findable_in_region;
  new_features += o.new_features;
  new_bound += o.new_bound;
}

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

std::vector<FrameScore> ScoresPerSpan(const std::vector<FrameScore>& frames, double span_s) {
  std::vector<FrameScore> out;
  if (frames.empty() || !(span_s > 0)) return out;
  const int64_t t0 = frames.front().t_ns;
  const auto span_ns = static_cast<int64_t>(std::llround(span_s * 1e9));
  for (const FrameScore& f : frames) {
    const int64_t start = t0 + (f.t_ns - t0) / span_ns * span_ns;
    if (out.empty() || out.back().t_ns != start) {
      out.emplace_back();
      out.back().t_ns = start;
    }
    out.back().Add(f);
  }
  return out;
}

std::string ScoresCsv(const std::vector<FrameScore>& frames, int64_t t0_ns) {
  std::ostringstream s;
  s << "#t [s],predicted,found,matches,correct,findable,findable_in_region,new,new_bound,precision,recall\n";
  char buf[64];
  for (const FrameScore& f : frames) {
    std::snprintf(buf, sizeof buf, "%.3f", (f.t_ns - t0_ns) * 1e-9);
    s << buf << "," << f.predicted << "," << f.returned << "," << f.matches << "," << f.correct << "," << f.findable
      << "," << f.findable_in_region << "," << f.new_features << "," << f.new_bound << ","
      << io::FormatDouble(f.precision()) << "," << io::FormatDouble(f.recall()) << "\n";
  }
  return s.str();
}

std::string ScoreSummary(const FrameScore& t, const std::string& truth_name) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "tracking against %s: precision %.3f (%zu of %zu bound matches), recall %.3f (of %zu findable, %zu "
                "inside the searched region), found %.3f of %zu predictions, %zu new features (%zu bound)",
                truth_name.c_str(), t.precision(), t.correct, t.matches, t.recall(), t.findable, t.findable_in_region,
                t.found(), t.predicted, t.new_features, t.new_bound);
  return buf;
}

ScoredSource::ScoredSource(ObservationSource& inner, SurfaceTruth& truth, const Config& config, double tolerance_px)
    : inner_(inner), truth_(truth), config_(config), tolerance_px_(tolerance_px) {}

std::vector<FeatureObservation> ScoredSource::Observe(int64_t t_ns, const ImageStamp& image,
                                                      const std::vector<FeaturePrediction>& predictions,
                                                      int new_wanted) {
  std::vector<FeatureObservation> out = inner_.Observe(t_ns, image, predictions, new_wanted);
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  const double border = config_.frontend.patch_size / 2;
  const double k2 = config_.frontend.search_sigma * config_.frontend.search_sigma;
  std::unordered_map<int64_t, const FeatureObservation*> returned;
  for (const auto& o : out) returned[o.id] = &o;
  std::unordered_set<int64_t> predicted;
  FrameScore f;
  f.t_ns = t_ns;
  f.predicted = predictions.size();
  for (const auto& p : predictions) {
    predicted.insert(p.id);
    const auto r = returned.find(p.id);
    if (r != returned.end()) ++f.returned;
    if (!truth_.Bound(p.id)) continue;
    const auto truth = truth_.Pixel(p.id, t_ns);
    const bool visible = truth && cam.InImage(truth->x(), truth->y(), border);
    if (visible) {
      ++f.findable;
      const Eigen::Vector2d d = *truth - p.uv;
      const Eigen::Matrix2d S = 0.5 * (p.S + p.S.transpose());
      const bool in_box = std::abs(d.x()) <= config_.frontend.max_search_radius_px &&
                          std::abs(d.y()) <= config_.frontend.max_search_radius_px;
      if (in_box && S.determinant() > 0 && d.dot(S.inverse() * d) <= k2) ++f.findable_in_region;
    }
    if (r == returned.end()) continue;
    ++f.matches;
    if (!truth) continue;
    const double e = (r->second->uv - *truth).norm();
    score_.match_errors_px.push_back(e);
    if (e <= tolerance_px_) {
      ++f.correct;
      if (visible) ++f.correct_findable;
      score_.errors_px.push_back(e);
    }
  }
  for (const auto& o : out) {
    if (predicted.count(o.id)) continue;
    ++f.new_features;
    if (truth_.Bind(o.id, t_ns, o.uv)) ++f.new_bound;
  }
  score_.total.Add(f);
  score_.frames.push_back(f);
  return out;
}

}  // namespace vif::frontend
