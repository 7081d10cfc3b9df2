#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/core/process_model.h"
#include "vif/testing/numerical_derivative.h"
#include "vif/testing/random_state.h"

namespace vif {
namespace {

// A ProcessModelParams made in code is the shipped model: the one config/ardrone_sim.yaml
// (Config{}) describes, not a second set of defaults.
TEST(ProcessModelParams, DefaultsAreTheShippedModel) {
  const ProcessModelParams d;
  const ProcessModelParams shipped =
      ProcessModelParams::FromConfig(LoadConfig(test::SourceDir() / "config" / "ardrone_sim.yaml"));
  EXPECT_EQ(d.kind, shipped.kind);
  EXPECT_EQ(d.k1, shipped.k1);
  EXPECT_EQ(d.gravity, shipped.gravity);
  EXPECT_EQ(d.drag_accel_density, shipped.drag_accel_density);
  EXPECT_EQ(d.accel_noise_density, shipped.accel_noise_density);
  EXPECT_EQ(d.angular_accel_density, shipped.angular_accel_density);
  EXPECT_EQ(d.gyro_noise_density, shipped.gyro_noise_density);
  EXPECT_EQ(d.gyro_random_walk, shipped.gyro_random_walk);
  EXPECT_EQ(d.accel_random_walk, shipped.accel_random_walk);
  EXPECT_EQ(d.position_integration_density, shipped.position_integration_density);
  EXPECT_EQ(d.attitude_integration_density, shipped.attitude_integration_density);
  EXPECT_EQ(d.constvel_accel_density, shipped.constvel_accel_density);
  EXPECT_EQ(d.drag_accel_density, ModelConfig{}.drag_accel_density);
}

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
    const State x = testing::RandomState(rng);
    for (const double dt : {0.005, 0.05}) {
      ProcessJacobian F;
      const State y = PropagateState<double>(m, x, Input(), dt, &F);
      const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
        return PropagateState<double>(m, x.Plus(d.head<18>()), Input(), dt).Minus(y);
      };
      EXPECT_JACOBIAN_NEAR(F, testing::NumericJacobian(f, 18), 1e-7, "F");
    }
  }
}

TEST_P(ProcessModel, NoiseJacobianMatchesCentralDifferences) {
  std::mt19937 rng(12);
  const ProcessModelParams m = Params();
  for (int i = 0; i < 10; ++i) {
    const State x = testing::RandomState(rng);
    ProcessJacobian G;
    const State y = PropagateState<double>(m, x, Input(), 0.005, nullptr, &G);
    const auto f = [&](const Eigen::VectorXd& n) -> Eigen::VectorXd {
      const Eigen::Matrix<double, 18, 1> nn = n.head<18>();
      return PropagateState<double>(m, x, Input(), 0.005, nullptr, nullptr, &nn).Minus(y);
    };
    EXPECT_JACOBIAN_NEAR(G, testing::NumericJacobian(f, 18), 1e-7, "G");
  }
}

TEST_P(ProcessModel, NoiseCovarianceIsFullRankAndSymmetric) {
  std::mt19937 rng(13);
  const State x = testing::RandomState(rng);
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
  const State x = testing::RandomState(rng);
  ProcessJacobian F;
  const State y = PropagateState<double>(m, x, Input(), 0.05, &F);
  F(Tangent::kV, Tangent::kTheta + 1) += 1e-4;
  const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
    return PropagateState<double>(m, x.Plus(d.head<18>()), Input(), 0.05).Minus(y);
  };
  EXPECT_NONFATAL_FAILURE(EXPECT_JACOBIAN_NEAR(F, testing::NumericJacobian(f, 18), 1e-7, "F"), "worst Jacobian entry");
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

/// Fine RK4 integration of the continuous strapdown model with constant body inputs:
/// ṗ = R v, v̇ = a + Rᵀg - ω × v, Ṙ = R[ω]×.
State IntegrateStrapdown(const ProcessModelParams& m, State x, const BodyImu<double>& u, double dt, int steps) {
  const Eigen::Vector3d g_W(0, 0, -m.gravity);
  const Eigen::Vector3d a = u.a_B - x.b_a;
  const Eigen::Vector3d w = u.w_B - x.b_g;
  const double h = dt / steps;
  const auto v_dot = [&](const Eigen::Matrix3d& R, const Eigen::Vector3d& v) -> Eigen::Vector3d {
    return a + R.transpose() * g_W - w.cross(v);
  };
  for (int i = 0; i < steps; ++i) {
    // The attitude is exact (constant ω); RK4 on (p, v) along it.
    const Eigen::Matrix3d R0 = x.q_W_B.toRotationMatrix();
    const Eigen::Matrix3d Rh = R0 * ExpMat<double>(Eigen::Vector3d(0.5 * h * w));
    const Eigen::Matrix3d R1 = R0 * ExpMat<double>(Eigen::Vector3d(h * w));
    const Eigen::Vector3d v0 = x.v_B;
    const Eigen::Vector3d k1v = v_dot(R0, v0), k1p = R0 * v0;
    const Eigen::Vector3d v1 = v0 + 0.5 * h * k1v;
    const Eigen::Vector3d k2v = v_dot(Rh, v1), k2p = Rh * v1;
    const Eigen::Vector3d v2 = v0 + 0.5 * h * k2v;
    const Eigen::Vector3d k3v = v_dot(Rh, v2), k3p = Rh * v2;
    const Eigen::Vector3d v3 = v0 + h * k3v;
    const Eigen::Vector3d k4v = v_dot(R1, v3), k4p = R1 * v3;
    x.v_B += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    x.p_W_B += h / 6 * (k1p + 2 * k2p + 2 * k3p + k4p);
    x.q_W_B = (x.q_W_B * ExpQuat<double>(Eigen::Vector3d(h * w))).normalized();
  }
  return x;
}

TEST(ProcessModelStrapdown, StepIsExactForConstantBodyRateAndThrustToThirdOrder) {
  // 3.6 rad/s and 1.4 g over one 20 ms step: the exact-rotation step stays within the
  // O(φ³) series error; the Euler velocity step is off by ½Δt²|ω||g| ≈ 7e-3 m/s.
  ProcessModelParams m;
  m.kind = ProcessModelKind::kStrapdown;
  std::mt19937 rng(21);
  State x = testing::RandomState(rng);
  x.v_B = {2.0, -1.5, 0.8};
  BodyImu<double> u;
  u.w_B = x.b_g + Eigen::Vector3d(2.0, -2.5, 1.5);
  u.a_B = x.b_a + Eigen::Vector3d(1.0, -0.5, 13.5);
  const double dt = 0.02;
  const State y = PropagateState<double>(m, x, u, dt);
  const State y_true = IntegrateStrapdown(m, x, u, dt, 200);
  EXPECT_LT((y.v_B - y_true.v_B).norm(), 1e-5);
  EXPECT_LT((y.p_W_B - y_true.p_W_B).norm(), 1e-6);
  EXPECT_LT(LogQuat<double>(y_true.q_W_B.conjugate() * y.q_W_B).norm(), 1e-12);
  const Eigen::Vector3d a = u.a_B - x.b_a, w = u.w_B - x.b_g;
  const Eigen::Vector3d v_euler =
      x.v_B + dt * (a + x.q_W_B.conjugate() * Eigen::Vector3d(0, 0, -m.gravity) - w.cross(x.v_B));
  EXPECT_GT((v_euler - y_true.v_B).norm(), 1e-3);
}

TEST(ProcessModelConstVel, RotationKeepsTheBodyVelocityNormExactly) {
  // v' = Exp(-ω Δt) v: the world velocity is unchanged, whatever the rate.
  ProcessModelParams m;
  m.kind = ProcessModelKind::kConstVel;
  State x;
  x.v_B = {1.0, -2.0, 0.5};
  x.w_B = {4.0, -3.0, 2.0};
  const State y = PropagateState<double>(m, x, BodyImu<double>(), 0.05);
  EXPECT_LT((y.q_W_B * y.v_B - x.q_W_B * x.v_B).norm(), 1e-14);
}

TEST(ProcessModelDrag, RandomWalkIncrementTurnsTheBodyByHalfAStep) {
  // n_ω ramps over the interval: ω' = ω + n_ω and the body turns by (ω + ½n_ω)Δt.
  ProcessModelParams m;
  State x;
  x.w_B = {0.5, -0.2, 0.1};
  Eigen::Matrix<double, 18, 1> n = Eigen::Matrix<double, 18, 1>::Zero();
  n.segment<3>(ProcessNoiseIndex::kW) << 0.4, 0.2, -0.6;
  const double dt = 0.01;
  const State y = PropagateState<double>(m, x, BodyImu<double>(), dt, nullptr, nullptr, &n);
  EXPECT_LT((y.w_B - Eigen::Vector3d(0.9, 0.0, -0.5)).norm(), 1e-15);
  const Eigen::Vector3d turn = LogQuat<double>(x.q_W_B.conjugate() * y.q_W_B);
  EXPECT_LT((turn - Eigen::Vector3d(0.7, -0.1, -0.2) * dt).norm(), 1e-15);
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
  // The drag at the midpoint velocity: v' = (1 - k1 dt + (k1 dt)²/2) v per step, exp(-k1 t)
  // to second order (2.7e-7 relative here; the start-velocity Euler step was 4e-4 off).
  const double k = 0.4 * 0.005;
  EXPECT_NEAR(y.v_B.x(), std::pow(1 - k + 0.5 * k * k, 200), 1e-12);
  EXPECT_NEAR(y.v_B.x(), std::exp(-0.4), 1e-6);
}

}  // namespace
}  // namespace vif
