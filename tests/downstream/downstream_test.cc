// Uses the installed vif libraries the way another project's test suite would:
// only installed headers, only the exported vif::core and vif::factors targets.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <string>

#include "vif/core/camera.h"
#include "vif/core/config.h"
#include "vif/core/state.h"
#include "vif/ekf/ekf.h"
#include "vif/factors/state_manifold.h"
#include "vif/io/json.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"

namespace {

/// A state away from the identity in every block.
vif::State SomeState() {
  vif::State x;
  x.p_W_B = Eigen::Vector3d(1.0, -2.0, 0.5);
  x.v_B = Eigen::Vector3d(0.3, 0.1, -0.2);
  x.q_W_B = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  x.w_B = Eigen::Vector3d(0.05, -0.02, 0.4);
  x.b_g = Eigen::Vector3d(0.003, -0.002, 0.001);
  x.b_a = Eigen::Vector3d(0.05, -0.03, 0.02);
  return x;
}

vif::TangentVector<double> SomeStep() {
  vif::TangentVector<double> d;
  for (int i = 0; i < vif::Tangent::kDim; ++i) d[i] = 0.01 * (i + 1) * (i % 2 == 0 ? 1.0 : -1.0);
  return d;
}

vif::Config InstalledSimConfig() {
  const std::filesystem::path file = std::filesystem::path(VIF_INSTALLED_CONFIG_DIR) / "ardrone_sim.yaml";
  return vif::LoadConfig(file);
}

}  // namespace

TEST(Downstream, StatePlusMinusRoundTrip) {
  const vif::State x = SomeState();
  const vif::TangentVector<double> d = SomeStep();
  const vif::State y = x.Plus(d);
  EXPECT_NEAR((y.p_W_B - x.p_W_B - d.segment<3>(vif::Tangent::kP)).norm(), 0.0, 1e-15);
  EXPECT_LT((y.Minus(x) - d).norm(), 1e-12);
  EXPECT_LT(x.Minus(x).norm(), 1e-15);
}

TEST(Downstream, ProjectPoint) {
  vif::CameraIntrinsics cam = vif::CameraConfig::DefaultIntrinsics();
  Eigen::Vector2d uv;
  ASSERT_TRUE(vif::Project<double>(cam, Eigen::Vector3d(0, 0, 2), &uv));
  EXPECT_NEAR(uv.x(), cam.cx, 1e-12);  // on the optical axis: the principal point
  EXPECT_NEAR(uv.y(), cam.cy, 1e-12);
  EXPECT_FALSE(vif::Project<double>(cam, Eigen::Vector3d(0.1, 0, -1), &uv));  // behind

  cam.distortion = vif::Distortion::kNone;
  ASSERT_TRUE(vif::Project<double>(cam, Eigen::Vector3d(0.4, -0.2, 2.0), &uv));
  EXPECT_NEAR(uv.x(), cam.fx * 0.2 + cam.cx, 1e-12);
  EXPECT_NEAR(uv.y(), cam.fy * -0.1 + cam.cy, 1e-12);
}

TEST(Downstream, StateManifoldPlusMatchesState) {
  const vif::State x = SomeState();
  const vif::TangentVector<double> d = SomeStep();
  const vif::StateManifold manifold;
  ASSERT_EQ(manifold.AmbientSize(), vif::Ambient::kDim);
  ASSERT_EQ(manifold.TangentSize(), vif::Tangent::kDim);
  const vif::AmbientVector<double> a = x.ToAmbient();
  vif::AmbientVector<double> out;
  ASSERT_TRUE(manifold.Plus(a.data(), d.data(), out.data()));
  EXPECT_LT((out - x.Plus(d).ToAmbient()).norm(), 1e-14);
}

TEST(Downstream, LoadsInstalledConfig) {
  const vif::Config c = InstalledSimConfig();
  EXPECT_EQ(c.camera.intrinsics.width, 320);
  EXPECT_EQ(c.camera.intrinsics.height, 240);
  EXPECT_DOUBLE_EQ(c.imu.rate_hz, 200.0);
  EXPECT_EQ(c.model.kind, vif::ProcessModelKind::kDrag);
  EXPECT_TRUE(vif::ValidateConfig(c).empty());
}

TEST(Downstream, SimulateAndRunEkf) {
  vif::Config config = InstalledSimConfig();
  config.sim.duration_s = 3.0;
  const vif::sim::Simulation sim = vif::sim::Simulate(config);
  ASSERT_FALSE(sim.log.imu.empty());
  ASSERT_FALSE(sim.log.ground_truth.empty());

  vif::Ekf ekf(sim.config);
  vif::RunOptions options;
  options.init_from_ground_truth = true;
  const vif::RunResult result = vif::RunEstimator(ekf, sim.log, sim.config, options);
  EXPECT_EQ(result.estimator, "ekf");
  // 3 s at the effective camera rate (200 / round(200 / 7) Hz), less the first frame.
  ASSERT_GE(result.frames.size(), 18u);
  EXPECT_EQ(result.frames.size(), result.reports.size());
  int vision_updates = 0;
  for (const auto& r : result.reports) vision_updates += r.vision_update ? 1 : 0;
  EXPECT_GT(vision_updates, 0);
  for (const auto& e : result.frames) {
    ASSERT_TRUE(e.x.ToAmbient().allFinite()) << "at t_ns " << e.t_ns;
    ASSERT_TRUE(e.P.allFinite()) << "at t_ns " << e.t_ns;
  }
  // Started on the truth, 3 s in (1.5 s hover, then flying): still close to it (I = B here).
  const vif::StateEstimate& last = result.frames.back();
  const auto gt = vif::sim::InterpolateGroundTruth(sim.log.ground_truth, last.t_ns);
  ASSERT_TRUE(gt.has_value());
  EXPECT_LT((last.x.p_W_B - gt->p_W_I).norm(), 0.1);
  // The run summary is an nlohmann-json value (found through vif's package config).
  const vif::json::Value summary = vif::json::Parse(vif::json::Dump(vif::Summary(result, sim.log)));
  EXPECT_EQ(summary.at("estimator").get<std::string>(), "ekf");
  EXPECT_EQ(summary.at("counts").at("frames").get<size_t>(), result.frames.size());
}
