// The image front ends: FAST + patch active search, and ORB matching without a prior.
#include "vif/frontend/tracker.h"

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vif/core/error.h"

namespace vif::frontend {
namespace {

/// A descriptor neither predicted nor matched for this many images is forgotten (the
/// estimator has long dropped the feature, or it is out of view for good).
constexpr int64_t kForgetAfterImages = 1000;
/// ORB: largest accepted Hamming distance (of 256 bits) and Lowe's ratio to the second best.
constexpr int kOrbMaxHamming = 64;
constexpr double kOrbRatio = 0.8;
/// Patch warping: a warp closer than this to the identity (max entry of A − I) is skipped;
/// a predicted rotation needs this many features and this RMS spread (px) around their mean.
constexpr double kWarpMinChange = 0.02;
constexpr size_t kWarpMinFeatures = 3;
constexpr double kWarpMinSpreadPx = 10.0;
/// A refinement is kept when it moved the NCC peak by less than this (px), changed the shape
/// by less than this (Frobenius norm; a fit that must also reach frontend.min_ncc may change
/// it a lot: approaching a wall or flying past it does), and keeps det A in
/// (kMinShapeDet, 1/kMinShapeDet).
constexpr double kRefineMaxShiftPx = 1.5;
constexpr double kRefineMaxShapeChange = 1.5;
constexpr double kMinShapeDet = 0.1;
/// Gauss-Newton iterations of every refinement, and the shape prior's weight (RefineAffine).
constexpr int kRefineIterations = 20;
constexpr double kShapePriorWeight = 0.1;
/// With warping, NCC peaks this much below frontend.min_ncc are candidates that a refined
/// fit (whose warped template must reach min_ncc) may confirm.
constexpr double kCandidateNccMargin = 0.2;

/// Indices of the chosen keypoints (see DetectInFreeCells).
std::vector<size_t> SelectInFreeCells(const std::vector<cv::KeyPoint>& kps, cv::Size size, int cols, int rows,
                                      const std::vector<Eigen::Vector2d>& occupied, int border, double min_distance,
                                      int max_count) {
  std::vector<size_t> out;
  if (max_count <= 0) return out;
  const double cw = static_cast<double>(size.width) / cols, ch = static_cast<double>(size.height) / rows;
  const auto cell_of = [&](double u, double v) {
    const int c = std::clamp(static_cast<int>(std::floor((u + 0.5) / cw)), 0, cols - 1);
    const int r = std::clamp(static_cast<int>(std::floor((v + 0.5) / ch)), 0, rows - 1);
    return r * cols + c;
  };
  std::vector<bool> taken(static_cast<size_t>(cols * rows), false);
  for (const auto& p : occupied)
    if (p.allFinite() && p.x() >= -0.5 && p.y() >= -0.5 && p.x() < size.width - 0.5 && p.y() < size.height - 0.5)
      taken[static_cast<size_t>(cell_of(p.x(), p.y()))] = true;
  std::vector<std::vector<size_t>> bucket(static_cast<size_t>(cols * rows));
  for (size_t i = 0; i < kps.size(); ++i) {
    const cv::Point2f& q = kps[i].pt;
    if (q.x < border || q.y < border || q.x > size.width - 1 - border || q.y > size.height - 1 - border) continue;
    const int cell = cell_of(q.x, q.y);
    if (!taken[static_cast<size_t>(cell)]) bucket[static_cast<size_t>(cell)].push_back(i);
  }
  const auto stronger = [&](size_t a, size_t b) {
    if (kps[a].response != kps[b].response) return kps[a].response > kps[b].response;
    if (kps[a].pt.y != kps[b].pt.y) return kps[a].pt.y < kps[b].pt.y;
    return kps[a].pt.x < kps[b].pt.x;
  };
  const double d2 = min_distance * min_distance;
  for (auto& b : bucket) {
    std::sort(b.begin(), b.end(), stronger);
    for (size_t i : b) {
      const Eigen::Vector2d q(kps[i].pt.x, kps[i].pt.y);
      bool far = true;
      for (const auto& p : occupied) far = far && (q - p).squaredNorm() >= d2;
      if (far) {
        out.push_back(i);
        break;
      }
    }
  }
  std::sort(out.begin(), out.end(), stronger);
  if (out.size() > static_cast<size_t>(max_count)) out.resize(static_cast<size_t>(max_count));
  return out;
}

/// The n x n template: `context` ((2n+1)², centred on the feature) resampled by the shape A
/// about its centre, template pixel x -> context pixel c_ctx + A⁻¹ (x − c_tmpl).
cv::Mat WarpContext(const cv::Mat& context, const Eigen::Matrix2d& A, int n) {
  const double c_ctx = n, c_tmpl = n / 2;
  const Eigen::Matrix2d Ai = A.inverse();
  const Eigen::Vector2d off = Eigen::Vector2d::Constant(c_ctx) - Ai * Eigen::Vector2d::Constant(c_tmpl);
  const cv::Mat M = (cv::Mat_<double>(2, 3) << Ai(0, 0), Ai(0, 1), off.x(), Ai(1, 0), Ai(1, 1), off.y());
  cv::Mat out;
  cv::warpAffine(context, out, M, cv::Size(n, n), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace

cv::Mat LoadGrayImage(const std::filesystem::path& file, const CameraIntrinsics& camera) {
  cv::Mat im = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
  if (im.empty()) throw InputError(file.string(), 0, "cannot read the image (missing or not an image file)");
  if (im.depth() != CV_8U)
    throw InputError(file.string(), 0, "expected an 8-bit image, got " + std::to_string(8 * im.elemSize1()) + "-bit");
  if (im.channels() == 3)
    cv::cvtColor(im, im, cv::COLOR_BGR2GRAY);
  else if (im.channels() == 4)
    cv::cvtColor(im, im, cv::COLOR_BGRA2GRAY);
  else if (im.channels() != 1)
    throw InputError(file.string(), 0, "expected a gray image, got " + std::to_string(im.channels()) + " channels");
  if (im.cols != camera.width || im.rows != camera.height)
    throw InputError(file.string(), 0,
                     "image is " + std::to_string(im.cols) + "x" + std::to_string(im.rows) +
                         " but camera.intrinsics says " + std::to_string(camera.width) + "x" +
                         std::to_string(camera.height));
  return im;
}

std::vector<cv::KeyPoint> DetectInFreeCells(const cv::Mat& image, int threshold, int cols, int rows,
                                            const std::vector<Eigen::Vector2d>& occupied, int border,
                                            double min_distance, int max_count) {
  std::vector<cv::KeyPoint> kps;
  if (max_count <= 0) return kps;
  cv::FAST(image, kps, threshold, true);
  std::vector<cv::KeyPoint> out;
  for (size_t i : SelectInFreeCells(kps, image.size(), cols, rows, occupied, border, min_distance, max_count))
    out.push_back(kps[i]);
  return out;
}

// ---------------------------------------------------------------------------------------------

ImageFrontend::ImageFrontend(const Config& config, std::filesystem::path image_dir)
    : config_(config), image_dir_(std::move(image_dir)) {}

std::vector<FeatureObservation> ImageFrontend::Observe(int64_t t_ns, const ImageStamp& image,
                                                       const std::vector<FeaturePrediction>& predictions,
                                                       int new_wanted) {
  const cv::Mat im = LoadGrayImage(image_dir_ / image.file, config_.camera.intrinsics);
  return ObserveImage(t_ns, im, predictions, new_wanted);
}

std::vector<FeatureObservation> ImageFrontend::ObserveImage(int64_t t_ns, const cv::Mat& image,
                                                            const std::vector<FeaturePrediction>& predictions,
                                                            int new_wanted) {
  const CameraIntrinsics& cam = config_.camera.intrinsics;
  if (image.type() != CV_8UC1 || image.cols != cam.width || image.rows != cam.height)
    throw InputError(
        "image at t = " + std::to_string(t_ns) + " ns", 0,
        "expected an 8-bit gray " + std::to_string(cam.width) + "x" + std::to_string(cam.height) + " image");
  const auto t0 = std::chrono::steady_clock::now();
  FrameTrackStats s;
  s.t_ns = t_ns;
  std::vector<FeatureObservation> out = Process(image, predictions, std::max(0, new_wanted), &s);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats_.push_back(s);
  ++frame_;
  return out;
}

// ---------------------------------------------------------------------------------------------

PatchTracker::PatchTracker(const Config& config, std::filesystem::path image_dir)
    : ImageFrontend(config, std::move(image_dir)) {
  const FrontendConfig& fe = config_.frontend;
  search_.sigma = fe.search_sigma;
  search_.max_radius_px = fe.max_search_radius_px;
  search_.min_ncc = fe.warp_patch ? std::max(0.0, fe.min_ncc - kCandidateNccMargin) : fe.min_ncc;
}

Eigen::Matrix2d PatchTracker::PredictedRotation(const std::vector<FeaturePrediction>& predictions) const {
  // Pairs (last match, prediction) of the features matched in the previous image, each
  // weighted by the prediction's certainty w = 1 / (1 px² + tr(S)/2).
  std::vector<Eigen::Vector2d> from, to;
  std::vector<double> w;
  for (const auto& p : predictions) {
    const auto it = tracks_.find(p.id);
    if (it == tracks_.end() || it->second.last_matched != frame_ - 1 || !p.uv.allFinite() || !p.S.allFinite()) continue;
    from.push_back(it->second.last_uv);
    to.push_back(p.uv);
    w.push_back(1.0 / (1.0 + 0.5 * p.S.trace()));
  }
  Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
  if (from.size() < kWarpMinFeatures) return R;
  double sw = 0;
  Eigen::Vector2d mf = Eigen::Vector2d::Zero(), mt = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    sw += w[i];
    mf += w[i] * from[i];
    mt += w[i] * to[i];
  }
  mf /= sw;
  mt /= sw;
  double sxx = 0, dot = 0, cross = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2d x = from[i] - mf, y = to[i] - mt;
    sxx += w[i] * x.squaredNorm();
    dot += w[i] * x.dot(y);
    cross += w[i] * (x.x() * y.y() - x.y() * y.x());
  }
  const double h = std::hypot(dot, cross);
  if (sxx >= kWarpMinSpreadPx * kWarpMinSpreadPx * sw && h > 0) R << dot / h, -cross / h, cross / h, dot / h;
  return R;
}

cv::Mat PatchTracker::Template(const Track& t) const {
  if (t.context.empty() || (t.A - Eigen::Matrix2d::Identity()).cwiseAbs().maxCoeff() < kWarpMinChange) return t.patch;
  return WarpContext(t.context, t.A, config_.frontend.patch_size);
}

bool PatchTracker::Confirm(const cv::Mat& image, const SearchResult& r, bool first_sight, Track* t,
                           Eigen::Vector2d* uv) const {
  const FrontendConfig& fe = config_.frontend;
  const double min_ncc = fe.min_ncc;
  if (!fe.warp_patch) {
    *uv = r.uv;
    return r.score >= min_ncc;
  }
  // A fit is kept when it converged close to the NCC peak, its shape stayed sane, and the
  // template warped by it correlates with the image at least min_ncc.
  const auto good = [&](const AffineFit& f) {
    const double det = f.A.determinant();
    return f.converged && f.ncc >= min_ncc && (f.uv - r.uv).norm() < kRefineMaxShiftPx && det > kMinShapeDet &&
           det < 1.0 / kMinShapeDet && (f.A - t->A).norm() < kRefineMaxShapeChange;
  };
  const AffineFit f = RefineAffine(image, t->patch, t->A, r.uv, kShapePriorWeight, kRefineIterations);
  if (good(f)) {
    t->A = f.A;
    *uv = f.uv;
    return true;
  }
  const AffineFit g = RefineAffine(image, t->patch, t->A, r.uv, 0.0, kRefineIterations, false);
  if (good(g)) {
    *uv = g.uv;
    return true;
  }
  // Without a fit (e.g. at the image edge, where it cannot run), the peak itself, but only
  // a peak of the first-sight patch: the last match's patch is re-anchored at every match,
  // so accepting its peak unconfirmed lets a track slide off its feature and stay off (on
  // V1_01 seed 3 rendered, 935 of 1113 such matches were more than 2 px off).
  *uv = r.uv;
  return first_sight && r.score >= min_ncc;
}

std::vector<FeatureObservation> PatchTracker::Process(const cv::Mat& image,
                                                      const std::vector<FeaturePrediction>& predictions, int new_wanted,
                                                      FrameTrackStats* stats) {
  const FrontendConfig& fe = config_.frontend;
  const int n = fe.patch_size;
  const bool warp = fe.warp_patch;
  stats->predicted = static_cast<int>(predictions.size());
  if (warp) {
    const Eigen::Matrix2d R = PredictedRotation(predictions);
    for (auto& [id, t] : tracks_) {
      t.A = R * t.A;
      t.R_since_match = R * t.R_since_match;
    }
  }
  std::vector<FeatureObservation> out;
  std::vector<Eigen::Vector2d> occupied;
  for (const auto& p : predictions) {
    occupied.push_back(p.uv);
    const auto it = tracks_.find(p.id);
    if (it == tracks_.end()) continue;
    Track& t = it->second;
    ++stats->known;
    t.last_seen = frame_;
    // Coarse: the best NCC peak of the (warped) first-sight patch, a candidate down to
    // kCandidateNccMargin below frontend.min_ncc; then Confirm. When that fails, the same
    // with the patch around the last match (warping only).
    SearchResult r = SearchPatch(image, Template(t), p.uv, p.S, search_);
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();
    bool matched = r.outcome == SearchOutcome::kMatched && Confirm(image, r, true, &t, &uv);
    bool fallback = false;
    if (warp && !matched && !t.last_context.empty()) {
      const SearchResult r_last =
          SearchPatch(image, WarpContext(t.last_context, t.R_since_match, n), p.uv, p.S, search_);
      if (r_last.outcome == SearchOutcome::kMatched && Confirm(image, r_last, false, &t, &uv)) {
        r = r_last;
        matched = fallback = true;
      }
    }
    if (r.clipped) ++stats->clipped;
    if (!matched) {
      if (r.outcome == SearchOutcome::kAmbiguous)
        ++stats->ambiguous;
      else if (r.outcome == SearchOutcome::kLowScore || r.outcome == SearchOutcome::kMatched)
        ++stats->low_score;
      continue;
    }
    if (warp) {
      cv::Mat around;  // a fresh buffer: last_context may share the first-sight context's
      cv::getRectSubPix(image, cv::Size(2 * n + 1, 2 * n + 1),
                        cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y())), around, CV_32F);
      t.last_context = around;
      t.R_since_match.setIdentity();
    }
    if (fallback) ++stats->fallback;
    out.push_back({p.id, uv});
    occupied.push_back(uv);
    t.last_uv = uv;
    t.last_matched = frame_;
    ++stats->matched;
  }

  // New features when asked, and whenever fewer than features.min_tracked were found.
  const int wanted = std::max(new_wanted, config_.features.min_tracked - stats->matched);
  stats->wanted = wanted;
  if (wanted > 0) {
    // Border: the patch plus one pixel for the parabola fit of later searches.
    const std::vector<cv::KeyPoint> kps =
        DetectInFreeCells(image, fe.fast_threshold, fe.grid_cols, fe.grid_rows, occupied, n / 2 + 1, n, wanted);
    for (const cv::KeyPoint& kp : kps) {
      const Eigen::Vector2d uv(std::round(kp.pt.x), std::round(kp.pt.y));
      Track t;
      t.patch = ExtractPatch(image, uv, n);
      if (t.patch.empty()) continue;
      if (warp) {
        // getRectSubPix replicates the border for the parts outside the image.
        cv::getRectSubPix(image, cv::Size(2 * n + 1, 2 * n + 1),
                          cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y())), t.context, CV_32F);
        t.last_context = t.context;
      }
      t.last_uv = uv;
      t.last_matched = frame_;
      t.last_seen = frame_;
      const int64_t id = NewId();
      tracks_.emplace(id, std::move(t));
      out.push_back({id, uv});
      ++stats->detected;
    }
  }
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    if (frame_ - it->second.last_seen > kForgetAfterImages)
      it = tracks_.erase(it);
    else
      ++it;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

OrbMatcher::OrbMatcher(const Config& config, std::filesystem::path image_dir)
    : ImageFrontend(config, std::move(image_dir)) {
  orb_ = cv::ORB::create(config_.frontend.orb_features, 1.2f, 8, 31, 0, 2, cv::ORB::HARRIS_SCORE, 31,
                         config_.frontend.fast_threshold);
}

std::vector<FeatureObservation> OrbMatcher::Process(const cv::Mat& image,
                                                    const std::vector<FeaturePrediction>& predictions, int new_wanted,
                                                    FrameTrackStats* stats) {
  const FrontendConfig& fe = config_.frontend;
  stats->predicted = static_cast<int>(predictions.size());
  std::vector<cv::KeyPoint> kps;
  cv::Mat desc;
  orb_->detectAndCompute(image, cv::noArray(), kps, desc);

  // Candidate matches of every predicted feature's descriptor (ids only, never pixels or S).
  struct Candidate {
    size_t prediction;
    int keypoint;
    int distance;
  };
  std::vector<Candidate> cand;
  for (size_t i = 0; i < predictions.size(); ++i) {
    const auto it = tracks_.find(predictions[i].id);
    if (it == tracks_.end()) continue;
    ++stats->known;
    it->second.last_seen = frame_;
    int best = 1 << 30, second = 1 << 30, best_j = -1;
    for (int j = 0; j < desc.rows; ++j) {
      const int d = static_cast<int>(cv::norm(it->second.descriptor, desc.row(j), cv::NORM_HAMMING));
      if (d < best) {
        second = best;
        best = d;
        best_j = j;
      } else if (d < second) {
        second = d;
      }
    }
    if (best_j >= 0 && best <= kOrbMaxHamming && best < kOrbRatio * second) cand.push_back({i, best_j, best});
  }
  // One keypoint serves one feature: the closest descriptor wins.
  std::stable_sort(cand.begin(), cand.end(),
                   [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  std::vector<bool> used(kps.size(), false);
  std::vector<int> match_of(predictions.size(), -1);
  for (const Candidate& c : cand) {
    if (used[static_cast<size_t>(c.keypoint)]) continue;
    used[static_cast<size_t>(c.keypoint)] = true;
    match_of[c.prediction] = c.keypoint;
  }
  std::vector<FeatureObservation> out;
  std::vector<Eigen::Vector2d> occupied;
  for (size_t i = 0; i < predictions.size(); ++i) {
    if (match_of[i] < 0) continue;
    const cv::Point2f& q = kps[static_cast<size_t>(match_of[i])].pt;
    out.push_back({predictions[i].id, Eigen::Vector2d(q.x, q.y)});
    occupied.emplace_back(q.x, q.y);
    ++stats->matched;
  }

  stats->wanted = new_wanted;
  if (new_wanted > 0) {
    std::vector<cv::KeyPoint> free_kps;
    std::vector<int> free_index;
    for (size_t j = 0; j < kps.size(); ++j)
      if (!used[j]) {
        free_kps.push_back(kps[j]);
        free_index.push_back(static_cast<int>(j));
      }
    for (size_t k : SelectInFreeCells(free_kps, image.size(), fe.grid_cols, fe.grid_rows, occupied, 0, fe.patch_size,
                                      new_wanted)) {
      Track t;
      t.descriptor = desc.row(free_index[k]).clone();
      t.last_seen = frame_;
      const int64_t id = NewId();
      tracks_.emplace(id, std::move(t));
      out.push_back({id, Eigen::Vector2d(free_kps[k].pt.x, free_kps[k].pt.y)});
      ++stats->detected;
    }
  }
  for (auto it = tracks_.begin(); it != tracks_.end();) {
    if (frame_ - it->second.last_seen > kForgetAfterImages)
      it = tracks_.erase(it);
    else
      ++it;
  }
  return out;
}

std::unique_ptr<ImageFrontend> MakeFrontend(const Config& config, const std::filesystem::path& image_dir) {
  if (config.frontend.matcher == FrontendMatcher::kOrb) return std::make_unique<OrbMatcher>(config, image_dir);
  return std::make_unique<PatchTracker>(config, image_dir);
}

}  // namespace vif::frontend
