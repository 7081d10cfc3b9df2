#pragma once
/// \file
/// What a run with an image front end says about tracking: spans in which the estimator
/// lost track (RunEvent "lost_track", added to summary.json by the tool) and a one-line
/// summary for the terminal.
///
/// An image *loses track* when fewer than `min_used` feature observations were used by
/// the estimator's update (FrameReport::inliers) although it had features
/// (FrameReport::in_state > 0, or the front end was given predictions). A run of such
/// images lasting at least `min_duration_s` (first to last stamp plus one camera period)
/// is a lost-track span: the estimate there rests on the process model alone, so with a
/// vision-only model (constvel) it is not to be trusted.

#include <string>
#include <vector>

#include "vif/frontend/tracker.h"
#include "vif/pipeline/runner.h"

namespace vif::frontend {

/// Thresholds of TrackingLossEvents.
struct TrackingLossOptions {
  int min_used = 3;             ///< fewer used observations than this: the image lost track
  double min_duration_s = 1.5;  ///< shorter spans are not reported (s)
};

/// The lost-track spans of `result` (one RunEvent each, kind "lost_track", detail with the
/// span, its number of images, and how many of the front end's searches had to be clipped
/// because the predicted region was larger than the search cap). `stats` are the front
/// end's per-image statistics (matched by stamp); `camera_period_s` the nominal period.
std::vector<RunEvent> TrackingLossEvents(const RunResult& result, const std::vector<FrameTrackStats>& stats,
                                         double camera_period_s, const TrackingLossOptions& options = {});

/// "front end <name>: N images, predicted P, matched M (x%), new F, t ms per image" and, when
/// there are lost-track spans, how much of the log they cover.
std::string TrackingSummary(const ImageFrontend& frontend, const std::vector<RunEvent>& losses, double log_seconds);

}  // namespace vif::frontend
