#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "model_test_util.h"
#include "support/test_support.h"
#include "vif/core/process_model.h"

namespace vif {
namespace {

class ProcessModel : public ::testing::TestWithParam<ProcessModelKind> {
 protected:
  ProcessModelParams Params() const {
    ProcessModelParams m;
    m.kind = GetParam();
    m.k1 = 0.35;
    return m;
  }
  static BodyImu<double> Input() {
    BodyImu<double> u;
    u.w_B = {0.3, -0.5, 0.9};
    u.a_B = {-0.4, 0.6, 10.3};
    return u;
  }
};

TEST_P(ProcessModel, StateJacobianMatchesCentralDifferencesThroughBoxPlus) {
  std::mt19937 rng(11);
  const ProcessModelParams m = Params();
  for (int i = 0; i < 20; ++i) {
    const State x = test::RandomState(rng);
    for (const double dt : {0.005, 0.05}) {
      ProcessJacobian F;
      const State y = PropagateState<double>(m, x, Input(), dt, &F);
      const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        return PropagateState<double>(m, x.Plus(d.head<18>()), Input(), dt).Minus(y);
      };
      test::ExpectJacobianNear(F, test::NumericJacobian(f, 18), 1e-7, "F");
    }
  }
}

TEST_P(ProcessModel, NoiseJacobianMatchesCentralDifferences) {
  std::mt19937 rng(12);
  const ProcessModelParams m = Params();
  for (int i = 0; i < 10; ++i) {
    const State x = test::RandomState(rng);
    ProcessJacobian G;
    const State y = PropagateState<double>(m, x, Input(), 0.005, nullptr, &G);
    const auto f = [&](const Eigen::VectorXd& n) -> Eigen::VectorXd {
      const Eigen::Matrix<double, 18, 1> nn = n.head<18>();
      return PropagateState<double>(m, x, Input(), 0.005, nullptr, nullptr, &nn).Minus(y);
    };
    test::ExpectJacobianNear(G, test::NumericJacobian(f, 18), 1e-7, "G");
  }
}

TEST_P(ProcessModel, NoiseCovarianceIsFullRankAndSymmetric) {
  std::mt19937 rng(13);
  const State x = test::RandomState(rng);
  ProcessJacobian G;
  PropagateState<double>(Params(), x, Input(), 0.005, nullptr, &G);
  const ProcessJacobian Q = ProcessNoiseCovariance(Params(), 0.005, G);
  EXPECT_EQ((Q - Q.transpose()).norm(), 0.0);
  const Eigen::LLT<ProcessJacobian> llt(Q);
  EXPECT_EQ(llt.info(), Eigen::Success);
}

TEST_P(ProcessModel, PerturbedJacobianIsCaught) {
  std::mt19937 rng(14);
  const ProcessModelParams m = Params();
  const State x = test::RandomState(rng);
  ProcessJacobian F;
  const State y = PropagateState<double>(m, x, Input(), 0.05, &F);
  F(Tangent::kV, Tangent::kTheta + 1) += 1e-4;
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    return PropagateState<double>(m, x.Plus(d.head<18>()), Input(), 0.05).Minus(y);
  };
  EXPECT_NONFATAL_FAILURE(test::ExpectJacobianNear(F, test::NumericJacobian(f, 18), 1e-7, "F"),
                          "worst Jacobian entry");
}

INSTANTIATE_TEST_SUITE_P(AllModels, ProcessModel,
                         ::testing::Values(ProcessModelKind::kDrag, ProcessModelKind::kStrapdown,
                                           ProcessModelKind::kConstVel),
                         [](const auto& p) {
                           return p.param == ProcessModelKind::kDrag        ? "drag"
                                  : p.param == ProcessModelKind::kStrapdown ? "strapdown"
                                                                            : "constvel";
                         });

TEST(ProcessModelDrag, HoverIsAFixedPoint) {
  // At hover with the thrust reading equal to g, the drag model keeps the state still.
  ProcessModelParams m;
  State x;
  x.p_W_B = {1, 2, 3};
  BodyImu<double> u;
  u.a_B = {0, 0, m.gravity};
  const State y = PropagateState<double>(m, x, u, 0.005);
  EXPECT_LT(y.Minus(x).norm(), 1e-15);
}

TEST(ProcessModelDrag, ExactOnConstantVelocityLevelFlightWithoutDrag) {
  // With k1 = 0 and level flight at constant velocity the discrete step is exact.
  ProcessModelParams m;
  m.k1 = 0;
  State x;
  x.v_B = {1.0, -0.5, 0.2};
  BodyImu<double> u;
  u.a_B = {0, 0, m.gravity};
  State y = x;
  for (int i = 0; i < 200; ++i) y = PropagateState<double>(m, y, u, 0.005);
  EXPECT_LT((y.p_W_B - Eigen::Vector3d(1.0, -0.5, 0.2)).norm(), 1e-12);
}

TEST(ProcessModelDrag, DragDecaysVelocityAtRateK1) {
  ProcessModelParams m;
  m.k1 = 0.4;
  State x;
  x.v_B = {1.0, 0, 0};
  BodyImu<double> u;
  u.a_B = {0, 0, m.gravity};
  State y = x;
  for (int i = 0; i < 200; ++i) y = PropagateState<double>(m, y, u, 0.005);
  // Euler on v̇ = -k1 v: (1 - k1 dt)^n, vs exp(-k1 t) within first-order error.
  EXPECT_NEAR(y.v_B.x(), std::pow(1 - 0.4 * 0.005, 200), 1e-12);
  EXPECT_NEAR(y.v_B.x(), std::exp(-0.4), 2e-3);
}

}  // namespace
}  // namespace vif
