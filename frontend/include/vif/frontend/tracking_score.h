#pragma once
/// \file
/// Scoring a front end on a rendered flight, where the truth of every track is known:
/// a feature is the room surface point \f$ X_W \f$ seen at its first observation from
/// the true camera pose (RoomRenderer::SurfacePoint); in every later image its true
/// pixel is the projection of \f$ X_W \f$ from that image's true pose (camera.h).
///
/// Per image, for the estimator's predictions of features with a known \f$ X_W \f$:
/// - a *match* is a returned observation of a predicted id; it is *correct* when it lies
///   within `tolerance_px` of the true pixel;
/// - a prediction is *findable* when its true pixel lies inside the image, at least half
///   a patch from the edge.
/// Precision = correct / matches; recall = correct / findable.

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "vif/core/config.h"
#include "vif/frontend/renderer.h"
#include "vif/pipeline/runner.h"

namespace vif::frontend {

/// Totals of a scored run (see the file comment).
struct TrackingScore {
  size_t matches = 0;
  size_t correct = 0;
  size_t findable = 0;
  size_t findable_in_region = 0;  ///< findable and inside the searched σ ellipse of S
  size_t new_features = 0;
  size_t new_off_surface = 0;     ///< new features whose pixel could not be ray-cast
  std::vector<double> errors_px;  ///< |uv − truth| of every correct match (px)
  std::vector<double> match_errors_px;  ///< |uv − truth| of every match whose truth is in the image (px)
  double precision() const { return matches ? static_cast<double>(correct) / matches : 0.0; }
  double recall() const { return findable ? static_cast<double>(correct) / findable : 0.0; }
  /// Median and RMS of errors_px (0 when empty).
  double median_error_px() const;
  double rms_error_px() const;
};

/// An ObservationSource that forwards to `inner` and scores what it returns against the
/// truth of the rendered flight `log` (its ground truth gives the true camera poses).
class ScoredSource : public ObservationSource {
 public:
  ScoredSource(ObservationSource& inner, const RoomRenderer& renderer, const FlightLog& log, const Config& config,
               double tolerance_px = 2.0);
  std::vector<FeatureObservation> Observe(int64_t t_ns, const ImageStamp& image,
                                          const std::vector<FeaturePrediction>& predictions,
                                          int new_wanted) override;
  const TrackingScore& score() const { return score_; }

 private:
  ObservationSource& inner_;
  const RoomRenderer& renderer_;
  const FlightLog& log_;
  Config config_;
  double tolerance_px_;
  std::unordered_map<int64_t, Eigen::Vector3d> X_W_;  ///< truth point of every feature
  TrackingScore score_;
};

}  // namespace vif::frontend
