// `vif run` and `vif demo` on the command line: exit statuses and messages for bad
// input, and a good run's folder.
#include <gtest/gtest.h>

#include <algorithm>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/eval/evaluate.h"
#include "vif/io/json.h"
#include "vif/io/trajectory_io.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

using test::RunVif;

std::string ConfigPath() { return (test::SourceDir() / "config" / "ardrone_sim.yaml").string(); }

class CliRun : public ::testing::Test {
 protected:
  void SetUp() override {
    Config c = LoadConfig(ConfigPath());
    c.sim.duration_s = 6.0;
    sim::WriteSimulation(sim::Simulate(c), dir_ / "flight");
  }
  test::TempDir dir_;
};

TEST_F(CliRun, GoodRunWritesTheRunFolder) {
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                        " --out " + (dir_ / "run").string() + " --init-from-gt");
  ASSERT_EQ(r.exit_status, 0) << r.output;
  for (const char* f : {"trajectory.tum", "states.csv", "timing.csv", "summary.json", "config.yaml"})
    EXPECT_TRUE(std::filesystem::exists(dir_ / "run" / f)) << f;
  EXPECT_EQ(test::ReadFile(dir_ / "run" / "trajectory.tum").find("nan"), std::string::npos);
}

TEST_F(CliRun, DurationCutsTheLogAndTheSummaryCountsWhatWasUsed) {
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                        " --out " + (dir_ / "run").string() + " --init-from-gt --duration 2 --quiet");
  ASSERT_EQ(r.exit_status, 0) << r.output;
  const json::Value s = json::ReadFile(dir_ / "run" / "summary.json");
  EXPECT_EQ(s.at("counts").at("imu_samples").get<int64_t>(), 400);          // 2 s at 200 Hz
  EXPECT_EQ(s.at("counts").at("imu_samples_in_log").get<int64_t>(), 1201);  // the whole 6 s log
  EXPECT_EQ(s.at("counts").at("frames").get<int64_t>(), 13);                // 2 s at 7 Hz
}

TEST_F(CliRun, UsageErrorsExitTwo) {
  auto r = RunVif("run --config " + ConfigPath());
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.output.find("missing required flag '--estimator'"), std::string::npos) << r.output;
  r = RunVif("run --estimator kalman --config x --log y --out z");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.output.find("ekf, smoother or batch"), std::string::npos) << r.output;
  r = RunVif("run --bogus");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.output.find("unknown flag '--bogus'"), std::string::npos) << r.output;
}

TEST_F(CliRun, MissingLogExitsOneAndNamesIt) {
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "nope").string() +
                        " --out " + (dir_ / "run").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find((dir_ / "nope").string()), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "run"));
}

TEST_F(CliRun, BadImuRowExitsOneWithFileAndLineAndKeepsAGoodResult) {
  const auto good = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                           " --out " + (dir_ / "run").string() + " --init-from-gt");
  ASSERT_EQ(good.exit_status, 0) << good.output;
  const std::string before = test::ReadFile(dir_ / "run" / "trajectory.tum");
  const auto imu = dir_ / "flight" / "mav0" / "imu0" / "data.csv";
  std::string text = test::ReadFile(imu);
  size_t line_start = 0;
  for (int i = 0; i < 9; ++i) line_start = text.find('\n', line_start) + 1;  // line 10
  const size_t comma = text.find(',', line_start);
  text.replace(comma + 1, text.find(',', comma + 1) - comma - 1, "nan");
  test::WriteFile(imu, text);
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                        " --out " + (dir_ / "run").string() + " --init-from-gt");
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("data.csv:10"), std::string::npos) << r.output;
  EXPECT_EQ(test::ReadFile(dir_ / "run" / "trajectory.tum"), before) << "a good result was overwritten";
}

TEST_F(CliRun, BadConfigExitsOneListingEveryProblem) {
  test::WriteFile(dir_ / "bad.yaml", "camera:\n  pixel_sigma: -1\nmodel:\n  k1: oops\n  nonsense: 3\n");
  const auto r = RunVif("run --estimator ekf --config " + (dir_ / "bad.yaml").string() + " --log " +
                        (dir_ / "flight").string() + " --out " + (dir_ / "run").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("camera.pixel_sigma"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("model.k1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("model.nonsense"), std::string::npos) << r.output;
}

TEST_F(CliRun, NonStaticStartWithoutGroundTruthInitExitsOneWithAClearMessage) {
  Config c = LoadConfig(ConfigPath());
  c.sim.duration_s = 4.0;
  sim::Simulation s = sim::Simulate(c);
  // Drop the first 3 s (the still hover) so the log starts in flight.
  const int64_t cut = s.log.imu.front().t_ns + 3'000'000'000;
  s.log.imu.erase(s.log.imu.begin(),
                  std::find_if(s.log.imu.begin(), s.log.imu.end(), [&](const ImuSample& x) { return x.t_ns >= cut; }));
  sim::WriteSimulation(s, dir_ / "moving");
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "moving").string() +
                        " --out " + (dir_ / "run2").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("not static"), std::string::npos) << r.output;
}

TEST_F(CliRun, ReaderWarningsAreShownEvenWhenTheRunThenFails) {
  Config c = LoadConfig(ConfigPath());
  c.sim.duration_s = 4.0;
  sim::Simulation s = sim::Simulate(c);
  const int64_t cut = s.log.imu.front().t_ns + 3'000'000'000;  // starts in flight: static init fails
  s.log.imu.erase(s.log.imu.begin(),
                  std::find_if(s.log.imu.begin(), s.log.imu.end(), [&](const ImuSample& x) { return x.t_ns >= cut; }));
  sim::WriteSimulation(s, dir_ / "moving");
  const auto imu = dir_ / "moving" / "mav0" / "imu0" / "data.csv";
  test::WriteFile(imu, test::ReadFile(imu) + "end of export,,,,,,\n");
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "moving").string() +
                        " --out " + (dir_ / "run2").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("not static"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("warning: " + imu.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the file ends with 1 line(s) that are not data rows"), std::string::npos) << r.output;
}

TEST_F(CliRun, ALogWithNothingToSeeExitsOneUnlessNoVision) {
  std::filesystem::remove_all(dir_ / "flight" / "mav0" / "cam0");
  std::filesystem::remove_all(dir_ / "flight" / "mav0" / "features0");
  const std::string run = "run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                          " --init-from-gt --quiet --out ";
  auto r = RunVif(run + (dir_ / "run").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("the log has neither mav0/cam0/data.csv nor mav0/features0/data.csv"), std::string::npos)
      << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "run"));
  r = RunVif(run + (dir_ / "run").string() + " --no-vision");
  EXPECT_EQ(r.exit_status, 0) << r.output;
}

TEST_F(CliRun, ALogBeyondTheConfigsPlausibilityLimitsNamesFileLineAndLimit) {
  const auto gt = dir_ / "flight" / "mav0" / "state_groundtruth_estimate0" / "data.csv";
  std::string text = test::ReadFile(gt);
  const size_t line3 = text.find('\n', text.find('\n') + 1) + 1;
  const size_t comma = text.find(',', line3);
  text.replace(comma + 1, text.find(',', comma + 1) - comma - 1, "1e300");  // p_x on line 3
  test::WriteFile(gt, text);
  const auto r = RunVif("run --estimator ekf --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
                        " --init-from-gt --quiet --out " + (dir_ / "run").string());
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find(gt.string() + ":3: position (p_x, p_y, p_z) [1e+300"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "run"));
}

}  // namespace
}  // namespace vif

namespace vif {
namespace {

// --imu-rate writes a pose at every IMU sample for every estimator: the smoothers' poses
// between their nodes are dead-reckoned from the smoothed nodes, so stamps increase and
// the poses stay on the flight.
TEST_F(CliRun, ImuRateOutputHasAPoseAtEveryImuSampleForEveryEstimator) {
  const Trajectory gt = ReadTrajectory(dir_ / "flight" / "mav0" / "state_groundtruth_estimate0" / "data.csv");
  for (const std::string estimator : {"ekf", "smoother", "batch"}) {
    const std::filesystem::path out = dir_ / ("run_" + estimator);
    const auto r =
        RunVif("run --estimator " + estimator + " --config " + ConfigPath() + " --log " + (dir_ / "flight").string() +
               " --out " + out.string() + " --init-from-gt --imu-rate --duration 3 --quiet");
    ASSERT_EQ(r.exit_status, 0) << estimator << ": " << r.output;
    const Trajectory est = ReadTrajectory(out / "trajectory.tum");
    EXPECT_EQ(est.poses.size(), 600u) << estimator;  // 3 s at 200 Hz
    eval::EvaluationOptions o;
    o.alignment = eval::AlignmentMode::kNone;
    EXPECT_LT(eval::Evaluate(gt, est, o).ate_m.max, 0.05) << estimator;
  }
}

}  // namespace
}  // namespace vif
