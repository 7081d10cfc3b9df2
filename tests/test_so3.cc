#include <gtest/gtest.h>

#include "support/test_support.h"
#include "vif/core/so3.h"
#include "vif/testing/numerical_derivative.h"

namespace vif {
namespace {

TEST(So3, ExpLogRoundTrip) {
  for (const Eigen::Vector3d& phi : {Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(1e-8, 0, 2e-8),
                                     Eigen::Vector3d(3.0, 0.1, -0.2), Eigen::Vector3d::Zero().eval()}) {
    const Eigen::Vector3d back = LogQuat<double>(ExpQuat<double>(phi));
    EXPECT_LT((back - phi).norm(), 1e-12) << phi.transpose();
  }
}

TEST(So3, ExpMatchesAngleAxis) {
  const Eigen::Vector3d phi(0.3, -1.1, 0.7);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
  EXPECT_LT((ExpMat<double>(phi) - R).norm(), 1e-14);
}

TEST(So3, RightJacobianMatchesCentralDifferences) {
  for (const Eigen::Vector3d& phi : {Eigen::Vector3d(0.4, -0.3, 0.9), Eigen::Vector3d(1e-9, 0, 0)}) {
    // Log(Exp(phi)^-1 Exp(phi + d)) ≈ Jr(phi) d.
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return LogQuat<double>(ExpQuat<double>(phi).conjugate() * ExpQuat<double>((phi + d.head<3>()).eval()));
    };
    EXPECT_JACOBIAN_NEAR(RightJacobian<double>(phi), testing::NumericJacobian(f, 3), 1e-7, "Jr");
    EXPECT_LT((RightJacobianInverse<double>(phi) * RightJacobian<double>(phi) - Eigen::Matrix3d::Identity()).norm(),
              1e-10);
  }
}

TEST(So3, HatIsCrossProduct) {
  const Eigen::Vector3d a(1, 2, 3), b(-0.5, 0.2, 4);
  EXPECT_LT((Hat<double>(a) * b - a.cross(b)).norm(), 1e-15);
}

}  // namespace
}  // namespace vif
