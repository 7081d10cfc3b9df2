#include "progress.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "cli.h"

namespace vif::cli {

std::string FormatProgressLine(const std::string& label, double fraction, long frames, double realtime_factor,
                               double eta_s, int bar_width) {
  const double f = std::clamp(std::isfinite(fraction) ? fraction : 0.0, 0.0, 1.0);
  const int filled = static_cast<int>(std::floor(f * bar_width + 1e-9));
  std::string s = label + " [" + std::string(filled, '#') + std::string(bar_width - filled, '.') + "]";
  char buf[128];
  std::snprintf(buf, sizeof buf, " %3d%%  %ld frames", static_cast<int>(std::floor(100 * f + 1e-9)), frames);
  s += buf;
  if (realtime_factor > 0 && std::isfinite(realtime_factor)) {
    std::snprintf(buf, sizeof buf, "  %.*fx realtime", realtime_factor < 10 ? 1 : 0, realtime_factor);
    s += buf;
  }
  if (eta_s >= 0 && std::isfinite(eta_s)) {
    const long t = std::lround(eta_s);
    std::snprintf(buf, sizeof buf, "  ETA %ld:%02ld", t / 60, t % 60);
    s += buf;
  }
  return s;
}

bool ProgressWanted(bool quiet) { return !quiet && StderrIsTty(); }

ProgressBar::ProgressBar(bool enabled) : ProgressBar(enabled, std::cerr) {}

ProgressBar::ProgressBar(bool enabled, std::ostream& out) : enabled_(enabled), out_(out) {}

ProgressBar::~ProgressBar() {
  if (line_open_) out_ << "\n" << std::flush;
}

void ProgressBar::Start(const std::string& label) {
  if (line_open_) out_ << "\n";
  label_ = label;
  frames_ = 0;
  fraction_ = 0;
  log_seconds_ = 0;
  line_open_ = false;
  last_width_ = 0;
  start_ = std::chrono::steady_clock::now();
  last_draw_ = start_ - std::chrono::seconds(1);
}

void ProgressBar::Update(double fraction, double log_seconds) {
  ++frames_;
  fraction_ = fraction;
  log_seconds_ = log_seconds;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  Draw(fraction, log_seconds);
}

void ProgressBar::Finish() {
  if (!enabled_) return;
  Draw(1.0, log_seconds_);
  out_ << "\n" << std::flush;
  line_open_ = false;
}

std::function<void(double, double)> ProgressBar::Callback() {
  return [this](double fraction, double log_seconds) { Update(fraction, log_seconds); };
}

void ProgressBar::Draw(double fraction, double log_seconds) {
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rt = wall > 0 ? log_seconds / wall : 0.0;
  const double eta = fraction > 0 && fraction < 1 ? wall * (1 - fraction) / fraction : fraction >= 1 ? 0.0 : -1.0;
  std::string line = FormatProgressLine(label_, fraction, frames_, rt, eta);
  const size_t width = line.size();
  if (width < last_width_) line += std::string(last_width_ - width, ' ');
  last_width_ = width;
  out_ << "\r" << line << std::flush;
  line_open_ = true;
}

}  // namespace vif::cli
