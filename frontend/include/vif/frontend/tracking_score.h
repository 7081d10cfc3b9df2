#pragma once
/// \file
/// Scoring a front end on a rendered flight, where the truth of every track is known:
/// a feature is the room surface point \f$ X_W \f$ seen at its first observation from
/// the true camera pose (RoomSurfacePoint); in every later image its true pixel is the
/// projection of \f$ X_W \f$ from that image's true pose (camera.h), as the renderer's
/// `landmark_pixels.csv` is for the landmarks. (The landmarks themselves are no truth for a
/// track: FAST puts a corner 1 to 2 px from the apex of a landmark's mark, so the features
/// detected on marks sit that far from the landmark's pixel throughout, and features
/// detected elsewhere have no landmark.)
///
/// Per image, for the estimator's predictions of bound features:
/// - a *match* is a returned observation of a predicted id; it is *correct* when it lies
///   within `tolerance_px` of the true pixel (which may be closer to the edge than half a
///   patch: a front end may track a feature there);
/// - a prediction is *findable* when its true pixel lies inside the image, at least half
///   a patch from the edge.
/// Precision = correct / matches; recall = correct matches of findable predictions / findable.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "vif/core/config.h"
#include "vif/frontend/renderer.h"
#include "vif/pipeline/runner.h"

namespace vif::frontend {

/// Where every feature of a rendered flight truly is: the room surface point seen at its
/// first pixel (see the file comment).
class SurfaceTruth {
 public:
  /// `room`: the rendered room (ReadRenderedRoom, or the simulation's); `log`'s ground truth
  /// gives the true camera poses.
  SurfaceTruth(const sim::Box& room, const FlightLog& log, const Config& config);
  /// Binds the new feature `id` first seen at `uv` (px) in the image at `t_ns`; false when
  /// the pixel's ray meets no wall (it is then left out of the score).
  bool Bind(int64_t id, int64_t t_ns, const Eigen::Vector2d& uv);
  bool Bound(int64_t id) const { return X_W_.count(id) > 0; }
  /// The true pixel of the bound feature `id` in the image at `t_ns`; std::nullopt when it
  /// is not in front of the camera inside the image (or the stamp has no ground truth).
  std::optional<Eigen::Vector2d> Pixel(int64_t id, int64_t t_ns) const;

 private:
  sim::Box room_;
  const FlightLog& log_;
  Config config_;
  std::unordered_map<int64_t, Eigen::Vector3d> X_W_;  ///< truth point of every bound feature
};

/// The score of one image (see the file comment); `predicted` and `returned` count every
/// prediction and every returned match of a prediction, bound or not.
struct FrameScore {
  int64_t t_ns = 0;
  size_t predicted = 0;
  size_t returned = 0;
  size_t matches = 0;
  size_t correct = 0;
  size_t correct_findable = 0;  ///< correct matches of findable predictions
  size_t findable = 0;
  size_t findable_in_region = 0;  ///< findable and inside the searched σ ellipse of S
  size_t new_features = 0;
  size_t new_bound = 0;  ///< new features the truth could bind (on the room's surface)
  double precision() const { return matches ? static_cast<double>(correct) / matches : 0.0; }
  double recall() const { return findable ? static_cast<double>(correct_findable) / findable : 0.0; }
  double found() const { return predicted ? static_cast<double>(returned) / predicted : 0.0; }
  void Add(const FrameScore& o);
};

/// A scored run (see the file comment).
struct TrackingScore {
  FrameScore total;                     ///< the sum of `frames`
  std::vector<FrameScore> frames;       ///< one per image
  std::vector<double> errors_px;        ///< |uv − truth| of every correct match (px)
  std::vector<double> match_errors_px;  ///< |uv − truth| of every match whose truth is in the image (px)
  double precision() const { return total.precision(); }
  double recall() const { return total.recall(); }
  /// New features the truth could not bind.
  size_t new_off_surface() const { return total.new_features - total.new_bound; }
  /// Median and RMS of errors_px (0 when empty).
  double median_error_px() const;
  double rms_error_px() const;
};

/// The per-image scores summed over consecutive spans of `span_s` seconds from the first
/// image (t_ns of each sum: the span's start).
std::vector<FrameScore> ScoresPerSpan(const std::vector<FrameScore>& frames, double span_s);

/// CSV of per-image or per-span scores: `#t [s],predicted,found,matches,correct,findable,
/// findable_in_region,new,new_bound,precision,recall` (t from `t0_ns`).
std::string ScoresCsv(const std::vector<FrameScore>& frames, int64_t t0_ns);

/// "tracking against <truth>: precision P (c/m), recall R (c/f), found F, new N (b bound)"
/// of the scores summed in `total`.
std::string ScoreSummary(const FrameScore& total, const std::string& truth_name);

/// An ObservationSource that forwards to `inner` and scores what it returns against `truth`.
class ScoredSource : public ObservationSource {
 public:
  ScoredSource(ObservationSource& inner, SurfaceTruth& truth, const Config& config, double tolerance_px = 2.0);
  std::vector<FeatureObservation> Observe(int64_t t_ns, const ImageStamp& image,
                                          const std::vector<FeaturePrediction>& predictions, int new_wanted) override;
  const TrackingScore& score() const { return score_; }

 private:
  ObservationSource& inner_;
  SurfaceTruth& truth_;
  Config config_;
  double tolerance_px_;
  TrackingScore score_;
};

}  // namespace vif::frontend
