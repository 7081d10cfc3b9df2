#pragma once
// A one-line progress bar on stderr for long runs: frames done, realtime factor, ETA.
// Drawn only when enabled (not --quiet and stderr is a terminal); otherwise every
// call is a no-op, so piped or logged output never holds carriage returns.

#include <chrono>
#include <functional>
#include <iosfwd>
#include <string>

namespace vif::cli {

/// The text of one progress line, e.g.
/// `ekf_drag [##########..........]  50%  210 frames  35x realtime  ETA 0:04`.
/// `fraction` in [0, 1] (clamped); `realtime_factor` = log seconds per wall second
/// (omitted when not positive); `eta_s` (omitted when negative or not finite).
std::string FormatProgressLine(const std::string& label, double fraction, long frames, double realtime_factor,
                               double eta_s, int bar_width = 20);

/// Whether a bar should be drawn: not `quiet` and stderr is a terminal.
bool ProgressWanted(bool quiet);

class ProgressBar {
 public:
  /// `enabled` false: nothing is ever written. Draws on `out` (stderr by default).
  explicit ProgressBar(bool enabled);
  ProgressBar(bool enabled, std::ostream& out);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  /// Starts a new task: resets the frame count and the clock, ends any previous line.
  void Start(const std::string& label);
  /// One frame done at `fraction` of the task and `log_seconds` of log time; redraws
  /// at most 10 times a second.
  void Update(double fraction, double log_seconds);
  /// Draws the final state of the task and ends the line.
  void Finish();
  /// A RunOptions::progress callback that calls Update (the bar must outlive it).
  std::function<void(double, double)> Callback();

 private:
  void Draw(double fraction, double log_seconds);

  bool enabled_;
  std::ostream& out_;
  std::string label_;
  long frames_ = 0;
  double fraction_ = 0;
  double log_seconds_ = 0;
  bool line_open_ = false;
  size_t last_width_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace vif::cli
