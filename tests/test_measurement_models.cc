#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "support/test_support.h"
#include "vif/core/feature_models.h"
#include "vif/core/imu_models.h"
#include "vif/core/zero_velocity.h"
#include "vif/testing/numerical_derivative.h"
#include "vif/testing/random_state.h"

namespace vif {
namespace {

CameraIntrinsics TestCamera() {
  CameraIntrinsics c;
  c.width = 320;
  c.height = 240;
  c.fx = c.fy = 156.7;
  c.cx = 159.5;
  c.cy = 119.5;
  c.distortion = Distortion::kRadTan;
  c.k = {-0.03, 0.002, 1e-4, -2e-4};
  return c;
}

CameraExtrinsics FrontCamera() {
  CameraExtrinsics e;
  e.R_B_C << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  e.p_B_C = {0.08, 0.01, -0.02};
  return e;
}

TEST(ImuModels, GyroAndAccelDragJacobians) {
  std::mt19937 rng(21);
  for (int i = 0; i < 10; ++i) {
    const State x = testing::RandomState(rng);
    Eigen::Matrix<double, 3, 18> Jg;
    const Eigen::Vector3d hg = GyroMeasurement<double>(x, &Jg);
    EXPECT_LT((hg - (x.w_B + x.b_g)).norm(), 1e-15);
    const auto fg = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return GyroMeasurement<double>(x.Plus(d.head<18>())) - hg;
    };
    EXPECT_JACOBIAN_NEAR(Jg, testing::NumericJacobian(fg, 18), 1e-8, "h_g");
    Eigen::Matrix<double, 2, 18> Ja;
    const Eigen::Vector2d ha = AccelDragMeasurement<double>(x, 0.3, &Ja);
    EXPECT_NEAR(ha.x(), -0.3 * x.v_B.x() + x.b_a.x(), 1e-15);
    const auto fa = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return AccelDragMeasurement<double>(x.Plus(d.head<18>()), 0.3) - ha;
    };
    EXPECT_JACOBIAN_NEAR(Ja, testing::NumericJacobian(fa, 18), 1e-8, "h_a");
  }
}

TEST(ImuModels, ReadingPredictionStacksGyroAndDragRowsWithTheirNoise) {
  std::mt19937 rng(22);
  const State x = testing::RandomState(rng);
  Eigen::Matrix<double, 18, 18> A = Eigen::Matrix<double, 18, 18>::Random();
  const Eigen::Matrix<double, 18, 18> P = 1e-3 * A * A.transpose() + 1e-4 * Eigen::Matrix<double, 18, 18>::Identity();
  const Eigen::Vector3d w(0.1, -0.2, 0.3);
  const Eigen::Vector2d a(0.4, -0.5);
  const ImuReadingPrediction p = PredictImuReading(x, P, w, a, 0.3, 0.002, 0.1);
  Eigen::Matrix<double, 3, 18> Hg;
  Eigen::Matrix<double, 2, 18> Ha;
  EXPECT_LT((p.nu.head<3>() - (w - GyroMeasurement<double>(x, &Hg))).norm(), 1e-15);
  EXPECT_LT((p.nu.tail<2>() - (a - AccelDragMeasurement<double>(x, 0.3, &Ha))).norm(), 1e-15);
  EXPECT_EQ(p.H.topRows<3>(), Hg);
  EXPECT_EQ(p.H.bottomRows<2>(), Ha);
  Eigen::Matrix<double, 5, 5> S = p.H * P * p.H.transpose();
  S.diagonal() += (Eigen::Matrix<double, 5, 1>() << 4e-6, 4e-6, 4e-6, 0.01, 0.01).finished();
  EXPECT_LT((p.S - S).norm(), 1e-12 * S.norm());
  EXPECT_LT((p.PHt - P * p.H.transpose()).norm(), 1e-12 * p.PHt.norm());
}

TEST(ZeroVelocityModel, MeasuresBodyVelocityWithAnExactJacobian) {
  std::mt19937 rng(23);
  for (int i = 0; i < 5; ++i) {
    const State x = testing::RandomState(rng);
    Eigen::Matrix<double, 3, 18> J;
    const Eigen::Vector3d h = ZeroVelocityMeasurement<double>(x, &J);
    EXPECT_EQ(h, x.v_B);
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return ZeroVelocityMeasurement<double>(x.Plus(d.head<18>())) - h;
    };
    EXPECT_JACOBIAN_NEAR(J, testing::NumericJacobian(f, 18), 1e-8, "h_z");
  }
}

// A world point in front of the (front-facing) camera of state x.
Eigen::Vector3d PointInFront(const State& x, const CameraExtrinsics& ext, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d h_C(u(rng), u(rng), 2.0 + u(rng));
  return x.p_W_B + x.q_W_B * (ext.R_B_C * h_C + ext.p_B_C);
}

TEST(FeatureModels, EuclideanProjectionJacobians) {
  std::mt19937 rng(22);
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int i = 0; i < 20; ++i) {
    const State x = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(x, ext, rng);
    Eigen::Matrix<double, 3, 18> dh_dx;
    Eigen::Matrix3d dh_dX;
    const Eigen::Vector3d h = EuclideanPointInCamera<double>(x, ext, X, &dh_dx, &dh_dX);
    Eigen::Vector2d uv;
    Eigen::Matrix<double, 2, 18> J_x;
    Eigen::Matrix<double, 2, 3> J_X;
    ASSERT_TRUE((ProjectWithJacobians<double, 3>(cam, h, &dh_dx, &dh_dX, &uv, &J_x, &J_X)));
    const auto fx = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      Project<double>(cam, EuclideanPointInCamera<double>(x.Plus(d.head<18>()), ext, X), &p);
      return p;
    };
    const auto fX = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      Project<double>(cam, EuclideanPointInCamera<double>(x, ext, (X + d.head<3>()).eval()), &p);
      return p;
    };
    EXPECT_JACOBIAN_NEAR(J_x, testing::NumericJacobian(fx, 18), 1e-6, "d_uv_d_x (Euclidean)");
    EXPECT_JACOBIAN_NEAR(J_X, testing::NumericJacobian(fX, 3), 1e-6, "d_uv_d_X");
  }
}

TEST(FeatureModels, InverseDepthProjectionJacobiansAndAgreementWithEuclidean) {
  std::mt19937 rng(23);
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int i = 0; i < 20; ++i) {
    const State x0 = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(x0, ext, rng);
    // Anchor at x0's camera, observe from a nearby state x.
    const Eigen::Vector3d c0 = CameraCentre(x0, ext);
    const Eigen::Vector3d ray = X - c0;
    Eigen::Matrix<double, 6, 1> y;
    y << c0, std::atan2(ray.x(), ray.z()), std::atan2(-ray.y(), std::hypot(ray.x(), ray.z())), 1.0 / ray.norm();
    EXPECT_LT((InverseDepthToEuclidean(y) - X).norm(), 1e-12);
    TangentVector<double> step = 0.05 * TangentVector<double>::Random();
    const State x = x0.Plus(step);

    Eigen::Matrix<double, 3, 18> dh_dx;
    Eigen::Matrix<double, 3, 6> dh_dy;
    const Eigen::Vector3d h = InverseDepthPointInCamera<double>(x, ext, y, &dh_dx, &dh_dy);
    Eigen::Vector2d uv, uv_e;
    Eigen::Matrix<double, 2, 18> J_x;
    Eigen::Matrix<double, 2, 6> J_y;
    ASSERT_TRUE((ProjectWithJacobians<double, 6>(cam, h, &dh_dx, &dh_dy, &uv, &J_x, &J_y)));
    ASSERT_TRUE(Project<double>(cam, EuclideanPointInCamera<double>(x, ext, X), &uv_e));
    EXPECT_LT((uv - uv_e).norm(), 1e-9) << "ID and Euclidean forms must give the same pixel";
    const auto fx = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      Project<double>(cam, InverseDepthPointInCamera<double>(x.Plus(d.head<18>()), ext, y), &p);
      return p;
    };
    const auto fy = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Eigen::Vector2d p;
      const Eigen::Matrix<double, 6, 1> yy = y + d.head<6>();
      Project<double>(cam, InverseDepthPointInCamera<double>(x, ext, yy), &p);
      return p;
    };
    EXPECT_JACOBIAN_NEAR(J_x, testing::NumericJacobian(fx, 18), 1e-6, "d_uv_d_x (ID)");
    EXPECT_JACOBIAN_NEAR(J_y, testing::NumericJacobian(fy, 6), 1e-6, "d_uv_d_y (ID)");
  }
}

// The pixel model both estimators predict with: for a point and for the same point in
// inverse depth, one pixel, and each Jacobian against central differences through the
// state's and the feature's own parameters; a point behind the camera is refused.
TEST(FeatureModels, FeaturePixelOfEitherKindWithItsJacobians) {
  std::mt19937 rng(25);
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int i = 0; i < 20; ++i) {
    const State x0 = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(x0, ext, rng);
    const Eigen::Matrix<double, 6, 1> y_id = EuclideanToInverseDepth(X, CameraCentre(x0, ext));
    Eigen::Matrix<double, 6, 1> y_X = Eigen::Matrix<double, 6, 1>::Zero();
    y_X.head<3>() = X;
    const State x = x0.Plus(0.05 * TangentVector<double>::Random());
    Eigen::Vector2d uv_id, uv_X;
    Eigen::Matrix<double, 2, 18> J_x_id, J_x_X;
    Eigen::Matrix<double, 2, 6> J_y_id, J_y_X;
    ASSERT_TRUE(PredictFeaturePixel(x, ext, cam, y_id, 6, &uv_id, &J_x_id, &J_y_id));
    ASSERT_TRUE(PredictFeaturePixel(x, ext, cam, y_X, 3, &uv_X, &J_x_X, &J_y_X));
    EXPECT_LT((uv_id - uv_X).norm(), 1e-9);
    EXPECT_TRUE(J_y_X.rightCols<3>().isZero(0.0));
    for (const int dim : {6, 3}) {
      const Eigen::Matrix<double, 6, 1>& y = dim == 6 ? y_id : y_X;
      const auto pixel = [&](const State& xs, const Eigen::Matrix<double, 6, 1>& ys) -> Eigen::VectorXd {
        Eigen::Vector2d p;
        Eigen::Matrix<double, 2, 18> a;
        Eigen::Matrix<double, 2, 6> b;
        EXPECT_TRUE(PredictFeaturePixel(xs, ext, cam, ys, dim, &p, &a, &b));
        return p;
      };
      const auto fx = [&](const Eigen::VectorXd& d) { return pixel(x.Plus(d.head<18>()), y); };
      const auto fy = [&](const Eigen::VectorXd& d) {
        Eigen::Matrix<double, 6, 1> ys = y;
        ys.head(dim) += d.head(dim);
        return pixel(x, ys);
      };
      const std::string which = dim == 6 ? " (inverse depth)" : " (point)";
      EXPECT_JACOBIAN_NEAR(dim == 6 ? J_x_id : J_x_X, testing::NumericJacobian(fx, 18), 1e-6, "d_uv_d_x" + which);
      EXPECT_JACOBIAN_NEAR(Eigen::MatrixXd((dim == 6 ? J_y_id : J_y_X).leftCols(dim)),
                           testing::NumericJacobian(fy, dim), 1e-6, "d_uv_d_y" + which);
    }
    // The point mirrored through the camera centre is behind it.
    Eigen::Matrix<double, 6, 1> behind = y_X;
    behind.head<3>() = 2.0 * CameraCentre(x, ext) - X;
    EXPECT_FALSE(PredictFeaturePixel(x, ext, cam, behind, 3, &uv_X, &J_x_X, &J_y_X));
  }
}

TEST(FeatureModels, InverseDepthAtInfinityStaysFinite) {
  std::mt19937 rng(24);
  const State x = testing::RandomState(rng);
  Eigen::Matrix<double, 6, 1> y;
  y << x.p_W_B, 0.1, 0.05, 0.0;
  const Eigen::Vector3d h = InverseDepthPointInCamera<double>(x, FrontCamera(), y);
  EXPECT_TRUE(h.allFinite());
  EXPECT_NEAR(h.norm(), 1.0, 1e-12);
}

TEST(FeatureModels, UndelayedInitialisationReprojectsAndHasCorrectJacobians) {
  std::mt19937 rng(25);
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int i = 0; i < 10; ++i) {
    const State x = testing::RandomState(rng);
    const Eigen::Vector2d uv(40 + 240 * (i / 10.0), 200 - 15 * i);
    const auto init = InitInverseDepth(x, ext, cam, uv, 0.5);
    ASSERT_TRUE(init.has_value());
    Eigen::Vector2d back;
    ASSERT_TRUE(Project<double>(cam, InverseDepthPointInCamera<double>(x, ext, init->y), &back));
    EXPECT_LT((back - uv).norm(), 1e-8);
    const auto fx = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return InitInverseDepth(x.Plus(d.head<18>()), ext, cam, uv, 0.5)->y - init->y;
    };
    const auto fuv = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return InitInverseDepth(x, ext, cam, (uv + d.head<2>()).eval(), 0.5)->y - init->y;
    };
    EXPECT_JACOBIAN_NEAR(init->d_y_d_x, testing::NumericJacobian(fx, 18), 1e-7, "d_y_d_x");
    EXPECT_JACOBIAN_NEAR(init->d_y_d_uv, testing::NumericJacobian(fuv, 2, 1e-4), 1e-7, "d_y_d_uv");
  }
}

TEST(FeatureModels, InverseDepthSigmaCoversMinDepthToInfinity) {
  for (const double mean : {1.0, 2.0, 5.0}) {
    const double rho0 = 1.0 / mean;
    const double s = InverseDepthSigma(rho0, 0.3);
    EXPECT_LE(rho0 - 2 * s, 1e-15);            // infinity (ρ = 0) inside 2σ
    EXPECT_GE(rho0 + 2 * s, 1 / 0.3 - 1e-12);  // min depth inside 2σ
  }
}

TEST(FeatureModels, ConversionJacobianAndLinearityIndex) {
  Eigen::Matrix<double, 6, 1> y;
  y << 0.1, -0.2, 1.0, 0.3, -0.1, 0.4;
  Eigen::Matrix<double, 3, 6> J;
  const Eigen::Vector3d X = InverseDepthToEuclidean(y, &J);
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    return InverseDepthToEuclidean((y + d.head<6>()).eval()) - X;
  };
  EXPECT_JACOBIAN_NEAR(J, testing::NumericJacobian(f, 6), 1e-7, "d_X_d_y");
  // Seen along its own ray from the anchor the index is large; with parallax and a small σ_ρ
  // it falls below the usual 0.1 threshold.
  const double L_anchor = LinearityIndex(y, 0.2, y.head<3>());
  const Eigen::Vector3d side = y.head<3>() + Eigen::Vector3d(1.5, 0.0, 0.0);
  const double L_side = LinearityIndex(y, 0.01, side);
  EXPECT_GT(L_anchor, 1.0);
  EXPECT_LT(L_side, 0.1);
}

// The change of variables the smoother converts a settled feature with: y from (X, x0) is
// InverseDepthToEuclidean's inverse at that anchor, its Jacobians match central differences,
// and [d_y_d_x0 d_y_d_X] inverts the map's own Jacobian (so it is a true change of variables).
TEST(FeatureModels, EuclideanToInverseDepthInvertsTheConversion) {
  Eigen::Matrix<double, 6, 1> y;
  y << 0.1, -0.2, 1.0, 0.3, -0.1, 0.4;
  Eigen::Matrix<double, 3, 6> d_X_d_y;
  const Eigen::Vector3d X = InverseDepthToEuclidean(y, &d_X_d_y);
  const Eigen::Vector3d x0 = y.head<3>();
  Eigen::Matrix<double, 6, 3> d_y_d_X, d_y_d_x0;
  const Eigen::Matrix<double, 6, 1> y_back = EuclideanToInverseDepth(X, x0, &d_y_d_X, &d_y_d_x0);
  EXPECT_LT((y_back - y).norm(), 1e-12);
  Eigen::Matrix<double, 6, 6> d_y_d_x0X;
  d_y_d_x0X << d_y_d_x0, d_y_d_X;
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {  // d = [δx0, δX]
    return EuclideanToInverseDepth((X + d.tail<3>()).eval(), (x0 + d.head<3>()).eval()) - y;
  };
  EXPECT_JACOBIAN_NEAR(d_y_d_x0X, testing::NumericJacobian(f, 6), 1e-7, "d_y_d_(x0, X)");
  Eigen::Matrix<double, 6, 6> d_x0X_d_y = Eigen::Matrix<double, 6, 6>::Zero();
  d_x0X_d_y.topLeftCorner<3, 3>().setIdentity();
  d_x0X_d_y.bottomRows<3>() = d_X_d_y;
  EXPECT_LT((d_y_d_x0X * d_x0X_d_y - Eigen::Matrix<double, 6, 6>::Identity()).norm(), 1e-12);
}

// An estimator's angles leave the principal branch: φ beyond π/2 (cos φ < 0) and θ past
// ±π give the same ray. On the state's own branch the conversion returns the state's angles
// and its Jacobians invert the map's; the principal branch's do not (the φ row's sign).
TEST(FeatureModels, EuclideanToInverseDepthKeepsTheStatesBranch) {
  Eigen::Matrix<double, 6, 1> y;
  y << 0.1, -0.2, 1.0, 7.0, 2.0, 0.4;
  Eigen::Matrix<double, 3, 6> d_X_d_y;
  const Eigen::Vector3d X = InverseDepthToEuclidean(y, &d_X_d_y);
  Eigen::Matrix<double, 6, 6> d_x0X_d_y = Eigen::Matrix<double, 6, 6>::Zero();
  d_x0X_d_y.topLeftCorner<3, 3>().setIdentity();
  d_x0X_d_y.bottomRows<3>() = d_X_d_y;
  const auto inverse_error = [&](const Eigen::Matrix<double, 6, 1>* branch_of) {
    Eigen::Matrix<double, 6, 3> d_y_d_X, d_y_d_x0;
    const Eigen::Matrix<double, 6, 1> y_back = EuclideanToInverseDepth(X, y.head<3>(), &d_y_d_X, &d_y_d_x0, branch_of);
    if (branch_of) {
      EXPECT_LT((y_back - y).norm(), 1e-12);
    }
    Eigen::Matrix<double, 6, 6> d_y_d_x0X;
    d_y_d_x0X << d_y_d_x0, d_y_d_X;
    return (d_y_d_x0X * d_x0X_d_y - Eigen::Matrix<double, 6, 6>::Identity()).norm();
  };
  EXPECT_LT(inverse_error(&y), 1e-12);
  EXPECT_GT(inverse_error(nullptr), 1.0);
}

}  // namespace
}  // namespace vif
