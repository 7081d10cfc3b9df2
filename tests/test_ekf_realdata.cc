// The EKF on a semi-real flight: EuRoC V1_01_easy's real IMU and ground truth with
// synthetic vision (`vif simulate --from-log`), run start to end from the first
// ground-truth pose; the error is checked against ground truth after a 4-DoF
// (position + yaw) alignment.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/eval/alignment.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

TEST(RealDataEkf, FromLogV101RunsStartToEndWithinTheErrorBound) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const fs::path log_dir = test::DataDir() / "euroc/V1_01_easy";
  const Config rig = LoadConfig(test::SourceDir() / "config/euroc.yaml", log_dir);
  sim::SimulationRequest request;
  request.from_log = log_dir;
  const sim::Simulation s = sim::Simulate(rig, request);
  const Config& c = s.config;

  Ekf ekf(c);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(ekf, s.log, c, ro);

  // Start to end: every image of the log after the initial pose is processed.
  const int64_t t_first = s.log.ground_truth.front().t_ns;
  const int64_t t_last = std::min(s.log.imu.back().t_ns, s.log.ground_truth.back().t_ns);
  size_t images_in_span = 0;
  for (const auto& im : s.log.images) images_in_span += im.t_ns > t_first && im.t_ns <= t_last ? 1 : 0;
  ASSERT_GT(r.frames.size(), 1000u);
  EXPECT_GE(r.frames.size(), images_in_span - 1);
  EXPECT_GT(r.log_seconds, 140.0);

  // IMU positions of the estimate and of the ground truth at the image stamps.
  const Trajectory est = ToImuTrajectory(r.frames, c);
  Eigen::Matrix3Xd p_E(3, est.poses.size()), p_G(3, est.poses.size());
  for (size_t i = 0; i < est.poses.size(); ++i) {
    ASSERT_TRUE(r.frames[i].x.ToAmbient().allFinite() && r.frames[i].P.allFinite()) << "frame " << i;
    const auto g = sim::InterpolateGroundTruth(s.log.ground_truth, r.frames[i].t_ns);
    ASSERT_TRUE(g.has_value());
    p_E.col(static_cast<Eigen::Index>(i)) = est.poses[i].p;
    p_G.col(static_cast<Eigen::Index>(i)) = g->p_W_I;
  }
  const eval::Similarity3 T = eval::AlignPositionYaw(p_E, p_G);
  double ss = 0, worst = 0;
  for (Eigen::Index i = 0; i < p_E.cols(); ++i) {
    const double e = (T.Apply(Eigen::Vector3d(p_E.col(i))) - p_G.col(i)).norm();
    ss += e * e;
    worst = std::max(worst, e);
  }
  const double ate = std::sqrt(ss / static_cast<double>(p_E.cols()));
  std::cout << "V1_01_easy from-log EKF: " << r.frames.size() << " images over " << r.log_seconds
            << " s, ATE (posyaw) " << ate << " m, max " << worst << " m\n";
  // Measured 0.051 m ATE and 0.17 m max; the bounds leave room without hiding a divergence
  // (a diverged run is metres off in this 3 x 3 m room).
  EXPECT_LT(ate, 0.10);
  EXPECT_LT(worst, 0.40);
}

}  // namespace
}  // namespace vif
