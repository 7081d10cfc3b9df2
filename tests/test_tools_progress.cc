// The progress bar: its line text, and that it writes nothing unless enabled.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "progress.h"

namespace vif::cli {
namespace {

TEST(ProgressLine, ShowsBarPercentFramesRealtimeAndEta) {
  EXPECT_EQ(FormatProgressLine("ekf", 0.5, 210, 35.2, 4.4, 10),
            "ekf [#####.....]  50%  210 frames  35x realtime  ETA 0:04");
  EXPECT_EQ(FormatProgressLine("x", 1.0, 7, 2.25, 0.0, 4), "x [####] 100%  7 frames  2.2x realtime  ETA 0:00");
  EXPECT_EQ(FormatProgressLine("x", 0.0, 0, 0.0, -1.0, 4), "x [....]   0%  0 frames");
  EXPECT_EQ(FormatProgressLine("x", 0.25, 1, 1.0, 125.0, 4), "x [#...]  25%  1 frames  1.0x realtime  ETA 2:05");
  // Out-of-range inputs are clamped or left out, never garbage.
  EXPECT_EQ(FormatProgressLine("x", 1.7, 1, std::nan(""), std::nan(""), 4), "x [####] 100%  1 frames");
  EXPECT_EQ(FormatProgressLine("x", -0.2, 1, -3.0, -1.0, 4), "x [....]   0%  1 frames");
}

TEST(ProgressBar, DisabledWritesNothing) {
  std::ostringstream out;
  {
    ProgressBar bar(false, out);
    bar.Start("run");
    auto cb = bar.Callback();
    for (int i = 0; i < 100; ++i) cb(i / 100.0, i * 0.1);
    bar.Finish();
  }
  EXPECT_TRUE(out.str().empty()) << out.str();
}

TEST(ProgressBar, EnabledRedrawsOneLineAndEndsIt) {
  std::ostringstream out;
  ProgressBar bar(true, out);
  bar.Start("run");
  bar.Update(0.3, 3.0);  // first update draws at once
  bar.Update(0.4, 4.0);  // within 100 ms: not drawn
  bar.Finish();
  const std::string s = out.str();
  ASSERT_FALSE(s.empty());
  EXPECT_EQ(s.front(), '\r');
  EXPECT_NE(s.find("run [######..............]  30%  1 frames"), std::string::npos) << s;
  EXPECT_EQ(s.find(" 40%"), std::string::npos) << s;
  EXPECT_NE(s.find("100%  2 frames"), std::string::npos) << s;
  EXPECT_EQ(s.back(), '\n');
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 1);
}

}  // namespace
}  // namespace vif::cli
