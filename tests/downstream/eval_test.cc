// A consumer of one layer: trajectory evaluation alone, linked with vif::eval (which
// brings vif::base) and not the estimators.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "vif/eval/evaluate.h"
#include "vif/io/log_types.h"

namespace {

TEST(DownstreamEval, PositionYawAlignmentRemovesAYawAndAShift) {
  vif::Trajectory gt, est;
  const Eigen::AngleAxisd yaw(0.4, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d shift(1.0, -2.0, 0.5);
  for (int i = 0; i < 50; ++i) {
    const double t = 0.1 * i;
    vif::TrajectoryPose p;
    p.t_s = t;
    p.p = Eigen::Vector3d(std::cos(t), std::sin(2 * t), 0.2 * t);
    gt.poses.push_back(p);
    p.p = yaw * p.p + shift;
    p.q = Eigen::Quaterniond(yaw);
    est.poses.push_back(p);
  }
  const vif::eval::EvaluationResult r = vif::eval::Evaluate(gt, est, vif::eval::EvaluationOptions{});
  EXPECT_EQ(r.ate_m.count, 50u);
  EXPECT_LT(r.ate_m.rmse, 1e-9);
  ASSERT_TRUE(r.sim3_scale.has_value());
  EXPECT_NEAR(*r.sim3_scale, 1.0, 1e-9);
}

}  // namespace
