// The front end on the command line: `vif simulate --images` and `vif run` tracking the
// images (no features0, or --track; --matcher), lost-track reports, and bad input.
#include <gtest/gtest.h>

#include <filesystem>

#include "support/test_support.h"
#include "vif/io/euroc.h"

namespace vif {
namespace {

namespace fs = std::filesystem;
using test::RunVif;

std::string ConfigPath() { return (test::SourceDir() / "config" / "ardrone_sim.yaml").string(); }

std::string RunArgs(const fs::path& log, const fs::path& out, const std::string& extra) {
  return "run --estimator ekf --quiet --config " + ConfigPath() + " --log " + log.string() + " --out " + out.string() +
         " " + extra;
}

bool Has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class FrontendCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    const auto r = RunVif("simulate --out " + (dir_->path() / "flight").string() + " --duration 12 --seed 2 --images");
    ASSERT_EQ(r.exit_status, 0) << r.output;
    ASSERT_TRUE(Has(r.output, "rendered")) << r.output;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Flight() { return dir_->path() / "flight"; }
  static test::TempDir* dir_;
  test::TempDir tmp_;
};
test::TempDir* FrontendCli::dir_ = nullptr;

TEST_F(FrontendCli, SimulateImagesWritesOnePngPerStampAndTheTruth) {
  const FlightLog log = ReadFlightLog(Flight());
  size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(Flight() / "mav0/cam0/data")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, log.images.size());
  for (const auto& im : log.images) EXPECT_TRUE(fs::exists(Flight() / "mav0/cam0/data" / im.file)) << im.file;
  EXPECT_TRUE(fs::exists(Flight() / "mav0/cam0/landmark_pixels.csv"));
  EXPECT_TRUE(fs::exists(Flight() / "mav0/cam0/render.yaml"));
}

TEST_F(FrontendCli, ImageFlagsAreChecked) {
  auto r = RunVif("simulate --out " + (tmp_ / "x").string() + " --duration 2 --motion-blur 0.01");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_TRUE(Has(r.output, "need --images")) << r.output;
  r = RunVif("simulate --out " + (tmp_ / "x").string() + " --duration 2 --images --exposure-change 2");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_TRUE(Has(r.output, "--exposure-change")) << r.output;
  EXPECT_FALSE(fs::exists(tmp_ / "x"));
  r = RunVif(RunArgs(Flight(), tmp_ / "run", "--track --matcher sift"));
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_TRUE(Has(r.output, "--matcher must be patch or orb")) << r.output;
}

TEST_F(FrontendCli, TracksImagesWhenTheLogHasNoFeatures) {
  fs::copy(Flight(), tmp_ / "images_only", fs::copy_options::recursive);
  fs::remove_all(tmp_ / "images_only/mav0/features0");
  const auto r = RunVif(RunArgs(tmp_ / "images_only", tmp_ / "run", ""));
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "front end patch:")) << r.output;
  EXPECT_FALSE(Has(r.output, "LOST TRACK")) << r.output;
  EXPECT_TRUE(fs::exists(tmp_ / "run/summary.json"));
  // With features0 and no --track, features0 is used (no front end).
  const auto f0 = RunVif(RunArgs(Flight(), tmp_ / "run_f0", ""));
  ASSERT_EQ(f0.exit_status, 0) << f0.output;
  EXPECT_FALSE(Has(f0.output, "front end")) << f0.output;
  // --track forces it; --matcher orb picks the descriptor matcher.
  const auto orb = RunVif(RunArgs(Flight(), tmp_ / "run_orb", "--track --matcher orb"));
  ASSERT_EQ(orb.exit_status, 0) << orb.output;
  EXPECT_TRUE(Has(orb.output, "front end orb:")) << orb.output;
}

TEST_F(FrontendCli, ConstantVelocityLostTrackIsReportedClearly) {
  const auto r = RunVif(RunArgs(Flight(), tmp_ / "run_cv", "--track --model constvel"));
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "LOST TRACK")) << r.output;
  EXPECT_TRUE(Has(r.output, "not supported by vision")) << r.output;
  EXPECT_TRUE(Has(test::ReadFile(tmp_ / "run_cv/summary.json"), "lost_track"));
  const auto drag = RunVif(RunArgs(Flight(), tmp_ / "run_drag", "--track"));
  ASSERT_EQ(drag.exit_status, 0) << drag.output;
  EXPECT_FALSE(Has(drag.output, "LOST TRACK")) << drag.output;
  EXPECT_FALSE(Has(test::ReadFile(tmp_ / "run_drag/summary.json"), "lost_track"));
}

TEST_F(FrontendCli, BadImagesExitOneNamingTheFileAndKeepTheOldResult) {
  fs::copy(Flight(), tmp_ / "broken", fs::copy_options::recursive);
  const FlightLog log = ReadFlightLog(Flight());
  const auto good = RunVif(RunArgs(tmp_ / "broken", tmp_ / "run", "--track"));
  ASSERT_EQ(good.exit_status, 0) << good.output;
  const std::string before = test::ReadFile(tmp_ / "run/trajectory.tum");
  const std::string victim = log.images[20].file;
  test::WriteFile(tmp_ / "broken/mav0/cam0/data" / victim, "garbage");
  const auto r = RunVif(RunArgs(tmp_ / "broken", tmp_ / "run", "--track"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_TRUE(Has(r.output, victim)) << r.output;
  EXPECT_EQ(test::ReadFile(tmp_ / "run/trajectory.tum"), before);
  // No images at all: --track is a usage error.
  fs::remove_all(tmp_ / "broken/mav0/cam0");
  const auto none = RunVif(RunArgs(tmp_ / "broken", tmp_ / "run2", "--track"));
  EXPECT_EQ(none.exit_status, 2) << none.output;
  EXPECT_TRUE(Has(none.output, "no cam0 images")) << none.output;
}

}  // namespace
}  // namespace vif
