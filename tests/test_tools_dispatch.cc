// The mapping of errors to exit statuses and messages (cli::Dispatch): a script can tell
// bad input (1), bad flags (2) and a bug in vif (3) apart.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.h"
#include "vif/core/error.h"

namespace vif::cli {
namespace {

struct Outcome {
  int status = -1;
  std::string err;
};

Outcome RunThrowing(const std::function<void()>& body) {
  Command c;
  c.name = "probe";
  c.run = [&](const Args&) {
    body();
    return kExitOk;
  };
  ::testing::internal::CaptureStderr();
  Outcome o;
  o.status = Dispatch(c, {});
  o.err = ::testing::internal::GetCapturedStderr();
  return o;
}

TEST(Dispatch, BadInputExitsOneWithTheFileAndLine) {
  const Outcome o = RunThrowing([] { throw InputError("imu.csv", 12, "a stamp goes back"); });
  EXPECT_EQ(o.status, kExitBadInput);
  EXPECT_EQ(o.err, "vif probe: error: imu.csv:12: a stamp goes back\n");
}

TEST(Dispatch, ConfigAndEstimatorErrorsAreBadInput) {
  const Outcome config = RunThrowing([] {
    throw ConfigError(
        {{"c.yaml", "smoother.window_frames", "must be >= 1"}, {"c.yaml", "camera.pixel_sigma", "must be > 0"}});
  });
  EXPECT_EQ(config.status, kExitBadInput);
  EXPECT_EQ(config.err,
            "vif probe: error: invalid configuration (2 problems):\n"
            "  c.yaml: smoother.window_frames: must be >= 1\n"
            "  c.yaml: camera.pixel_sigma: must be > 0\n");
  EXPECT_EQ(RunThrowing([] { throw EstimatorError("no static window to start from"); }).status, kExitBadInput);
  EXPECT_EQ(RunThrowing([] {
              throw std::filesystem::filesystem_error("cannot write", std::filesystem::path("/x"),
                                                      std::make_error_code(std::errc::permission_denied));
            }).status,
            kExitBadInput);
}

TEST(Dispatch, UsageErrorsExitTwo) {
  EXPECT_EQ(RunThrowing([] { throw UsageError("--out is required"); }).status, kExitUsage);
}

TEST(Dispatch, InternalErrorsExitThreeAndSaySo) {
  const Outcome o = RunThrowing([] { throw InternalError("smoother: node 7 is not in the window"); });
  EXPECT_EQ(o.status, kExitInternal);
  EXPECT_NE(o.err.find("vif probe: internal error: smoother: node 7 is not in the window"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("a bug in vif"), std::string::npos) << o.err;
}

}  // namespace
}  // namespace vif::cli
