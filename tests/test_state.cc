#include <gtest/gtest.h>

#include <random>

#include "support/test_support.h"
#include "vif/core/state.h"
#include "vif/testing/numerical_derivative.h"

namespace vif {
namespace {

// Any attitude and unit-scale speeds (the kit's RandomState stays near level).
State AnyState(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  State x;
  x.p_W_B = {n(rng), n(rng), n(rng)};
  x.v_B = {n(rng), n(rng), n(rng)};
  x.q_W_B = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
  x.w_B = {n(rng), n(rng), n(rng)};
  x.b_g = 0.01 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  x.b_a = 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  return x;
}

TEST(State, PlusMinusRoundTrip) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.3);
  for (int i = 0; i < 50; ++i) {
    const State x = AnyState(rng);
    TangentVector<double> d;
    for (int k = 0; k < 18; ++k) d[k] = n(rng);
    EXPECT_LT((x.Plus(d).Minus(x) - d).norm(), 1e-12);
    const State y = AnyState(rng);
    const State back = x.Plus(y.Minus(x));
    EXPECT_LT(back.Minus(y).norm(), 1e-10);
  }
}

TEST(State, RightPerturbation) {
  // ⊞ perturbs on the body side: q ⊗ Exp(δθ), not Exp(δθ) ⊗ q.
  State x;
  x.q_W_B = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  TangentVector<double> d = TangentVector<double>::Zero();
  d.segment<3>(Tangent::kTheta) = Eigen::Vector3d(0.1, 0, 0);
  const Eigen::Quaterniond expected = x.q_W_B * Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()));
  EXPECT_LT(x.Plus(d).q_W_B.angularDistance(expected), 1e-14);
}

TEST(State, AmbientRoundTripStoresWxyz) {
  std::mt19937 rng(2);
  const State x = AnyState(rng);
  const AmbientVector<double> a = x.ToAmbient();
  EXPECT_EQ(a[Ambient::kQ], x.q_W_B.w());
  EXPECT_EQ(a[Ambient::kQ + 1], x.q_W_B.x());
  EXPECT_LT(State::FromAmbient(a.data()).Minus(x).norm(), 1e-15);
}

TEST(State, PlusAndMinusJacobiansMatchCentralDifferences) {
  std::mt19937 rng(3);
  for (int i = 0; i < 10; ++i) {
    const State x = AnyState(rng);
    const auto plus = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd { return x.Plus(d.head<18>()).ToAmbient(); };
    EXPECT_JACOBIAN_NEAR(PlusJacobian(x), testing::NumericJacobian(plus, 18), 1e-8, "PlusJacobian");
    const AmbientVector<double> ax = x.ToAmbient();
    const auto minus = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      AmbientVector<double> ay = ax + d.head<19>();
      ay.segment<4>(Ambient::kQ).normalize();
      // Minus on the unnormalised ambient: project the quaternion as Ceres would see it.
      return State::FromAmbient(ay.data()).Minus(x);
    };
    // Perturbing along the quaternion's own direction changes nothing after
    // normalisation, so compare on the tangent directions Ceres uses: Minus*Plus = I.
    const Eigen::MatrixXd num = testing::NumericJacobian(minus, 19);
    EXPECT_JACOBIAN_NEAR(num * PlusJacobian(x), Eigen::MatrixXd::Identity(18, 18), 1e-7, "numeric Minus * Plus");
    EXPECT_JACOBIAN_NEAR(MinusJacobian(x) * PlusJacobian(x), Eigen::MatrixXd::Identity(18, 18), 1e-12,
                         "MinusJacobian * PlusJacobian");
  }
}

}  // namespace
}  // namespace vif

namespace vif {
namespace {

TEST(State, MinusWithJacobiansMatchesCentralDifferencesThroughBoxPlus) {
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 0.8);
  for (int i = 0; i < 20; ++i) {
    const State x = AnyState(rng);
    TangentVector<double> step;
    for (int k = 0; k < 18; ++k) step[k] = n(rng);  // rotation steps up to ~2.5 rad
    const State y = x.Plus(step);
    TangentMatrix d_d_dy, d_d_dx;
    const TangentVector<double> d = MinusWithJacobians(y, x, &d_d_dy, &d_d_dx);
    EXPECT_LT((d - y.Minus(x)).norm(), 1e-15);
    const auto fy = [&](const Eigen::VectorXd& dy) -> Eigen::VectorXd { return y.Plus(dy.head<18>()).Minus(x); };
    const auto fx = [&](const Eigen::VectorXd& dx) -> Eigen::VectorXd { return y.Minus(x.Plus(dx.head<18>())); };
    EXPECT_JACOBIAN_NEAR(d_d_dy, testing::NumericJacobian(fy, 18), 1e-8, "d(y-x)/d dy");
    EXPECT_JACOBIAN_NEAR(d_d_dx, testing::NumericJacobian(fx, 18), 1e-8, "d(y-x)/d dx");
    // Off the identity, the rotation blocks are not ±I: the test can tell them apart.
    EXPECT_GT((d_d_dy.block<3, 3>(Tangent::kTheta, Tangent::kTheta) - Eigen::Matrix3d::Identity()).norm(), 1e-3);
  }
}

}  // namespace
}  // namespace vif
