// The estimators on a semi-real flight: EuRoC V1_01_easy's real IMU and ground truth
// with synthetic vision (`vif simulate --from-log`), run start to end from the first
// ground-truth pose; the error is checked against ground truth after a 4-DoF
// (position + yaw) alignment.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/eval/alignment.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"
#include "vif/smoother/smoother.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

// Semi-real V1_01 with euroc.yaml: the recording's IMU and ground truth, synthetic vision
// drawn with `seed` (vif simulate --from-log --seed).
sim::Simulation V101FromLogWithSeed(uint64_t seed) {
  const fs::path log_dir = test::DataDir() / "euroc/V1_01_easy";
  Config rig = LoadConfig(test::SourceDir() / "config/euroc.yaml", log_dir);
  rig.sim.seed = seed;
  sim::SimulationRequest request;
  request.from_log = log_dir;
  return sim::Simulate(rig, request);
}

// Seed 1, made once for the tests that share it.
const sim::Simulation& V101FromLog() {
  static const sim::Simulation s = V101FromLogWithSeed(1);
  return s;
}

struct Ate {
  double rmse = 0, max = 0;
};

// Runs `estimator` start to end and returns its ATE after a position + yaw alignment.
Ate RunStartToEnd(Estimator& estimator, RunResult* out) {
  const sim::Simulation& s = V101FromLog();
  const Config& c = s.config;
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(estimator, s.log, c, ro);

  // Start to end: every image of the log after the initial pose is processed.
  const int64_t t_first = s.log.ground_truth.front().t_ns;
  const int64_t t_last = std::min(s.log.imu.back().t_ns, s.log.ground_truth.back().t_ns);
  size_t images_in_span = 0;
  for (const auto& im : s.log.images) images_in_span += im.t_ns > t_first && im.t_ns <= t_last ? 1 : 0;
  EXPECT_GT(r.frames.size(), 1000u);
  EXPECT_GE(r.frames.size(), images_in_span - 1);
  EXPECT_GT(r.log_seconds, 140.0);
  // The ground phase is found and bridged with zero-velocity updates.
  EXPECT_TRUE(std::any_of(r.events.begin(), r.events.end(), [](const RunEvent& e) { return e.kind == "standstill"; }));

  // IMU positions of the estimate and of the ground truth at the image stamps.
  const Trajectory est = ToImuTrajectory(r.frames, c);
  Eigen::Matrix3Xd p_E(3, est.poses.size()), p_G(3, est.poses.size());
  for (size_t i = 0; i < est.poses.size(); ++i) {
    EXPECT_TRUE(r.frames[i].x.ToAmbient().allFinite() && r.frames[i].P.allFinite()) << "frame " << i;
    const auto g = sim::InterpolateGroundTruth(s.log.ground_truth, r.frames[i].t_ns);
    EXPECT_TRUE(g.has_value());
    p_E.col(static_cast<Eigen::Index>(i)) = est.poses[i].p;
    p_G.col(static_cast<Eigen::Index>(i)) = g->p_W_I;
  }
  const eval::Similarity3 T = eval::AlignPositionYaw(p_E, p_G);
  Ate a;
  double ss = 0;
  for (Eigen::Index i = 0; i < p_E.cols(); ++i) {
    const double e = (T.Apply(Eigen::Vector3d(p_E.col(i))) - p_G.col(i)).norm();
    ss += e * e;
    a.max = std::max(a.max, e);
  }
  a.rmse = std::sqrt(ss / static_cast<double>(p_E.cols()));
  std::cout << "V1_01_easy from-log " << estimator.Name() << ": " << r.frames.size() << " images over " << r.log_seconds
            << " s, ATE (posyaw) " << a.rmse << " m, max " << a.max << " m\n";
  if (out) *out = r;
  return a;
}

// Bounds for all: a diverged run is metres off in this 3 x 3 m room.
TEST(RealDataEkf, FromLogV101RunsStartToEndWithinTheErrorBound) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  Ekf ekf(V101FromLog().config);
  const Ate a = RunStartToEnd(ekf, nullptr);
  // Measured 0.054 m ATE and 0.13 m max (0.049 / 0.12 before inverse-depth features
  // behind their anchor were deleted).
  EXPECT_LT(a.rmse, 0.10);
  EXPECT_LT(a.max, 0.40);
}

// The EKF's unaligned error on semi-real V1_01 over 20 seeds of synthetic vision (the
// IMU and ground truth are the recording's; each seed draws another map and pixel noise).
// Before inverse-depth features behind their anchor were deleted, seed 4 ended 426 m off:
// during the 5.1 s standstill six of its ten features walked below zero inverse depth and
// turned take-off's velocity around. Measured 0.052-0.093 m over seeds 1-20 (vif evaluate
// --align none); one seed's run takes about 3 s.
TEST(RealDataEkf, FromLogV101UnalignedErrorOnTwentySeeds) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const sim::Simulation s = V101FromLogWithSeed(seed);
    Ekf ekf(s.config);
    RunOptions ro;
    ro.init_from_ground_truth = true;
    const RunResult r = RunEstimator(ekf, s.log, s.config, ro);
    ASSERT_GT(r.frames.size(), 1000u) << "seed " << seed;
    const Trajectory est = ToImuTrajectory(r.frames, s.config);
    double ss = 0;
    for (size_t i = 0; i < est.poses.size(); ++i) {
      const auto g = sim::InterpolateGroundTruth(s.log.ground_truth, r.frames[i].t_ns);
      ASSERT_TRUE(g.has_value());
      ss += (est.poses[i].p - g->p_W_I).squaredNorm();
    }
    const double ate = std::sqrt(ss / static_cast<double>(est.poses.size()));
    std::cout << "V1_01_easy from-log seed " << seed << ": EKF ATE (unaligned) " << ate << " m\n";
    EXPECT_LE(ate, 0.10) << "seed " << seed;
  }
}

TEST(RealDataSmoother, FromLogV101RunsStartToEndWithinTheErrorBound) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  Smoother smoother(V101FromLog().config);
  RunResult r;
  const Ate a = RunStartToEnd(smoother, &r);
  // Measured 0.041 m ATE and 0.11 m max with keyframes and a map of 100 features
  // (euroc.yaml; 0.047 / 0.11 at the EKF's 30, the bound's reason), 0.053 / 0.13 with
  // consecutive frames at 30; 0.057 / 0.12 at the EKF's 10 tracked features
  // (smoother.min_tracked 0), and 0.070 / 0.18 there when lost features were also
  // marginalised with their last frame (smoother.keep_lost_features false): the window
  // then matched 19 % fewer observations than the EKF. Before the standstill's
  // zero-velocity updates it diverged (8.6 km): on the ground the drag model's readings
  // looked like 0.1 m/s of motion and, without parallax, the smoother put every feature at
  // infinity.
  EXPECT_LT(a.rmse, 0.045);
  EXPECT_LT(a.max, 0.2);
  // A feature deleted while keyframes still see it leaves a prior that informs only their
  // poses (their velocities and biases get nothing from it, eigenvalues 1e-16 of the
  // largest), which stays rank-deficient until they leave: measured none in 1,329 (2 in 1,458
  // marginalisations at 30 features). A prior that lost information would show in most of them.
  int64_t deficient = -1, marginalized = 0;
  for (const auto& [name, count] : r.estimator_counters) {
    if (name == "prior_rank_deficiencies") deficient = count;
    if (name == "nodes_marginalized") marginalized = count;
  }
  EXPECT_GE(deficient, 0);
  EXPECT_GT(marginalized, 1000);
  EXPECT_LE(deficient, marginalized / 100);
}

// Take-off in a window of 20 frames (semi-real V1_01 seed 3, the first 12 s). When each
// solve stopped at 20 iterations, nine of them in the standstill ended unconverged, every
// next image went on from where the last had stopped, and the gyro bias walked 0.01 rad/s
// in 0.6 s (its random walk allows 2e-5): the attitude was off at take-off, and the window
// was 10 m away at 12 s (13 m ATE over the whole log). Run to the stopping rule (the
// default cap, 50, is reached once here), it stays within 0.11 m.
TEST(RealDataSmoother, FromLogV101TakeOffInALongerWindowConverges) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const sim::Simulation s = V101FromLogWithSeed(3);
  Config window = s.config;
  window.smoother.window_frames = 20;
  Smoother smoother(window);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  ro.duration_s = 12.0;
  const RunResult r = RunEstimator(smoother, s.log, window, ro);
  ASSERT_GT(r.frames.size(), 200u);
  const Trajectory est = ToImuTrajectory(r.frames, window);
  double worst = 0;
  for (size_t i = 0; i < est.poses.size(); ++i) {
    const auto g = sim::InterpolateGroundTruth(s.log.ground_truth, r.frames[i].t_ns);
    ASSERT_TRUE(g.has_value());
    worst = std::max(worst, (est.poses[i].p - g->p_W_I).norm());
  }
  int64_t at_cap = -1, solves = 0;
  for (const auto& [name, count] : r.estimator_counters) {
    if (name == "solves_at_iteration_cap") at_cap = count;
    if (name == "solves") solves = count;
  }
  std::cout << "V1_01_easy from-log seed 3, window 20, 12 s: worst unaligned error " << worst << " m, " << at_cap
            << " of " << solves << " solves at the iteration cap\n";
  EXPECT_LT(worst, 0.25);
  EXPECT_GE(at_cap, 0);
  EXPECT_LE(at_cap, 3);
}

TEST(RealDataBatch, FromLogV101RunsStartToEndWithinTheErrorBound) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  SmootherOptions options;
  options.batch = true;
  Smoother batch(V101FromLog().config, options);
  const Ate a = RunStartToEnd(batch, nullptr);
  // Measured 0.033 m ATE and 0.063 m max (EKF 0.054 / 0.13, window 0.041 / 0.11) with the
  // window's map of 100 features: more loop closures pin the vision's scale harder against
  // the real accelerometer's, which reads about 2 % low here (0.029 / 0.056 at the EKF's
  // 30; with the log's accelerometer scaled by 1.02, 0.0069 m at 100 against 0.0101 m at
  // 30). At 30 features: 0.030 / 0.059 with the window on consecutive frames; at 10
  // tracked features 0.031 / 0.058, and 0.038 / 0.077 with the features of returning
  // tracks left apart (smoother.batch_join_tracks false).
  EXPECT_LT(a.rmse, 0.038);
  EXPECT_LT(a.max, 0.075);
}

}  // namespace
}  // namespace vif
