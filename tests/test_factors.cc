// The smoother's Ceres factors, checked with the vif::testing kit: residuals at
// consistent inputs, tangent Jacobians against central differences through ⊞,
// ceres::GradientChecker with the real StateManifold, analytic against autodiff
// Jacobians, a perturbed Jacobian that the kit's check must catch, the
// marginalisation prior's rank reporting, and a small solve.

#include <ceres/autodiff_cost_function.h>
#include <ceres/covariance.h>
#include <ceres/crs_matrix.h>
#include <ceres/gradient_checker.h>
#include <ceres/problem.h>
#include <ceres/solver.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "support/test_support.h"
#include "vif/core/chi2.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/core/feature_models.h"
#include "vif/core/imu_models.h"
#include "vif/core/process_model.h"
#include "vif/factors/accel_drag_factor.h"
#include "vif/factors/gyro_factor.h"
#include "vif/factors/inertial_interval_factor.h"
#include "vif/factors/marginalization_prior_factor.h"
#include "vif/factors/process_factor.h"
#include "vif/factors/reprojection_euclidean_factor.h"
#include "vif/factors/reprojection_inverse_depth_factor.h"
#include "vif/factors/robust_loss.h"
#include "vif/factors/state_manifold.h"
#include "vif/factors/state_prior_factor.h"
#include "vif/factors/zero_velocity_factor.h"
#include "vif/smoother/marginal_covariance.h"
#include "vif/testing/factor_testing.h"
#include "vif/testing/numerical_derivative.h"
#include "vif/testing/random_state.h"

namespace vif {
namespace {

// ---------------------------------------------------------------------------------------
// Fixtures: camera, inputs, parameter blocks.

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

ProcessModelParams Params(ProcessModelKind kind) {
  ProcessModelParams m;
  m.kind = kind;
  m.k1 = 0.35;
  return m;
}

// The same model with every noise density scaled by s (Q scales by s²).
ProcessModelParams ScaledNoise(ProcessModelParams m, double s) {
  for (double* d : {&m.drag_accel_density, &m.accel_noise_density, &m.angular_accel_density, &m.gyro_noise_density,
                    &m.gyro_random_walk, &m.accel_random_walk, &m.position_integration_density,
                    &m.attitude_integration_density, &m.constvel_accel_density}) {
    *d *= s;
  }
  return m;
}

std::vector<ImuStep> Steps(int n, double dt) {
  std::vector<ImuStep> steps;
  for (int k = 0; k < n; ++k) {
    ImuStep s;
    s.u.w_B = {0.3 + 0.02 * k, -0.5, 0.9 - 0.01 * k};
    s.u.a_B = {-0.4, 0.6 + 0.03 * k, 10.3};
    s.dt = dt;
    steps.push_back(s);
  }
  return steps;
}

// A world point in front of the camera of state x.
Eigen::Vector3d PointInFront(const State& x, const CameraExtrinsics& ext, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d h_C(u(rng), u(rng), 2.0 + u(rng));
  return x.p_W_B + x.q_W_B * (ext.R_B_C * h_C + ext.p_B_C);
}

// Inverse-depth parameters of X anchored at the camera centre of `anchor`.
Eigen::Matrix<double, 6, 1> InverseDepthOf(const Eigen::Vector3d& X, const State& anchor, const CameraExtrinsics& ext) {
  const Eigen::Vector3d c0 = CameraCentre(anchor, ext);
  const Eigen::Vector3d ray = X - c0;
  Eigen::Matrix<double, 6, 1> y;
  y << c0, std::atan2(ray.x(), ray.z()), std::atan2(-ray.y(), std::hypot(ray.x(), ray.z())), 1.0 / ray.norm();
  return y;
}

using Blocks = testing::FactorBlocks;

// ---------------------------------------------------------------------------------------
// MinusWithJacobians is in state.h (tested in test_state.cc); the factors start here.

class ProcessFactorTest : public ::testing::TestWithParam<ProcessModelKind> {};

TEST_P(ProcessFactorTest, ZeroResidualWhenTheNextStateIsThePrediction) {
  std::mt19937 rng(31);
  for (const int n : {1, 10}) {
    const State x_i = testing::RandomState(rng);
    const ProcessFactor f(Params(GetParam()), Steps(n, 0.005), x_i);
    StateManifold manifold;
    Blocks b;
    b.AddState(x_i, &manifold);
    b.AddState(f.Predict(x_i), &manifold);
    EXPECT_LT(testing::EvaluateResidual(f, b).norm(), 1e-6) << n << " steps";
    // ...and clearly non-zero off it: 3σ along p_x gives |r| ≥ 3 (dᵀQ⁻¹d ≥ d_0²/Q_00).
    TangentVector<double> d = TangentVector<double>::Zero();
    d[Tangent::kP] = 3.0 * std::sqrt(f.covariance()(0, 0));
    b.values[1] = f.Predict(x_i).Plus(d).ToAmbient();
    EXPECT_GT(testing::EvaluateResidual(f, b).norm(), 3.0 - 1e-6);
  }
}

// x_j drawn from the noisy model: r = L⁻¹(x_j ⊟ f(x_i)) must be N(0, I) for one step and,
// with the accumulated Q ← F Q Fᵀ + Q_s, for ten steps; a Q summed without F must fail it.
// Q is first order in the noise. At the nominal densities, over ten steps of the drag
// model, a second-order effect of the velocity (accel) noise inflates one whitened
// direction by ~60% (it vanishes with n_a = 0, and at 0.3x the nominal noise), so the
// noise is scaled by 0.1 (Q by 1e-2): first order is then exact to within the sampling error.
TEST_P(ProcessFactorTest, WhitenedResidualIsStandardNormalUnderTheModelNoise) {
  std::mt19937 rng(32);
  std::normal_distribution<double> gauss(0, 1);
  const ProcessModelParams m = ScaledNoise(Params(GetParam()), 0.1);
  const State x_i = testing::RandomState(rng);
  for (const int n : {1, 10}) {
    const std::vector<ImuStep> steps = Steps(n, 0.005);
    const ProcessFactor f(m, steps, x_i);
    // The naive alternative: Σ Q_s without propagating through F.
    TangentMatrix Q_naive = TangentMatrix::Zero();
    State xs = x_i;
    for (const ImuStep& s : steps) {
      ProcessJacobian G;
      xs = PropagateState<double>(m, xs, s.u, s.dt, nullptr, &G);
      Q_naive += ProcessNoiseCovariance(m, s.dt, G);
    }
    const TangentMatrix S_naive = Eigen::LLT<TangentMatrix>(Q_naive).matrixL().solve(TangentMatrix::Identity());
    const State pred = f.Predict(x_i);
    const int kSamples = 3000;
    TangentMatrix C = TangentMatrix::Zero();
    double mean_sq_naive = 0;
    for (int k = 0; k < kSamples; ++k) {
      State x = x_i;
      for (const ImuStep& s : steps) {
        const Eigen::Matrix<double, 18, 1> sd = ProcessNoiseVariances(m, s.dt).cwiseSqrt();
        Eigen::Matrix<double, 18, 1> noise;
        for (int j = 0; j < 18; ++j) noise[j] = sd[j] * gauss(rng);
        x = PropagateState<double>(m, x, s.u, s.dt, nullptr, nullptr, &noise);
      }
      const TangentVector<double> r = f.sqrt_information() * x.Minus(pred);
      C += r * r.transpose() / kSamples;
      mean_sq_naive += (S_naive * x.Minus(pred)).squaredNorm() / kSamples;
    }
    // Sample covariance of 3000 N(0, I) draws: entries within ~0.02 (1σ) of I.
    EXPECT_LT((C - TangentMatrix::Identity()).cwiseAbs().maxCoeff(), 0.12) << n << " steps\n" << C;
    EXPECT_NEAR(C.trace(), 18.0, 0.6) << n << " steps";
    if (n > 1) {
      EXPECT_GT(std::abs(mean_sq_naive - 18.0), 3.0) << "the naive Q should be wrong";
    }
  }
}

TEST_P(ProcessFactorTest, JacobiansMatchCentralDifferencesAndGradientChecker) {
  std::mt19937 rng(33);
  StateManifold manifold;
  for (const int n : {1, 10}) {
    for (int trial = 0; trial < 3; ++trial) {
      const State x_i = testing::RandomState(rng);
      const ProcessFactor f(Params(GetParam()), Steps(n, 0.005), x_i);
      Blocks b;
      b.AddState(x_i, &manifold);
      b.AddState(f.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);
      // Whitened entries reach ~1e6, so 1e-6 of max(1, |J|) in absolute terms is 1e-12 of
      // the residual's scale: central differences (h = 1e-6) are good to ~1e-5 of it.
      EXPECT_FACTOR_JACOBIANS("ProcessFactor(" + std::to_string(n) + " steps)", f, b, 1e-4, 1e-5);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllModels, ProcessFactorTest,
                         ::testing::Values(ProcessModelKind::kDrag, ProcessModelKind::kStrapdown,
                                           ProcessModelKind::kConstVel),
                         [](const auto& p) {
                           return p.param == ProcessModelKind::kDrag        ? "drag"
                                  : p.param == ProcessModelKind::kStrapdown ? "strapdown"
                                                                            : "constvel";
                         });

TEST(ProcessFactor, RejectsBadSteps) {
  const State x;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  EXPECT_THROW(ProcessFactor(m, std::vector<ImuStep>{}, x), EstimatorError);
  EXPECT_THROW(ProcessFactor(m, BodyImu<double>{}, 0.0, x), EstimatorError);
  EXPECT_THROW(ProcessFactor(m, BodyImu<double>{}, -0.005, x), EstimatorError);
}

TEST(ProcessFactor, OneStepCovarianceIsTheEkfsQ) {
  std::mt19937 rng(34);
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const State x = testing::RandomState(rng);
  const ImuStep s = Steps(1, 0.005)[0];
  ProcessJacobian G;
  PropagateState<double>(m, x, s.u, s.dt, nullptr, &G);
  const ProcessFactor f(m, s.u, s.dt, x);
  EXPECT_EQ((f.covariance() - ProcessNoiseCovariance(m, s.dt, G)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_DOUBLE_EQ(f.duration(), 0.005);
}

TEST(GyroFactor, ResidualIsTheWhitenedNoiseAndJacobiansCheck) {
  std::mt19937 rng(41);
  StateManifold manifold;
  const double sigma = 2e-4 * std::sqrt(200.0);
  for (int trial = 0; trial < 3; ++trial) {
    const State x = testing::RandomState(rng);
    const Eigen::Vector3d n(0.3, -1.2, 0.7);
    const GyroFactor f(GyroMeasurement<double>(x) + sigma * n, sigma);
    Blocks b;
    b.AddState(x, &manifold);
    EXPECT_LT((testing::EvaluateResidual(f, b) - n).norm(), 1e-9);
    EXPECT_FACTOR_JACOBIANS("GyroFactor", f, b, 1e-7, 1e-7);
  }
  EXPECT_THROW(GyroFactor(Eigen::Vector3d::Zero(), 0.0), EstimatorError);
}

TEST(ZeroVelocityFactor, ResidualIsTheWhitenedVelocityAndJacobiansCheck) {
  std::mt19937 rng(40);
  StateManifold manifold;
  const double sigma = 0.01;
  for (int trial = 0; trial < 3; ++trial) {
    State x = testing::RandomState(rng);
    const ZeroVelocityFactor f(sigma);
    Blocks b;
    b.AddState(x, &manifold);
    EXPECT_LT((testing::EvaluateResidual(f, b) + x.v_B / sigma).norm(), 1e-9);
    EXPECT_FACTOR_JACOBIANS("ZeroVelocityFactor", f, b, 1e-7, 1e-7);
    // At rest (the truth of a standstill) the residual is zero.
    x.v_B.setZero();
    Blocks rest;
    rest.AddState(x, &manifold);
    EXPECT_EQ(testing::EvaluateResidual(f, rest).norm(), 0.0);
  }
  EXPECT_THROW(ZeroVelocityFactor(0.0), EstimatorError);
}

TEST(AccelDragFactor, ResidualIsTheWhitenedNoiseAndJacobiansCheck) {
  std::mt19937 rng(42);
  StateManifold manifold;
  for (int trial = 0; trial < 3; ++trial) {
    const State x = testing::RandomState(rng);
    const Eigen::Vector2d n(-0.8, 1.1);
    const AccelDragFactor f(AccelDragMeasurement<double>(x, 0.35) + 0.1 * n, 0.35, 0.1);
    Blocks b;
    b.AddState(x, &manifold);
    EXPECT_LT((testing::EvaluateResidual(f, b) - n).norm(), 1e-12);
    EXPECT_FACTOR_JACOBIANS("AccelDragFactor", f, b, 1e-7, 1e-7);
  }
  EXPECT_THROW(AccelDragFactor(Eigen::Vector2d::Zero(), 0.35, -1.0), EstimatorError);
}

TEST(ReprojectionInverseDepthFactor, ZeroAtTheTrueFeatureAndJacobiansCheck) {
  std::mt19937 rng(43);
  StateManifold manifold;
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int trial = 0; trial < 5; ++trial) {
    const State anchor = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(anchor, ext, rng);
    const Eigen::Matrix<double, 6, 1> y = InverseDepthOf(X, anchor, ext);
    const State x = anchor.Plus(testing::RandomTangent(rng, 0.05));
    Eigen::Vector2d uv;
    ASSERT_TRUE(Project<double>(cam, EuclideanPointInCamera<double>(x, ext, X), &uv));
    const ReprojectionInverseDepthFactor f(uv, cam, ext, 0.5);
    Blocks b;
    b.AddState(x, &manifold);
    b.AddVector(y);
    EXPECT_LT(testing::EvaluateResidual(f, b).norm(), 1e-8);
    b.values[1][5] *= 1.05;  // probe off the solution too
    EXPECT_FACTOR_JACOBIANS("ReprojectionInverseDepthFactor", f, b, 1e-6, 1e-6);
  }
}

TEST(ReprojectionEuclideanFactor, ZeroAtTheTruePointAndJacobiansCheck) {
  std::mt19937 rng(44);
  StateManifold manifold;
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  for (int trial = 0; trial < 5; ++trial) {
    const State x = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(x, ext, rng);
    Eigen::Vector2d uv;
    ASSERT_TRUE(Project<double>(cam, EuclideanPointInCamera<double>(x, ext, X), &uv));
    const ReprojectionEuclideanFactor f(uv, cam, ext, 0.5);
    Blocks b;
    b.AddState(x, &manifold);
    b.AddVector(X);
    EXPECT_LT(testing::EvaluateResidual(f, b).norm(), 1e-8);
    b.values[1] += Eigen::Vector3d(0.05, -0.03, 0.02);
    EXPECT_FACTOR_JACOBIANS("ReprojectionEuclideanFactor", f, b, 1e-6, 1e-6);
  }
}

TEST(ReprojectionFactors, ReturnFalseBehindTheCamera) {
  std::mt19937 rng(45);
  const CameraExtrinsics ext = FrontCamera();
  const State x = testing::RandomState(rng);
  const Eigen::Vector3d X_front = PointInFront(x, ext, rng);
  const Eigen::Vector3d c = CameraCentre(x, ext);
  const Eigen::Vector3d X_behind = c - (X_front - c);
  const ReprojectionEuclideanFactor fe(Eigen::Vector2d(160, 120), TestCamera(), ext, 0.5);
  const ReprojectionInverseDepthFactor fi(Eigen::Vector2d(160, 120), TestCamera(), ext, 0.5);
  const AmbientVector<double> xa = x.ToAmbient();
  const Eigen::Matrix<double, 6, 1> y = InverseDepthOf(X_behind, x.Plus(testing::RandomTangent(rng, 0.3)), ext);
  double r[2];
  const double* pe[] = {xa.data(), X_behind.data()};
  const double* pi[] = {xa.data(), y.data()};
  EXPECT_FALSE(fe.Evaluate(pe, r, nullptr));
  EXPECT_FALSE(fi.Evaluate(pi, r, nullptr));
  const double* pf[] = {xa.data(), X_front.data()};
  EXPECT_TRUE(fe.Evaluate(pf, r, nullptr));
}

TEST(StatePriorFactor, ResidualIsTheWhitenedOffsetAndJacobiansCheck) {
  std::mt19937 rng(46);
  StateManifold manifold;
  for (int trial = 0; trial < 3; ++trial) {
    const State x0 = testing::RandomState(rng);
    // A dense SPD covariance with σ from 1e-3 to 0.3.
    const Eigen::MatrixXd A = Eigen::MatrixXd::Random(18, 18);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
    const Eigen::MatrixXd U = qr.householderQ();
    Eigen::VectorXd s(18);
    for (int k = 0; k < 18; ++k) s[k] = 1e-3 * std::pow(300.0, k / 17.0);
    const TangentMatrix P0 = U * s.cwiseAbs2().asDiagonal() * U.transpose();
    const auto f = StatePriorFactor::FromCovariance(x0, P0);
    // x = x0 ⊞ L n with P0 = L Lᵀ gives r = n exactly.
    const TangentVector<double> n = testing::RandomTangent(rng, 1.0);
    const TangentMatrix L = Eigen::LLT<TangentMatrix>(P0).matrixL();
    Blocks b;
    b.AddState(x0.Plus(L * n), &manifold);
    EXPECT_LT((testing::EvaluateResidual(*f, b) - n).norm(), 1e-8);
    EXPECT_FACTOR_JACOBIANS("StatePriorFactor", *f, b, 1e-6, 1e-6);
  }
  TangentMatrix bad = TangentMatrix::Identity();
  bad(3, 3) = -1;
  EXPECT_THROW(StatePriorFactor::FromCovariance(State{}, bad), EstimatorError);
}

// ---------------------------------------------------------------------------------------
// Marginalisation prior.

std::vector<PriorBlock> MixedBlocks(std::mt19937& rng, Blocks* at, const ceres::Manifold* m) {
  const State xs = testing::RandomState(rng);
  Eigen::Matrix<double, 6, 1> y;
  y << 0.1, -0.2, 1.0, 0.3, -0.1, 0.4;
  const Eigen::Vector3d X(1.0, 2.0, 0.5);
  std::vector<PriorBlock> blocks = {PriorBlock::StateBlock(xs.ToAmbient()), PriorBlock::VectorBlock(y),
                                    PriorBlock::VectorBlock(X)};
  if (at) {
    at->AddState(xs.Plus(testing::RandomTangent(rng, 0.2)), m);
    at->AddVector(y + 0.05 * Eigen::VectorXd::Ones(6));
    at->AddVector(X - Eigen::Vector3d(0.1, 0.0, -0.2));
  }
  return blocks;
}

TEST(MarginalizationPrior, FullRankHessianRoundTripsToJAndR0) {
  std::mt19937 rng(51);
  const int n = 27;
  const Eigen::MatrixXd J0 = Eigen::MatrixXd::Random(n + 5, n);
  const Eigen::VectorXd e0 = Eigen::VectorXd::Random(n + 5);
  const Eigen::MatrixXd H = J0.transpose() * J0;
  const Eigen::VectorXd b = J0.transpose() * e0;
  const LinearPrior p = MarginalizationPriorFactor::LinearPriorFromHessian(H, b);
  EXPECT_EQ(p.dimension, n);
  EXPECT_EQ(p.rank, n);
  EXPECT_TRUE(p.FullRank());
  EXPECT_LT((p.J.transpose() * p.J - H).norm(), 1e-10 * H.norm());
  EXPECT_LT((p.J.transpose() * p.r0 - b).norm(), 1e-10 * b.norm());
  EXPECT_LT(p.dropped_gradient_norm, 1e-10 * b.norm());
  EXPECT_EQ(p.largest_dropped_eigenvalue, 0.0);
}

TEST(MarginalizationPrior, RankDeficiencyIsReportedOrThrown) {
  const int n = 27;
  const Eigen::MatrixXd J0 = Eigen::MatrixXd::Random(n - 4, n);  // rank n - 4
  const Eigen::MatrixXd H = J0.transpose() * J0;
  // A gradient with a part outside range(H): that part cannot be kept and is reported.
  const Eigen::VectorXd b =
      J0.transpose() * Eigen::VectorXd::Random(n - 4) + Eigen::FullPivLU<Eigen::MatrixXd>(J0).kernel().col(0);
  const LinearPrior p = MarginalizationPriorFactor::LinearPriorFromHessian(H, b);
  EXPECT_EQ(p.rank, n - 4);
  EXPECT_FALSE(p.FullRank());
  EXPECT_GT(p.dropped_gradient_norm, 0.5);
  EXPECT_LT(p.largest_dropped_eigenvalue, 1e-12 * p.max_eigenvalue);
  EXPECT_EQ(p.J.rows(), n - 4);
  std::mt19937 rng(52);
  const auto f = MarginalizationPriorFactor::FromHessian(MixedBlocks(rng, nullptr, nullptr), H, b);
  EXPECT_EQ(f->prior().rank, n - 4);
  EXPECT_EQ(f->num_residuals(), n - 4);
  LinearPriorOptions strict;
  strict.require_full_rank = true;
  try {
    MarginalizationPriorFactor::LinearPriorFromHessian(H, b, strict);
    ADD_FAILURE() << "a rank-deficient prior passed require_full_rank";
  } catch (const EstimatorError& e) {
    EXPECT_NE(std::string(e.what()).find("rank-deficient (rank 23 of 27)"), std::string::npos) << e.what();
  }
  // Given directly as (J, r0) the rank comes from J's singular values.
  const MarginalizationPriorFactor direct(MixedBlocks(rng, nullptr, nullptr), J0, Eigen::VectorXd::Zero(n - 4));
  EXPECT_EQ(direct.prior().rank, n - 4);
  EXPECT_THROW(MarginalizationPriorFactor(MixedBlocks(rng, nullptr, nullptr), J0, Eigen::VectorXd::Zero(n - 4), strict),
               EstimatorError);
}

TEST(MarginalizationPrior, EmptyNonFiniteOrIndefiniteThrows) {
  std::mt19937 rng(53);
  const auto expect_throw = [](const auto& make, const std::string& needle) {
    try {
      make();
      ADD_FAILURE() << "expected EstimatorError containing '" << needle << "'";
    } catch (const EstimatorError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  using M = MarginalizationPriorFactor;
  expect_throw([] { M::LinearPriorFromHessian(Eigen::MatrixXd(0, 0), Eigen::VectorXd(0)); }, "empty");
  expect_throw([] { M::LinearPriorFromHessian(Eigen::MatrixXd::Zero(27, 27), Eigen::VectorXd::Zero(27)); },
               "empty (rank 0 of 27)");
  Eigen::MatrixXd H = Eigen::MatrixXd::Identity(27, 27);
  H(4, 4) = std::nan("");
  expect_throw([&] { M::LinearPriorFromHessian(H, Eigen::VectorXd::Zero(27)); }, "not finite");
  H = Eigen::MatrixXd::Identity(27, 27);
  H(4, 4) = -0.5;
  expect_throw([&] { M::LinearPriorFromHessian(H, Eigen::VectorXd::Zero(27)); }, "not positive semi-definite");
  expect_throw([&] { M::LinearPriorFromHessian(H, Eigen::VectorXd::Zero(26)); }, "b has 26");
  expect_throw([&] { M({}, Eigen::MatrixXd::Identity(3, 3), Eigen::VectorXd::Zero(3)); }, "empty (no blocks)");
  expect_throw([&] { M(MixedBlocks(rng, nullptr, nullptr), Eigen::MatrixXd(0, 27), Eigen::VectorXd(0)); },
               "empty (no rows)");
  expect_throw(
      [&] { M(MixedBlocks(rng, nullptr, nullptr), Eigen::MatrixXd::Identity(26, 26), Eigen::VectorXd::Zero(26)); },
      "tangent dimension 27");
  expect_throw([] { PriorBlock::StateBlock(Eigen::VectorXd::Zero(18)); }, "19 numbers");
}

TEST(MarginalizationPrior, ResidualIsR0AtTheLinearisationPointAndJacobiansCheck) {
  std::mt19937 rng(54);
  StateManifold manifold;
  for (int trial = 0; trial < 3; ++trial) {
    Blocks b;
    const std::vector<PriorBlock> blocks = MixedBlocks(rng, &b, &manifold);
    const Eigen::MatrixXd J = 10.0 * Eigen::MatrixXd::Random(27, 27);
    const Eigen::VectorXd r0 = Eigen::VectorXd::Random(27);
    const MarginalizationPriorFactor f(blocks, J, r0);
    EXPECT_EQ(f.prior().rank, 27);
    Blocks at_x0;
    for (const PriorBlock& blk : blocks) {
      at_x0.values.push_back(blk.x0);
      at_x0.manifolds.push_back(blk.kind == PriorBlock::Kind::kState ? &manifold : nullptr);
    }
    EXPECT_LT((testing::EvaluateResidual(f, at_x0) - r0).norm(), 1e-12);
    // Linear in the tangent offsets: r(x0 ⊞ δ) = r0 + J δ.
    const TangentVector<double> d = testing::RandomTangent(rng, 0.3);
    at_x0.values[0] = State::FromAmbient(blocks[0].x0.data()).Plus(d).ToAmbient();
    EXPECT_LT((testing::EvaluateResidual(f, at_x0) - (r0 + J.leftCols<18>() * d)).norm(), 1e-10);
    EXPECT_FACTOR_JACOBIANS("MarginalizationPriorFactor", f, b, 1e-6, 1e-6);
  }
}

// ---------------------------------------------------------------------------------------
// Analytic against autodiff (the core models are templated on the scalar).

struct ProcessResidual {
  ProcessModelParams params;
  std::vector<ImuStep> steps;
  TangentMatrix sqrt_information;

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    VehicleState<T> x = VehicleState<T>::FromAmbient(x_i);
    for (const ImuStep& s : steps) {
      BodyImu<T> u;
      u.w_B = s.u.w_B.cast<T>();
      u.a_B = s.u.a_B.cast<T>();
      x = PropagateState<T>(params, x, u, s.dt);
    }
    const TangentVector<T> e = VehicleState<T>::FromAmbient(x_j).Minus(x);
    Eigen::Map<TangentVector<T>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }
};

struct InverseDepthReprojection {
  Eigen::Vector2d uv;
  CameraIntrinsics camera;
  CameraExtrinsics extrinsics;
  double sigma;

  template <typename T>
  bool operator()(const T* x_amb, const T* y_amb, T* residual) const {
    const VehicleState<T> x = VehicleState<T>::FromAmbient(x_amb);
    const Vec6<T> y = Eigen::Map<const Vec6<T>>(y_amb);
    Eigen::Matrix<T, 2, 1> p;
    if (!Project<T>(camera, InverseDepthPointInCamera<T>(x, extrinsics, y), &p)) return false;
    residual[0] = (T(uv.x()) - p.x()) / T(sigma);
    residual[1] = (T(uv.y()) - p.y()) / T(sigma);
    return true;
  }
};

TEST(AnalyticVsAutodiff, ProcessFactor) {
  std::mt19937 rng(61);
  StateManifold manifold;
  double worst = 0;
  for (const ProcessModelKind kind :
       {ProcessModelKind::kDrag, ProcessModelKind::kStrapdown, ProcessModelKind::kConstVel}) {
    for (const int n : {1, 10}) {
      const State x_i = testing::RandomState(rng);
      const ProcessFactor f(Params(kind), Steps(n, 0.005), x_i);
      const ceres::AutoDiffCostFunction<ProcessResidual, 18, 19, 19> ad(
          new ProcessResidual{Params(kind), Steps(n, 0.005), f.sqrt_information()});
      Blocks b;
      b.AddState(x_i, &manifold);
      b.AddState(f.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);
      EXPECT_LT((testing::EvaluateResidual(f, b) - testing::EvaluateResidual(ad, b)).norm(),
                1e-9 * testing::EvaluateResidual(f, b).norm());
      const auto Ja = testing::TangentJacobians(f, b);
      const auto Jd = testing::TangentJacobians(ad, b);
      for (int k = 0; k < 2; ++k) {
        // Relative to the block's largest entry: whitened entries span 1e-3..1e6.
        const double scale = Jd[k].cwiseAbs().maxCoeff();
        const double err = (Ja[k] - Jd[k]).cwiseAbs().maxCoeff() / scale;
        EXPECT_LT(err, 1e-10) << "block " << k << " steps " << n;
        worst = std::max(worst, err);
        EXPECT_JACOBIAN_NEAR(Ja[k], Jd[k], 1e-6, "process vs autodiff");
      }
    }
  }
  std::cout << "[measured] ProcessFactor analytic vs autodiff: max |ΔJ| / max|J| = " << worst << "\n";
}

TEST(AnalyticVsAutodiff, ReprojectionInverseDepthFactor) {
  std::mt19937 rng(62);
  StateManifold manifold;
  const CameraIntrinsics cam = TestCamera();
  const CameraExtrinsics ext = FrontCamera();
  double worst = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const State anchor = testing::RandomState(rng);
    const Eigen::Vector3d X = PointInFront(anchor, ext, rng);
    Eigen::Matrix<double, 6, 1> y = InverseDepthOf(X, anchor, ext);
    const State x = anchor.Plus(testing::RandomTangent(rng, 0.05));
    const Eigen::Vector2d uv(150 + trial, 110 - trial);
    const ReprojectionInverseDepthFactor f(uv, cam, ext, 0.5);
    const ceres::AutoDiffCostFunction<InverseDepthReprojection, 2, 19, 6> ad(
        new InverseDepthReprojection{uv, cam, ext, 0.5});
    y[5] *= 0.8;
    Blocks b;
    b.AddState(x, &manifold);
    b.AddVector(y);
    EXPECT_LT((testing::EvaluateResidual(f, b) - testing::EvaluateResidual(ad, b)).norm(), 1e-10);
    const auto Ja = testing::TangentJacobians(f, b);
    const auto Jd = testing::TangentJacobians(ad, b);
    for (int k = 0; k < 2; ++k) {
      const double err = testing::CompareJacobians(Ja[k], Jd[k], 0).worst;
      EXPECT_LT(err, 1e-10);
      worst = std::max(worst, err);
    }
  }
  std::cout << "[measured] ReprojectionInverseDepthFactor analytic vs autodiff: max rel error " << worst << "\n";
}

// ---------------------------------------------------------------------------------------
// A wrong Jacobian must be caught.

// Delegates to `inner` but adds a relative error of `rel` to one ambient Jacobian entry.
class PerturbedJacobian : public ceres::CostFunction {
 public:
  PerturbedJacobian(const ceres::CostFunction& inner, int block, int row, int col, double rel)
      : inner_(inner), block_(block), row_(row), col_(col), rel_(rel) {
    set_num_residuals(inner.num_residuals());
    *mutable_parameter_block_sizes() = inner.parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (!inner_.Evaluate(parameters, residuals, jacobians)) return false;
    if (jacobians && jacobians[block_]) {
      double& entry = jacobians[block_][row_ * parameter_block_sizes()[block_] + col_];
      entry += rel_ * std::max(1.0, std::abs(entry));
    }
    return true;
  }

 private:
  const ceres::CostFunction& inner_;
  int block_, row_, col_;
  double rel_;
};

TEST(FactorJacobianCheck, CatchesAPerturbedJacobianEntry) {
  std::mt19937 rng(71);
  StateManifold manifold;
  const State x_i = testing::RandomState(rng);
  const ProcessFactor process(Params(ProcessModelKind::kDrag), Steps(10, 0.005), x_i);
  Blocks bp;
  bp.AddState(x_i, &manifold);
  bp.AddState(process.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);

  const State anchor = testing::RandomState(rng);
  const CameraExtrinsics ext = FrontCamera();
  const Eigen::Vector3d X = PointInFront(anchor, ext, rng);
  const ReprojectionInverseDepthFactor reproj(Eigen::Vector2d(150, 110), TestCamera(), ext, 0.5);
  Blocks br;
  br.AddState(anchor.Plus(testing::RandomTangent(rng, 0.05)), &manifold);
  br.AddVector(InverseDepthOf(X, anchor, ext));

  // The one-step factor has structural zeros, which the check's row-mixed probe covers.
  const ProcessFactor process1(Params(ProcessModelKind::kDrag), Steps(1, 0.005), x_i);
  Blocks b1;
  b1.AddState(x_i, &manifold);
  b1.AddState(process1.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);

  struct Case {
    std::string name;
    const ceres::CostFunction* f;
    const Blocks* b;
    int block, row, col;
  };
  // Ambient columns: 0..2 p, 3..5 v, 6..9 q (w x y z), so col 7 is a quaternion entry.
  const std::vector<Case> cases = {
      {"process x_i, p column", &process, &bp, 0, 0, 0}, {"process x_i, q column", &process, &bp, 0, 7, 7},
      {"process x_j, v column", &process, &bp, 1, 4, 4}, {"ID reprojection, q column", &reproj, &br, 0, 1, 8},
      {"ID reprojection, rho", &reproj, &br, 1, 0, 5},   {"1-step process, x_i q column", &process1, &b1, 0, 3, 8}};
  for (const Case& c : cases) {
    const testing::FactorJacobianCheck good = testing::CheckFactorJacobians(*c.f, *c.b, 1e-4, 1e-5);
    EXPECT_TRUE(good.ok) << c.name << ": " << good.failures;
    const PerturbedJacobian bad_f(*c.f, c.block, c.row, c.col, 1e-3);
    const testing::FactorJacobianCheck bad = testing::CheckFactorJacobians(bad_f, *c.b, 1e-4, 1e-5);
    EXPECT_FALSE(bad.ok) << c.name << ": " << bad.Summary();
  }
}

// ---------------------------------------------------------------------------------------
// Robust losses.

TEST(RobustLoss, MakesHuberCauchyOrNone) {
  double rho[3];
  const auto huber = MakeLoss(RobustLoss::kHuber, 1.0);
  ASSERT_NE(huber, nullptr);
  huber->Evaluate(4.0, rho);  // |r| = 2 > a = 1: 2a|r| - a²
  EXPECT_DOUBLE_EQ(rho[0], 3.0);
  huber->Evaluate(0.25, rho);
  EXPECT_DOUBLE_EQ(rho[0], 0.25);
  const auto cauchy = MakeLoss(RobustLoss::kCauchy, 2.0);
  ASSERT_NE(cauchy, nullptr);
  cauchy->Evaluate(4.0, rho);  // a² log(1 + s/a²)
  EXPECT_NEAR(rho[0], 4.0 * std::log(2.0), 1e-14);
  EXPECT_EQ(MakeLoss(RobustLoss::kNone, 1.0), nullptr);
  EXPECT_THROW(MakeLoss(RobustLoss::kHuber, 0.0), ConfigError);
  EXPECT_THROW(MakeLoss(RobustLoss::kCauchy, -1.0), ConfigError);
}

// ---------------------------------------------------------------------------------------
// End to end: prior + process + gyro + accel on two states.

struct TwoStateProblem {
  ProcessModelParams m = Params(ProcessModelKind::kDrag);
  std::vector<ImuStep> steps = Steps(20, 0.005);
  State x0_true, x1_true;
  TangentMatrix P0;
  double gyro_sigma = 2e-4 * std::sqrt(200.0), accel_sigma = 0.1;

  TwoStateProblem() {
    x0_true.p_W_B = {0.5, -0.2, 1.5};
    x0_true.v_B = {0.8, -0.4, 0.1};
    x0_true.q_W_B = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 0.3, 1).normalized()));
    x0_true.w_B = {0.2, -0.1, 0.5};
    x0_true.b_g = {0.003, -0.002, 0.001};
    x0_true.b_a = {0.05, -0.03, 0.02};
    x1_true = x0_true;
    for (const ImuStep& s : steps) x1_true = PropagateState<double>(m, x1_true, s.u, s.dt);
    Eigen::Matrix<double, 18, 1> sd;
    sd << 0.01, 0.01, 0.01, 0.1, 0.1, 0.1, 0.035, 0.035, 0.002, 0.05, 0.05, 0.05, 0.01, 0.01, 0.01, 0.1, 0.1, 0.1;
    P0 = sd.cwiseAbs2().asDiagonal();
  }

  // Adds the four kinds of factor with the state blocks at x0, x1 (ambient arrays).
  void Build(ceres::Problem* problem, double* x0, double* x1, ceres::Manifold* man) const {
    problem->AddParameterBlock(x0, 19, man);
    problem->AddParameterBlock(x1, 19, man);
    problem->AddResidualBlock(StatePriorFactor::FromCovariance(x0_true, P0).release(), nullptr, x0);
    problem->AddResidualBlock(new ProcessFactor(m, steps, x0_true), nullptr, x0, x1);
    for (const State* x : {&x0_true, &x1_true}) {
      double* block = x == &x0_true ? x0 : x1;
      problem->AddResidualBlock(new GyroFactor(GyroMeasurement<double>(*x), gyro_sigma), nullptr, block);
      problem->AddResidualBlock(new AccelDragFactor(AccelDragMeasurement<double>(*x, m.k1), m.k1, accel_sigma), nullptr,
                                block);
    }
  }
};

TEST(EndToEnd, TwoStateProblemConvergesToTheTruth) {
  std::mt19937 rng(81);
  const TwoStateProblem tp;
  StateManifold manifold;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  AmbientVector<double> x0 = tp.x0_true.Plus(testing::RandomTangent(rng, 0.1)).ToAmbient();
  AmbientVector<double> x1 = tp.x1_true.Plus(testing::RandomTangent(rng, 0.1)).ToAmbient();
  tp.Build(&problem, x0.data(), x1.data(), &manifold);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 50;
  so.function_tolerance = 1e-16;
  so.gradient_tolerance = 1e-16;
  so.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  ASSERT_TRUE(summary.IsSolutionUsable()) << summary.FullReport();
  EXPECT_GT(summary.initial_cost, 1e3) << "the start should be far from the solution";
  EXPECT_LT(summary.final_cost, 1e-12) << summary.BriefReport();
  const double e0 = State::FromAmbient(x0.data()).Minus(tp.x0_true).norm();
  const double e1 = State::FromAmbient(x1.data()).Minus(tp.x1_true).norm();
  EXPECT_LT(e0, 1e-7);
  EXPECT_LT(e1, 1e-7);
  std::cout << "[measured] two-state solve: " << summary.iterations.size() << " iterations, cost "
            << summary.initial_cost << " -> " << summary.final_cost << ", |x0 - truth| " << e0 << ", |x1 - truth| "
            << e1 << "\n";
}

// Information form of the same problem at the truth: marginalising x0 out of
// prior + process (Schur complement) gives x1 the EKF's predicted covariance
// F P0 Fᵀ + Q, and a MarginalizationPriorFactor built from that marginal reproduces it.
TEST(EndToEnd, SchurMarginalOfPriorAndProcessIsTheEkfPrediction) {
  const TwoStateProblem tp;
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  StateManifold manifold;
  ceres::Problem problem(po);
  AmbientVector<double> x0 = tp.x0_true.ToAmbient(), x1 = tp.x1_true.ToAmbient();
  problem.AddParameterBlock(x0.data(), 19, &manifold);
  problem.AddParameterBlock(x1.data(), 19, &manifold);
  problem.AddResidualBlock(StatePriorFactor::FromCovariance(tp.x0_true, tp.P0).release(), nullptr, x0.data());
  auto* process = new ProcessFactor(tp.m, tp.steps, tp.x0_true);
  problem.AddResidualBlock(process, nullptr, x0.data(), x1.data());
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = {x0.data(), x1.data()};
  ceres::CRSMatrix crs;
  std::vector<double> residuals;
  problem.Evaluate(eo, nullptr, &residuals, nullptr, &crs);
  ASSERT_EQ(crs.num_cols, 36);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd b = J.transpose() * Eigen::Map<const Eigen::VectorXd>(residuals.data(), residuals.size());
  const Eigen::MatrixXd H00 = H.topLeftCorner(18, 18), H01 = H.topRightCorner(18, 18),
                        H11 = H.bottomRightCorner(18, 18);
  const Eigen::MatrixXd H_marg = H11 - H01.transpose() * H00.ldlt().solve(H01);
  const Eigen::VectorXd b_marg = b.tail(18) - H01.transpose() * H00.ldlt().solve(b.head(18));

  ProcessJacobian F;
  process->Predict(tp.x0_true, &F);
  const TangentMatrix P1_ekf = F * tp.P0 * F.transpose() + process->covariance();
  const TangentMatrix P1_smoother = H_marg.inverse();
  const double rel = (P1_smoother - P1_ekf).cwiseAbs().maxCoeff() / P1_ekf.cwiseAbs().maxCoeff();
  EXPECT_LT(rel, 1e-8) << "Schur marginal vs EKF prediction";

  const auto prior =
      MarginalizationPriorFactor::FromHessian({PriorBlock::StateBlock(tp.x1_true.ToAmbient())}, H_marg, b_marg);
  EXPECT_TRUE(prior->prior().FullRank());
  Blocks at;
  at.AddState(tp.x1_true, &manifold);
  const Eigen::MatrixXd Jp = testing::TangentJacobians(*prior, at)[0];
  const Eigen::MatrixXd P1_prior = (Jp.transpose() * Jp).inverse();
  const double rel_prior = (P1_prior - P1_ekf).cwiseAbs().maxCoeff() / P1_ekf.cwiseAbs().maxCoeff();
  EXPECT_LT(rel_prior, 1e-8) << "marginalisation prior vs EKF prediction";
  std::cout << "[measured] Schur marginal vs EKF F P Fᵀ + Q: max rel diff " << rel
            << "; via MarginalizationPriorFactor: " << rel_prior << "\n";
}

// ---------------------------------------------------------------------------------------
// The interval factor: process model over k IMU steps plus the readings inside.

IntervalReadingNoise TestReadingNoise() { return {2e-4 * std::sqrt(200.0), 0.05, 0.35}; }

// Readings at the states propagated from x_i after the given steps, plus σ·n noise.
std::vector<IntervalReading> ReadingsAlong(const ProcessModelParams& m, const std::vector<ImuStep>& steps,
                                           const State& x_i, const std::vector<int>& after, double noise,
                                           std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  const IntervalReadingNoise rn = TestReadingNoise();
  std::vector<IntervalReading> out;
  State x = x_i;
  size_t next = 0;
  for (int s = 0; s < static_cast<int>(steps.size()); ++s) {
    x = PropagateState<double>(m, x, steps[s].u, steps[s].dt);
    if (next < after.size() && after[next] == s) {
      IntervalReading r;
      r.after_step = s;
      r.w_B = GyroMeasurement<double>(x);
      r.a_xy_B = AccelDragMeasurement<double>(x, rn.k1);
      for (int a = 0; a < 3; ++a) r.w_B[a] += noise * rn.gyro_sigma_rad_s * n(rng);
      for (int a = 0; a < 2; ++a) r.a_xy_B[a] += noise * rn.accel_xy_sigma_m_s2 * n(rng);
      out.push_back(r);
      ++next;
    }
  }
  return out;
}

TEST(InertialIntervalFactor, ZeroAtNoiseFreeReadingsAndJacobiansCheck) {
  std::mt19937 rng(51);
  StateManifold manifold;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const std::vector<ImuStep> steps = Steps(10, 0.005);
  for (int trial = 0; trial < 3; ++trial) {
    const State x_i = testing::RandomState(rng);
    const InertialIntervalFactor f(m, steps, ReadingsAlong(m, steps, x_i, {0, 2, 5, 8}, 0.0, rng), TestReadingNoise(),
                                   x_i);
    EXPECT_EQ(f.num_residuals(), 18 + 18);  // 4 x 5 innovation rows compressed to 18
    Blocks b;
    b.AddState(x_i, &manifold);
    b.AddState(f.Predict(x_i), &manifold);
    EXPECT_LT(testing::EvaluateResidual(f, b).norm(), 1e-6);
    b.values[0] = x_i.Plus(testing::RandomTangent(rng, 0.02)).ToAmbient();
    b.values[1] = f.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)).ToAmbient();
    EXPECT_GT(testing::EvaluateResidual(f, b).norm(), 1.0);
    // Ridders on the tiny gain-coupled entries (1e-11 of the largest) is good to ~1e-5.
    EXPECT_FACTOR_JACOBIANS("InertialIntervalFactor(10 steps, 4 readings)", f, b, 1e-4, 1e-4);
  }
}

TEST(InertialIntervalFactor, WithoutReadingsItIsTheProcessFactor) {
  std::mt19937 rng(52);
  StateManifold manifold;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const std::vector<ImuStep> steps = Steps(7, 0.005);
  const State x_i = testing::RandomState(rng);
  const InertialIntervalFactor f(m, steps, {}, TestReadingNoise(), x_i);
  const ProcessFactor p(m, steps, x_i);
  Blocks b;
  b.AddState(x_i.Plus(testing::RandomTangent(rng, 0.01)), &manifold);
  b.AddState(p.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);
  EXPECT_LT((testing::EvaluateResidual(f, b) - testing::EvaluateResidual(p, b)).norm(),
            1e-12 * testing::EvaluateResidual(p, b).norm());
  const auto Jf = testing::TangentJacobians(f, b), Jp = testing::TangentJacobians(p, b);
  for (int k = 0; k < 2; ++k) EXPECT_LT((Jf[k] - Jp[k]).norm(), 1e-12 * Jp[k].norm()) << "block " << k;
}

// The factor keeps the last Jacobian recursion and reuses it at the same x_i: whatever
// the order of the points it is asked at, each answer is bit-for-bit a fresh factor's.
TEST(InertialIntervalFactor, ReusedJacobiansAreExactlyAFreshEvaluation) {
  std::mt19937 rng(53);
  StateManifold manifold;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const std::vector<ImuStep> steps = Steps(9, 0.005);
  const State x_i = testing::RandomState(rng);
  const std::vector<IntervalReading> readings = ReadingsAlong(m, steps, x_i, {1, 4, 6}, 1.0, rng);
  const InertialIntervalFactor f(m, steps, readings, TestReadingNoise(), x_i);
  std::vector<Blocks> points(2);
  for (Blocks& b : points) {
    b.AddState(x_i.Plus(testing::RandomTangent(rng, 0.01)), &manifold);
    b.AddState(f.Predict(x_i).Plus(testing::RandomTangent(rng, 0.05)), &manifold);
  }
  // x_j alone moved: the cached recursion from the same x_i still holds.
  Blocks moved_j = points[0];
  moved_j.values[1] = State::FromAmbient(moved_j.values[1].data()).Plus(testing::RandomTangent(rng, 0.05)).ToAmbient();
  points.push_back(moved_j);
  for (int which : {0, 1, 0, 0, 2, 1, 2}) {
    const Blocks& b = points[which];
    const InertialIntervalFactor fresh(m, steps, readings, TestReadingNoise(), x_i);
    const Eigen::VectorXd r = testing::EvaluateResidual(f, b);  // no Jacobian: leaves the cache as it was
    EXPECT_EQ(r, testing::EvaluateResidual(fresh, b)) << "point " << which;
    const auto J = testing::TangentJacobians(f, b), J_fresh = testing::TangentJacobians(fresh, b);
    for (int k = 0; k < 2; ++k) EXPECT_EQ(J[k], J_fresh[k]) << "point " << which << ", block " << k;
  }
}

TEST(InertialIntervalFactor, RejectsReadingsOutsideTheInterval) {
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const std::vector<ImuStep> steps = Steps(4, 0.005);
  const State x;
  const IntervalReadingNoise noise = TestReadingNoise();
  const auto at = [](std::vector<int> s) {
    std::vector<IntervalReading> r;
    for (int k : s) r.push_back({k, Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero()});
    return r;
  };
  EXPECT_NO_THROW(InertialIntervalFactor(m, steps, at({0, 1, 2}), noise, x));
  EXPECT_THROW(InertialIntervalFactor(m, steps, at({3}), noise, x), EstimatorError);  // the end: a node's
  EXPECT_THROW(InertialIntervalFactor(m, steps, at({-1}), noise, x), EstimatorError);
  EXPECT_THROW(InertialIntervalFactor(m, steps, at({1, 1}), noise, x), EstimatorError);
  EXPECT_THROW(InertialIntervalFactor(m, {}, {}, noise, x), EstimatorError);
  EXPECT_THROW(InertialIntervalFactor(m, steps, at({1}), IntervalReadingNoise{0, 0.05, 0.35}, x), EstimatorError);
}

// The factor must carry what the IMU-rate chain carries: one ProcessFactor per step and a
// GyroFactor + AccelDragFactor on each inner state, with the inner states then
// marginalised (Schur complement of the Gauss-Newton system), at the same linearisation
// states. With noise-free readings along the propagation from x_i every innovation is zero,
// the factor's recursion follows exactly those states, and both are the same Gaussian
// p(x_j, z | x_i): information and gradient on (x_i, x_j) agree to rounding. With noisy
// readings the factor linearises along its corrected trajectory while the chain here stays
// at the bare propagation, so they agree to first order only (measured ~2e-6).
TEST(InertialIntervalFactor, EqualsTheImuRateChainWithItsInnerStatesMarginalised) {
  std::mt19937 rng(53);
  StateManifold manifold;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const IntervalReadingNoise rn = TestReadingNoise();
  const int k = 8;
  const std::vector<ImuStep> steps = Steps(k, 0.005);
  std::vector<int> after;
  for (int s = 0; s + 1 < k; ++s) after.push_back(s);
  const State x_i = testing::RandomState(rng);
  std::vector<State> x = {x_i};
  for (const ImuStep& s : steps) x.push_back(PropagateState<double>(m, x.back(), s.u, s.dt));
  // x_k off the prediction (a gradient to compare), but not in rotation: a rotation residual
  // e brings J_r⁻¹(e) into the last step only in the chain, into all of P_j in the factor.
  TangentVector<double> off = testing::RandomTangent(rng, 0.01);
  off.segment<3>(Tangent::kTheta).setZero();
  x[k] = x[k].Plus(off);

  // The chain's information and gradient on (x_0, x_k) at the states x.
  const auto chain_system = [&](const std::vector<IntervalReading>& readings, Eigen::MatrixXd* H_chain,
                                Eigen::VectorXd* g_chain) {
    const int n = 18 * (k + 1);
    std::vector<Eigen::MatrixXd> rows;
    std::vector<Eigen::VectorXd> res;
    const auto add = [&](const ceres::CostFunction& f, const std::vector<int>& nodes) {
      Blocks b;
      for (int i : nodes) b.AddState(x[i], &manifold);
      const auto J = testing::TangentJacobians(f, b);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(f.num_residuals(), n);
      for (size_t q = 0; q < nodes.size(); ++q) A.middleCols(18 * nodes[q], 18) = J[q];
      rows.push_back(A);
      res.push_back(testing::EvaluateResidual(f, b));
    };
    for (int s = 0; s < k; ++s) add(ProcessFactor(m, steps[s].u, steps[s].dt, x[s]), {s, s + 1});
    for (const IntervalReading& r : readings) {
      add(GyroFactor(r.w_B, rn.gyro_sigma_rad_s), {r.after_step + 1});
      add(AccelDragFactor(r.a_xy_B, rn.k1, rn.accel_xy_sigma_m_s2), {r.after_step + 1});
    }
    int total = 0;
    for (const auto& A : rows) total += static_cast<int>(A.rows());
    Eigen::MatrixXd J(total, n);
    Eigen::VectorXd r(total);
    for (size_t q = 0, row = 0; q < rows.size(); row += rows[q].rows(), ++q) {
      J.middleRows(row, rows[q].rows()) = rows[q];
      r.segment(row, res[q].size()) = res[q];
    }
    // Order [x_0, x_k | inner] and take the Schur complement of the inner block.
    Eigen::MatrixXd P = Eigen::MatrixXd::Zero(n, n);
    std::vector<int> order = {0, k};
    for (int s = 1; s < k; ++s) order.push_back(s);
    for (size_t q = 0; q < order.size(); ++q) P.block(18 * order[q], 18 * q, 18, 18).setIdentity();
    const Eigen::MatrixXd Jo = J * P;
    const Eigen::MatrixXd H = Jo.transpose() * Jo;
    const Eigen::VectorXd g = Jo.transpose() * r;
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(H.bottomRightCorner(n - 36, n - 36));
    *H_chain = H.topLeftCorner(36, 36) - H.topRightCorner(36, n - 36) * ldlt.solve(H.bottomLeftCorner(n - 36, 36));
    *g_chain = g.head(36) - H.topRightCorner(36, n - 36) * ldlt.solve(g.tail(n - 36));
  };
  const auto interval_system = [&](const InertialIntervalFactor& f, Eigen::MatrixXd* Hf, Eigen::VectorXd* gf) {
    Blocks b;
    b.AddState(x[0], &manifold);
    b.AddState(x[k], &manifold);
    const auto Jt = testing::TangentJacobians(f, b);
    Eigen::MatrixXd A(f.num_residuals(), 36);
    A << Jt[0], Jt[1];
    *Hf = A.transpose() * A;
    *gf = A.transpose() * testing::EvaluateResidual(f, b);
  };
  const auto compare = [&](const std::vector<IntervalReading>& readings, const IntervalReadingNoise& noise) {
    Eigen::MatrixXd H_chain, H_f;
    Eigen::VectorXd g_chain, g_f;
    chain_system(readings, &H_chain, &g_chain);
    interval_system(InertialIntervalFactor(m, steps, readings, noise, x_i), &H_f, &g_f);
    return std::make_pair((H_f - H_chain).norm() / H_chain.norm(), (g_f - g_chain).norm() / g_chain.norm());
  };
  const std::vector<IntervalReading> exact = ReadingsAlong(m, steps, x_i, after, 0.0, rng);
  const std::vector<IntervalReading> noisy = ReadingsAlong(m, steps, x_i, after, 1.0, rng);
  const auto [dH, dg] = compare(exact, rn);
  const auto [dH_noisy, dg_noisy] = compare(noisy, rn);
  std::cout << "[measured] interval factor vs marginalised IMU-rate chain: information " << dH << ", gradient " << dg
            << " relative (noisy readings: " << dH_noisy << ", " << dg_noisy << ")\n";
  EXPECT_LT(dH, 1e-8);
  EXPECT_LT(dg, 1e-8);
  EXPECT_LT(dH_noisy, 1e-3);
  EXPECT_LT(dg_noisy, 1e-3);

  // A factor that weighs the readings wrongly (gyro σ doubled) must not pass.
  IntervalReadingNoise wrong = rn;
  wrong.gyro_sigma_rad_s *= 2;
  EXPECT_GT(compare(exact, wrong).first, 1e-3);
}

// A camera interval of the simulated rig (29 IMU steps at 200 Hz, the readings at the 28
// stamps inside it), with the true trajectory drawn from the process model's own noise,
// and the factor linearised at a first estimate of x_i about an estimator's error off.
// What the factor says of x_j given the true x_i (its minimiser and information) must be
// consistent: mean NEES within the 99% band of 18 dof over 200 runs (measured 19.0). The
// angular rate is a random-walk state (1 rad/s²/√Hz), so over 0.14 s it wanders far from
// its value at x_i; the earlier factor, linearised along the bare prediction from x_i
// (ω held constant), measured 24.8 here even with the first estimate exact.
TEST(InertialIntervalFactor, WhatItSaysOfTheEndStateIsConsistentOverSeededRuns) {
  std::mt19937 rng(57);
  std::normal_distribution<double> n01(0, 1);
  const Config c;
  const ProcessModelParams m = ProcessModelParams::FromConfig(c);
  const IntervalReadingNoise rn{c.imu.gyro_noise_density * std::sqrt(c.imu.rate_hz), c.model.accel_xy_sigma, m.k1};
  const int k = 29, runs = 200;
  const std::vector<ImuStep> steps = Steps(k, 1.0 / c.imu.rate_hz);
  const Eigen::Matrix<double, 18, 1> sigma_n = ProcessNoiseVariances(m, steps[0].dt).cwiseSqrt();
  double nees = 0;
  StateManifold manifold;
  for (int run = 0; run < runs; ++run) {
    const State x_i = testing::RandomState(rng);
    State x = x_i;
    std::vector<IntervalReading> readings;
    for (int s = 0; s < k; ++s) {
      Eigen::Matrix<double, 18, 1> noise;
      for (int q = 0; q < 18; ++q) noise[q] = sigma_n[q] * n01(rng);
      x = PropagateState<double>(m, x, steps[s].u, steps[s].dt, nullptr, nullptr, &noise);
      if (s + 1 == k) break;
      IntervalReading r;
      r.after_step = s;
      r.w_B = GyroMeasurement<double>(x);
      r.a_xy_B = AccelDragMeasurement<double>(x, rn.k1);
      for (int a = 0; a < 3; ++a) r.w_B[a] += rn.gyro_sigma_rad_s * n01(rng);
      for (int a = 0; a < 2; ++a) r.a_xy_B[a] += rn.accel_xy_sigma_m_s2 * n01(rng);
      readings.push_back(r);
    }
    // Linearised at a first estimate of x_i off by about an estimator's error.
    const InertialIntervalFactor f(m, steps, readings, rn, x_i.Plus(testing::RandomTangent(rng, 0.01)));
    // What the factor says of x_j given x_i: its minimiser over x_j and the information there.
    Blocks b;
    b.AddState(x_i, &manifold);
    b.AddState(f.Predict(x_i), &manifold);
    Eigen::MatrixXd H_j;
    for (int it = 0; it < 5; ++it) {
      const Eigen::MatrixXd J_j = testing::TangentJacobians(f, b)[1];
      H_j = J_j.transpose() * J_j;
      const TangentVector<double> step = -H_j.ldlt().solve(J_j.transpose() * testing::EvaluateResidual(f, b));
      b.values[1] = State::FromAmbient(b.values[1].data()).Plus(step).ToAmbient();
    }
    const TangentVector<double> e = x.Minus(State::FromAmbient(b.values[1].data()));
    nees += e.dot(H_j * e);
  }
  const double lo = Chi2Quantile(0.005, 18 * runs) / runs, hi = Chi2Quantile(0.995, 18 * runs) / runs;
  std::cout << "[measured] mean NEES of x_j given x_i and the readings: " << nees / runs << " (18 dof, 99% band " << lo
            << " .. " << hi << ")\n";
  EXPECT_GT(nees / runs, lo);
  EXPECT_LT(nees / runs, hi);
}

// MarginalCovariance (one sparse Cholesky, targets ordered last) against
// ceres::Covariance (dense SVD) on a small chain with a prior, process and readings.
// The information spans ~12 decades (tight process noise next to a loose prior), so
// two correct methods agree to ~1e-7 relative here, not to machine precision.
TEST(MarginalCovariance, MatchesCeresCovariance) {
  std::mt19937 rng(54);
  StateManifold manifold;
  const ProcessModelParams m = Params(ProcessModelKind::kDrag);
  const IntervalReadingNoise rn = TestReadingNoise();
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<AmbientVector<double>> x(4);
  State s = testing::RandomState(rng);
  TangentMatrix P0 = TangentMatrix::Identity() * 1e-2;
  for (int i = 0; i < 4; ++i) {
    x[i] = s.ToAmbient();
    problem.AddParameterBlock(x[i].data(), Ambient::kDim, &manifold);
    if (i == 0) problem.AddResidualBlock(StatePriorFactor::FromCovariance(s, P0).release(), nullptr, x[0].data());
    const std::vector<ImuStep> steps = Steps(5, 0.005);
    if (i < 3) {
      auto f = std::make_unique<InertialIntervalFactor>(m, steps, ReadingsAlong(m, steps, s, {1, 3}, 1.0, rng), rn, s);
      s = f->Predict(s);
      problem.AddResidualBlock(f.release(), nullptr, x[i].data(), x[i + 1].data());
    }
  }
  const auto P =
      MarginalCovariance(problem, {x[0].data(), x[1].data(), x[2].data(), x[3].data()}, {x[3].data(), x[1].data()});
  ASSERT_TRUE(P.has_value());
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  ceres::Covariance cov(co);
  ASSERT_TRUE(
      cov.Compute({{x[3].data(), x[3].data()}, {x[3].data(), x[1].data()}, {x[1].data(), x[1].data()}}, &problem));
  Eigen::Matrix<double, 18, 18, Eigen::RowMajor> C33, C31, C11;
  cov.GetCovarianceBlockInTangentSpace(x[3].data(), x[3].data(), C33.data());
  cov.GetCovarianceBlockInTangentSpace(x[3].data(), x[1].data(), C31.data());
  cov.GetCovarianceBlockInTangentSpace(x[1].data(), x[1].data(), C11.data());
  Eigen::MatrixXd expected(36, 36);
  expected << C33, C31, C31.transpose(), C11;
  const double rel = (*P - expected).norm() / expected.norm();
  std::cout << "[measured] MarginalCovariance vs ceres::Covariance: " << rel << " relative\n";
  EXPECT_LT(rel, 1e-6);
}

}  // namespace
}  // namespace vif
