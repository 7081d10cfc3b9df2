// Lost-track spans and the front end's one-line summary.
#include "vif/frontend/tracking_report.h"

#include <cstdio>
#include <map>

namespace vif::frontend {
namespace {

std::string Fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

}  // namespace

std::vector<RunEvent> TrackingLossEvents(const RunResult& result, const std::vector<FrameTrackStats>& stats,
                                         double camera_period_s, const TrackingLossOptions& options) {
  std::map<int64_t, const FrameTrackStats*> stats_at;
  for (const auto& s : stats) stats_at[s.t_ns] = &s;
  const int64_t t0 = result.frames.empty() ? 0 : result.frames.front().t_ns;
  std::vector<RunEvent> events;
  size_t i = 0;
  const size_t n = std::min(result.frames.size(), result.reports.size());
  const auto lost = [&](size_t k) {
    const FrameReport& r = result.reports[k];
    const auto s = stats_at.find(result.frames[k].t_ns);
    const bool had_features = r.in_state > 0 || (s != stats_at.end() && s->second->predicted > 0);
    return had_features && r.inliers < options.min_used;
  };
  while (i < n) {
    if (!lost(i)) {
      ++i;
      continue;
    }
    size_t j = i;
    int clipped = 0, searched = 0;
    while (j < n && lost(j)) {
      const auto s = stats_at.find(result.frames[j].t_ns);
      if (s != stats_at.end()) {
        clipped += s->second->clipped;
        searched += s->second->known;
      }
      ++j;
    }
    const double a = (result.frames[i].t_ns - t0) * 1e-9, b = (result.frames[j - 1].t_ns - t0) * 1e-9;
    const double duration = b - a + camera_period_s;
    if (duration >= options.min_duration_s) {
      std::string detail = "lost track from " + Fixed(a, 3) + " s to " + Fixed(b + camera_period_s, 3) + " s (" +
                           std::to_string(j - i) + " images): fewer than " + std::to_string(options.min_used) +
                           " feature observations used per image";
      if (searched > 0)
        detail += "; " + std::to_string(clipped) + " of " + std::to_string(searched) +
                  " searches clipped (predicted region larger than frontend.max_search_radius_px)";
      detail += "; the estimate there rests on the process model alone";
      events.push_back({"lost_track", result.frames[i].t_ns, detail});
    }
    i = j;
  }
  return events;
}

std::string TrackingSummary(const ImageFrontend& frontend, const std::vector<RunEvent>& losses, double log_seconds) {
  long predicted = 0, matched = 0, detected = 0;
  double seconds = 0;
  for (const auto& s : frontend.frame_stats()) {
    predicted += s.predicted;
    matched += s.matched;
    detected += s.detected;
    seconds += s.seconds;
  }
  const size_t images = frontend.frame_stats().size();
  std::string out = "front end " + frontend.Name() + ": " + std::to_string(images) + " images, " +
                    std::to_string(matched) + " of " + std::to_string(predicted) + " predicted features found (" +
                    Fixed(predicted ? 100.0 * matched / predicted : 0.0, 1) + "%), " + std::to_string(detected) +
                    " new, " + Fixed(images ? 1e3 * seconds / images : 0.0, 2) + " ms per image";
  if (!losses.empty()) {
    out += "\nLOST TRACK in " + std::to_string(losses.size()) + " span(s) (see summary.json events 'lost_track'):";
    for (const auto& e : losses) out += "\n  " + e.detail;
    out += "\nThe trajectory in those spans is not supported by vision";
    if (log_seconds > 0) out += " (log of " + Fixed(log_seconds, 1) + " s)";
    out += ".";
  }
  return out;
}

}  // namespace vif::frontend
