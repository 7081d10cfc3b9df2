// The offline drag calibration: recovers the simulator's k1 and thrust axis, refuses
// logs that cannot give them, and gives plausible numbers on EuRoC V1_01_easy.
#include <gtest/gtest.h>

#include <cmath>

#include "support/test_support.h"
#include "vif/calib/drag_calibration.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"
#include "vif/io/json.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

/// A simulated flight whose IMU is tilted by `tilt_deg` about (1, 2, 0) from the thrust frame.
sim::Simulation TiltedFlight(double k1, double tilt_deg, double duration_s) {
  Config c;
  c.sim.duration_s = duration_s;
  c.sim.k1 = k1;
  c.imu.q_B_I = Eigen::Quaterniond(Eigen::AngleAxisd(tilt_deg * kDeg, Eigen::Vector3d(1, 2, 0).normalized()));
  return sim::Simulate(c);
}

TEST(DragCalibration, RecoversTheSimulatorsK1AndThrustAxis) {
  const sim::Simulation s = TiltedFlight(0.3, 12.0, 30.0);
  const calib::DragFit fit = calib::FitDrag(s.log);
  // z_B in I is the third row of the true R_B_I.
  const Eigen::Vector3d z_true = s.config.imu.q_B_I.toRotationMatrix().row(2).transpose();
  EXPECT_NEAR(fit.k1, 0.3, 0.006);
  EXPECT_LT(AngleDeg(fit.thrust_axis_imu, z_true), 0.2) << fit.thrust_axis_imu.transpose();
  EXPECT_GT(AngleDeg(Eigen::Vector3d::UnitZ(), z_true), 11.9);  // the tilt was really there
  EXPECT_NEAR(fit.thrust_axis_imu.norm(), 1.0, 1e-12);
  EXPECT_GT(fit.r2_xy.minCoeff(), 0.95);
  EXPECT_GT(fit.samples, 5000u);
  // The true bias in B, x/y, is what the fit's bias must be (the heading is the truth's only
  // up to a rotation about z_B, so compare norms).
  const Eigen::Vector3d b_B = s.config.imu.q_B_I * s.config.sim.initial_accel_bias;
  EXPECT_NEAR(fit.bias_xy.norm(), b_B.head<2>().norm(), 0.02);
  // Raw residual σ: the simulated white accel noise σ_a/√dt = 2e-3 · √200 = 0.028 m/s².
  EXPECT_GT(fit.residual_std_xy.minCoeff(), 0.02);
  EXPECT_LT(fit.residual_std_xy.maxCoeff(), 0.06);
}

TEST(DragCalibration, FollowsADifferentK1) {
  const calib::DragFit fit = calib::FitDrag(TiltedFlight(0.15, 0.0, 20.0).log);
  EXPECT_NEAR(fit.k1, 0.15, 0.005);
  EXPECT_LT(AngleDeg(fit.thrust_axis_imu, Eigen::Vector3d::UnitZ()), 0.2);
}

TEST(DragCalibration, HeadingFollowsTheReference) {
  const sim::Simulation s = TiltedFlight(0.3, 12.0, 20.0);
  calib::DragFitOptions o;
  o.q_B_I_reference = s.config.imu.q_B_I;  // the truth: the fit must come back to it
  const calib::DragFit fit = calib::FitDrag(s.log, o);
  EXPECT_LT(fit.q_B_I.angularDistance(s.config.imu.q_B_I) / kDeg, 0.2);
  const Eigen::Vector3d b_B = s.config.imu.q_B_I * s.config.sim.initial_accel_bias;
  EXPECT_NEAR(fit.bias_xy.x(), b_B.x(), 0.02);
  EXPECT_NEAR(fit.bias_xy.y(), b_B.y(), 0.02);
}

TEST(DragCalibration, ApplyKeepsTheCameraOnTheImu) {
  const sim::Simulation s = TiltedFlight(0.3, 12.0, 10.0);
  const calib::DragFit fit = calib::FitDrag(s.log);
  Config base;
  const Config c = calib::ApplyDragFit(base, fit);
  EXPECT_EQ(c.model.k1, fit.k1);
  EXPECT_NEAR(c.model.accel_xy_sigma, std::sqrt(0.5 * fit.residual_std_xy.squaredNorm()), 1e-15);
  // R_I_C = R_I_B R_B_C must not change, nor p_I_C.
  const Eigen::Matrix3d R_I_C_old =
      base.imu.q_B_I.conjugate().toRotationMatrix() * base.camera.q_B_C.toRotationMatrix();
  const Eigen::Matrix3d R_I_C_new = c.imu.q_B_I.conjugate().toRotationMatrix() * c.camera.q_B_C.toRotationMatrix();
  EXPECT_LT((R_I_C_old - R_I_C_new).norm(), 1e-12);
  EXPECT_LT((base.imu.q_B_I.conjugate() * base.camera.p_B_C - c.imu.q_B_I.conjugate() * c.camera.p_B_C).norm(), 1e-12);
  const json::Value j = calib::ToJson(fit);
  const char* keys[] = {"k1", "bias_xy", "r2_xy", "residual_std_xy", "thrust_axis_imu", "samples"};
  for (size_t k = 0; k < std::size(keys); ++k) EXPECT_EQ(std::next(j.begin(), k).key(), keys[k]);
  EXPECT_EQ(j.at("bias_xy").size(), 2u);
  EXPECT_EQ(j.at("thrust_axis_imu").size(), 3u);
  EXPECT_EQ(j.at("samples").get<int64_t>(), static_cast<int64_t>(fit.samples));
}

TEST(DragCalibration, RefusesALogWithoutGroundTruth) {
  FlightLog log = TiltedFlight(0.3, 0.0, 5.0).log;
  log.ground_truth.clear();
  log.root = "/some/log";
  try {
    calib::FitDrag(log);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/some/log: no ground truth"), std::string::npos) << e.what();
  }
}

TEST(DragCalibration, RefusesAHoverWithoutHorizontalMotion) {
  const FlightLog log = TiltedFlight(0.3, 0.0, 1.4).log;  // the flight hovers for 1.5 s first
  try {
    calib::FitDrag(log);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("k1 is not observable"), std::string::npos) << e.what();
  }
}

TEST(DragCalibration, RefusesTooShortAWindow) {
  calib::DragFitOptions o;
  o.t_start_s = 3.0;
  o.t_end_s = 3.3;
  try {
    calib::FitDrag(TiltedFlight(0.3, 0.0, 5.0).log, o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("at least 100"), std::string::npos) << e.what();
  }
}

TEST(RealDataDragCalibration, EurocV101GivesAPlausibleK1AndTheTiltedThrustAxis) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const FlightLog log = ReadFlightLog(test::DataDir() / "euroc/V1_01_easy");
  const calib::DragFit fit = calib::FitDrag(log);
  EXPECT_GT(fit.k1, 0.1);
  EXPECT_LT(fit.k1, 0.25);
  const double from_x = AngleDeg(fit.thrust_axis_imu, Eigen::Vector3d::UnitX());
  EXPECT_GT(from_x, 15.0);
  EXPECT_LT(from_x, 25.0);
  EXPECT_GT(fit.samples, 25000u);
}

}  // namespace
}  // namespace vif
