#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include "support/test_support.h"
#include "vif/core/camera.h"
#include "vif/testing/numerical_derivative.h"

namespace vif {
namespace {

CameraIntrinsics MakeCamera(Distortion d) {
  CameraIntrinsics c;
  c.width = 752;
  c.height = 480;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.distortion = d;
  if (d == Distortion::kRadTan) c.k = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  if (d == Distortion::kEquidistant) c.k = {-0.01, 0.05, -0.02, 0.003};
  return c;
}

class CameraModels : public ::testing::TestWithParam<Distortion> {};

TEST_P(CameraModels, ProjectJacobianMatchesCentralDifferences) {
  const CameraIntrinsics cam = MakeCamera(GetParam());
  for (const Eigen::Vector3d& h :
       {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-0.9, 0.5, 1.2), Eigen::Vector3d(0, 0, 3)}) {
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 3> J;
    ASSERT_TRUE(Project<double>(cam, h, &uv, &J));
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d out;
      EXPECT_TRUE(Project<double>(cam, (h + d.head<3>()).eval(), &out));
      return out;
    };
    EXPECT_JACOBIAN_NEAR(J, testing::NumericJacobian(f, 3), 1e-6, "d_uv_d_hC " + ToString(GetParam()));
  }
}

TEST_P(CameraModels, UndistortInvertsProjection) {
  const CameraIntrinsics cam = MakeCamera(GetParam());
  for (const Eigen::Vector3d& h : {Eigen::Vector3d(0.3, -0.2, 2.0), Eigen::Vector3d(-0.9, 0.5, 1.2)}) {
    Eigen::Vector2d uv, n;
    ASSERT_TRUE(Project<double>(cam, h, &uv));
    Eigen::Matrix2d J;
    ASSERT_TRUE(Undistort(cam, uv, &n, &J));
    EXPECT_LT((n - h.head<2>() / h.z()).norm(), 1e-9);
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d out;
      EXPECT_TRUE(Undistort(cam, (uv + d.head<2>()).eval(), &out));
      return out;
    };
    EXPECT_JACOBIAN_NEAR(J, testing::NumericJacobian(f, 2, 1e-4), 1e-6, "d_n_d_uv");
  }
}

INSTANTIATE_TEST_SUITE_P(AllDistortions, CameraModels,
                         ::testing::Values(Distortion::kNone, Distortion::kRadTan, Distortion::kEquidistant));

TEST(Camera, PointBehindCameraIsRejected) {
  const CameraIntrinsics cam = MakeCamera(Distortion::kNone);
  Eigen::Vector2d uv(-1, -1);
  EXPECT_FALSE(Project<double>(cam, Eigen::Vector3d(0, 0, -1), &uv));
  EXPECT_EQ(uv.x(), -1);
}

TEST(Camera, PerturbedJacobianIsCaught) {
  // The checker must fail on a wrong Jacobian: perturb one entry and expect a failure.
  const CameraIntrinsics cam = MakeCamera(Distortion::kRadTan);
  const Eigen::Vector3d h(0.3, -0.2, 2.0);
  Eigen::Vector2d uv;
  Eigen::Matrix<double, 2, 3> J;
  ASSERT_TRUE(Project<double>(cam, h, &uv, &J));
  J(0, 2) += 1e-3 * std::max(1.0, std::abs(J(0, 2)));
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    Eigen::Vector2d out;
    Project<double>(cam, (h + d.head<3>()).eval(), &out);
    return out;
  };
  EXPECT_NONFATAL_FAILURE(EXPECT_JACOBIAN_NEAR(J, testing::NumericJacobian(f, 3), 1e-6, "perturbed"),
                          "worst Jacobian entry");
}

}  // namespace
}  // namespace vif
