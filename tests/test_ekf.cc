// The reference EKF: exactness of its deferred covariance bookkeeping, accuracy on
// the simulated aggressive flight, inertial-only drift, consistency (NEES) over
// seeds, determinism, and every degraded condition of the issue.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "ekf_test_util.h"
#include "vif/core/chi2.h"
#include "vif/core/imu_models.h"
#include "vif/core/zero_velocity.h"
#include "vif/testing/nees.h"

namespace vif {
namespace {

using test::ComputeErrors;
using test::RunEkf;
using test::SimulateFlight;

// A plain full-state EKF on the same models (dense P, dense F), for checking the
// filter's deferred cross terms: vehicle + Euclidean landmarks, inertial steps and
// zero-velocity updates.
struct DenseReferenceEkf {
  State x;
  std::vector<Eigen::Vector3d> X;
  Eigen::MatrixXd P;

  void Propagate(const ProcessModelParams& m, const BodyImu<double>& u, double dt) {
    ProcessJacobian F, G;
    x = PropagateState<double>(m, x, u, dt, &F, &G);
    const int n = static_cast<int>(P.rows());
    Eigen::MatrixXd Ff = Eigen::MatrixXd::Identity(n, n);
    Ff.topLeftCorner<18, 18>() = F;
    Eigen::MatrixXd Qf = Eigen::MatrixXd::Zero(n, n);
    Qf.topLeftCorner<18, 18>() = ProcessNoiseCovariance(m, dt, G);
    P = Ff * P * Ff.transpose() + Qf;
  }
  void UpdateImu(const Config& c, const BodyImu<double>& u) {
    Eigen::Matrix<double, 3, 18> Hg;
    Eigen::Matrix<double, 2, 18> Ha;
    Eigen::VectorXd nu(5);
    nu.head<3>() = u.w_B - GyroMeasurement<double>(x, &Hg);
    nu.tail<2>() = u.a_B.head<2>() - AccelDragMeasurement<double>(x, c.model.k1, &Ha);
    Eigen::MatrixXd H(5, 18);
    H << Hg, Ha;
    const double sg = c.imu.gyro_noise_density * std::sqrt(c.imu.rate_hz);
    Eigen::VectorXd r(5);
    r << sg * sg, sg * sg, sg * sg, c.model.accel_xy_sigma * c.model.accel_xy_sigma,
        c.model.accel_xy_sigma * c.model.accel_xy_sigma;
    Update(nu, H, r);
  }
  void UpdateStandstill(double sigma_v) {
    Eigen::Matrix<double, 3, 18> H;
    const Eigen::VectorXd nu = -ZeroVelocityMeasurement<double>(x, &H);
    Update(nu, H, Eigen::Vector3d::Constant(sigma_v * sigma_v));
  }
  // A measurement of the vehicle state: innovation, H (rows x 18), noise variances.
  void Update(const Eigen::VectorXd& nu, const Eigen::MatrixXd& H_vehicle, const Eigen::VectorXd& r) {
    const int n = static_cast<int>(P.rows());
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nu.size(), n);
    H.leftCols(18) = H_vehicle;
    const Eigen::MatrixXd S = H * P * H.transpose() + Eigen::MatrixXd(r.asDiagonal());
    const Eigen::MatrixXd K = P * H.transpose() * S.inverse();
    const Eigen::VectorXd dx = K * nu;
    x = x.Plus(dx.head<18>());
    for (size_t i = 0; i < X.size(); ++i) X[i] += dx.segment<3>(18 + 3 * i);
    P = P - K * S * K.transpose();
    Eigen::MatrixXd Gamma = Eigen::MatrixXd::Identity(n, n);
    Gamma.block<3, 3>(Tangent::kTheta, Tangent::kTheta) =
        RightJacobian<double>(Eigen::Vector3d(dx.segment<3>(Tangent::kTheta)));
    P = Gamma * P * Gamma.transpose();
  }
};

TEST(Ekf, DeferredCrossTermsEqualTheDenseFullStateFilter) {
  const sim::Simulation s = SimulateFlight(4.0, 3);
  Config c = s.config;
  Ekf ekf(c);
  const StateEstimate init = InitialEstimate(s.log, c, true);
  ekf.Initialize(init.t_ns, init.x, init.P);
  for (int i = 0; i < 8; ++i)
    ekf.AddEuclideanFeature(1000 + i, s.log.landmarks[i * 7].p_W, 0.01 * Eigen::Matrix3d::Identity());
  // Correlate vehicle and landmarks with one vision update on the landmarks' true pixels.
  std::vector<FeatureObservation> obs;
  const auto g0 = sim::InterpolateGroundTruth(s.log.ground_truth, init.t_ns);
  const sim::CameraPose pose0 = sim::CameraPoseOf(c.camera, g0->p_W_I, g0->q_W_I * c.imu.q_B_I.conjugate());
  for (const auto& f : ekf.features()) {
    const Eigen::Vector3d h = pose0.q_W_C.conjugate() * (f.param.head<3>() - pose0.p_W_C);
    Eigen::Vector2d uv;
    if (Project<double>(c.camera.intrinsics, h, &uv)) obs.push_back({f.id, uv + Eigen::Vector2d(0.7, -0.4)});
  }
  c.ekf.ransac = false;
  ekf.UpdateFrame(init.t_ns, obs);
  ASSERT_GT(ekf.features().size(), 0u);

  DenseReferenceEkf ref;
  ref.x = ekf.Current().x;
  for (const auto& f : ekf.features()) ref.X.push_back(f.param.head<3>());
  ref.P = ekf.FullCovariance();
  ASSERT_GT((ref.P.topRightCorner(18, ref.P.cols() - 18)).norm(), 1e-6) << "no cross terms to test";

  const ProcessModelParams m = ProcessModelParams::FromConfig(c);
  const Eigen::Matrix3d R_B_I = c.imu.q_B_I.toRotationMatrix();
  size_t i = 0;
  while (s.log.imu[i].t_ns < init.t_ns) ++i;
  for (int k = 0; k < 35; ++k, ++i) {
    BodyImu<double> u, un;
    u.w_B = R_B_I * s.log.imu[i].w_I;
    u.a_B = R_B_I * s.log.imu[i].a_I;
    un.w_B = R_B_I * s.log.imu[i + 1].w_I;
    un.a_B = R_B_I * s.log.imu[i + 1].a_I;
    const double dt = (s.log.imu[i + 1].t_ns - s.log.imu[i].t_ns) * 1e-9;
    ekf.Propagate(u, dt);
    ekf.UpdateImu(un);
    ref.Propagate(m, u, dt);
    ref.UpdateImu(c, un);
    if (k % 7 == 6) {  // zero-velocity updates go the same deferred way
      ekf.UpdateStandstill(0.01);
      ref.UpdateStandstill(0.01);
    }
  }
  const Eigen::MatrixXd P = ekf.FullCovariance();
  // Tolerance: the two orders of floating-point operations differ; 1e-9 relative.
  EXPECT_LT((P - ref.P).norm(), 1e-9 * ref.P.norm());
  EXPECT_LT(ekf.Current().x.Minus(ref.x).norm(), 1e-9);
  for (size_t f = 0; f < ref.X.size(); ++f) EXPECT_LT((ekf.features()[f].param.head<3>() - ref.X[f]).norm(), 1e-10);
}

TEST(Ekf, AccurateOnTheAggressiveFlight) {
  const sim::Simulation s = SimulateFlight(30.0, 1);
  const RunResult r = RunEkf(s, s.config);
  const test::Errors e = ComputeErrors(r, s.log, s.config);
  ASSERT_TRUE(e.finite);
  ASSERT_GT(r.frames.size(), 150u);
  for (int a = 0; a < 3; ++a) EXPECT_LT(e.rms_p[a], 0.05) << "axis " << a;
  std::cout << "30 s drag EKF RMS x/y/z: " << e.rms_p.transpose() << " m\n";
}

TEST(Ekf, StrapdownAblationRunsAndIsReported) {
  const sim::Simulation s = SimulateFlight(20.0, 1);
  Config c = s.config;
  c.model.kind = ProcessModelKind::kStrapdown;
  const RunResult r = RunEkf(s, c);
  const test::Errors e = ComputeErrors(r, s.log, c);
  ASSERT_TRUE(e.finite);
  EXPECT_LT(e.rms_p.norm(), 1.0);
  std::cout << "20 s strapdown EKF RMS x/y/z: " << e.rms_p.transpose() << " m\n";
}

TEST(Ekf, VisionOffKeepsRollPitchAndVelocityDriftFree) {
  const sim::Simulation s = SimulateFlight(60.0, 2);
  const RunResult r = RunEkf(s, s.config, /*vision=*/false);
  ASSERT_GT(r.frames.size(), 100u);
  // Velocity error RMS per 10 s window: bounded, and no growth trend.
  std::vector<double> window_rms(6, 0.0);
  std::vector<int> count(6, 0);
  double max_tilt = 0, tilt_ss = 0;
  int n_tilt = 0, prior_frames = 0;
  const int64_t t0 = r.frames.front().t_ns;
  for (const auto& f : r.frames) {
    const State x = testing::TrueState(s.log, s.config, f.t_ns);
    const int w = std::min(5, static_cast<int>((f.t_ns - t0) * 1e-9 / 10.0));
    window_rms[w] += (f.x.v_B - x.v_B).squaredNorm();
    ++count[w];
    // Roll and pitch error: the angle between the true and the estimated direction of
    // gravity in B. (The angle between the body z axes in W would also count the yaw
    // error, times the sine of the tilt, and yaw is unobservable without vision.)
    const double tilt =
        std::acos(std::clamp(
            (f.x.q_W_B.conjugate() * Eigen::Vector3d::UnitZ()).dot(x.q_W_B.conjugate() * Eigen::Vector3d::UnitZ()),
            -1.0, 1.0)) *
        180 / M_PI;
    tilt_ss += tilt * tilt;
    ++n_tilt;
    // The bound applies once the filter has overcome its 2 deg roll/pitch prior (its own
    // 1-sigma tilt under 1 deg): before that, an error of 1 deg is what it should have.
    const Eigen::Matrix3d R = f.x.q_W_B.toRotationMatrix();
    const Eigen::Matrix3d P_W = R * f.P.block<3, 3>(Tangent::kTheta, Tangent::kTheta) * R.transpose();
    if (std::sqrt(0.5 * P_W.topLeftCorner<2, 2>().trace()) * 180 / M_PI > 1.0) {
      ++prior_frames;
      continue;
    }
    max_tilt = std::max(max_tilt, tilt);
  }
  const double rms_tilt = std::sqrt(tilt_ss / n_tilt);
  for (int w = 0; w < 6; ++w) window_rms[w] = std::sqrt(window_rms[w] / count[w]);
  const double first_half = (window_rms[0] + window_rms[1] + window_rms[2]) / 3;
  const double second_half = (window_rms[3] + window_rms[4] + window_rms[5]) / 3;
  // The acceptance: roll and pitch within 1 deg over the 60 s flight (up to ~280 deg/s).
  EXPECT_LT(rms_tilt, 1.0) << "roll/pitch error RMS (deg)";
  EXPECT_LT(max_tilt, 1.0) << "roll/pitch error max (deg)";
  EXPECT_LE(prior_frames, 2) << "frames before the prior is overcome";
  EXPECT_LT(*std::max_element(window_rms.begin(), window_rms.end()), 0.5) << "body velocity RMS (m/s)";
  EXPECT_LT(second_half, 1.5 * first_half + 0.02) << "velocity error grows";
  std::cout << "no-vision: tilt RMS " << rms_tilt << " max " << max_tilt << " deg (after " << prior_frames
            << " frame(s) of the prior); body-velocity RMS per 10 s:";
  for (double v : window_rms) std::cout << " " << v;
  std::cout << "\n";
}

TEST(Ekf, MeanNeesOverSeededMonteCarloRunsLiesInTheChiSquareBand) {
  // Mean NEES over 20 seeds of a 15 s flight, averaged over the frames after 2 s. The
  // flight starts with ~1.8 s of hover (no parallax): an inverse-depth prior that admits
  // ρ ≤ 0 within 1σ (min depth 0.3 m, σ_ρ = 1.42 /m) let the first updates push features
  // to infinity instead of correcting the velocity drawn from the prior (position NEES
  // ~21); min depth 0.8 m fixed it.
  const testing::MonteCarloNees m = testing::MeanNeesOverSeeds(
      20, {"ardrone_sim.yaml", 15.0, 1}, 2.0, [](const Config& c) { return std::make_unique<Ekf>(c); });
  std::cout << m.Report("EKF");
  EXPECT_GT(m.position, m.Band(3).first);
  EXPECT_LT(m.position, m.Band(3).second);
  EXPECT_GT(m.attitude, m.Band(3).first);
  EXPECT_LT(m.attitude, m.Band(3).second);
  EXPECT_GT(m.vehicle, m.Band(15).first);
  EXPECT_LT(m.vehicle, m.Band(15).second);
}

TEST(Ekf, DeterministicForTheSameInputAndSeed) {
  const sim::Simulation s = SimulateFlight(8.0, 4);
  const RunResult a = RunEkf(s, s.config);
  const RunResult b = RunEkf(s, s.config);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(a.frames[i].x.ToAmbient(), b.frames[i].x.ToAmbient());
    EXPECT_EQ(a.frames[i].P, b.frames[i].P);
  }
}

TEST(Ekf, CovarianceStaysSymmetricPositiveDefiniteOverALongRun) {
  const sim::Simulation s = SimulateFlight(60.0, 5);
  Ekf ekf(s.config);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(ekf, s.log, s.config, ro);
  const Eigen::MatrixXd P = ekf.FullCovariance();
  EXPECT_EQ((P - P.transpose()).norm(), 0.0);
  // A feature initialised in the last image has an exactly singular direction (its anchor
  // is the current camera centre), so the full matrix is PSD to round-off; the vehicle
  // block must be strictly positive definite.
  const double lambda_max = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().maxCoeff();
  EXPECT_GT(ekf.MinEigenvalue(), -1e-12 * lambda_max);
  EXPECT_EQ(ekf.covariance_repairs(), 0);
  for (const auto& f : r.frames) {
    const Eigen::SelfAdjointEigenSolver<TangentMatrix> es(f.P, Eigen::EigenvaluesOnly);
    ASSERT_GT(es.eigenvalues().minCoeff(), 0.0) << "at t = " << f.t_ns;
  }
}

// ---- Degraded runs: the cases every estimator shares are in test_degraded.cc; this
// one looks into the EKF's state. ----

class EkfDegraded : public ::testing::Test {
 protected:
  void SetUp() override { sim_ = SimulateFlight(20.0, 6); }
  static bool AllFinite(const RunResult& r) {
    for (const auto& f : r.frames)
      if (!f.x.ToAmbient().allFinite() || !f.P.allFinite()) return false;
    return true;
  }
  sim::Simulation sim_;
};

TEST_F(EkfDegraded, FeatureSeenOnceIsInitialisedThenDeleted) {
  FlightLog log = sim_.log;
  // Every frame sees a brand-new feature once, and features are scarce.
  Config c = sim_.config;
  int64_t next_id = 1'000'000;
  for (auto& f : log.features) {
    if (f.observations.size() > 6) f.observations.resize(6);
    f.observations.push_back({next_id++, Eigen::Vector2d(160, 120)});
  }
  Ekf ekf(c);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(ekf, log, c, ro);
  EXPECT_TRUE(AllFinite(r));
  int deleted = 0;
  for (const auto& rep : r.reports) deleted += rep.deleted;
  EXPECT_GT(deleted, 10);
  // Seen-once features leave after N failed association attempts; the few still in the
  // state are the recent ones (a feature predicted outside the image is not an attempt).
  int seen_once_in_state = 0;
  for (const auto& f : ekf.features()) seen_once_in_state += f.id >= 1'000'000 ? 1 : 0;
  EXPECT_LE(seen_once_in_state, c.features.max_in_state / 2);
}

TEST(EkfPureRotation, HoverWhileYawingStaysFinite) {
  // A hand-built log: hovering still at 1.5 m while yawing at 0.8 rad/s.
  Config c = test::SimConfig(10.0, 1);
  c.imu.q_B_I = Eigen::Quaterniond::Identity();
  FlightLog log;
  std::mt19937_64 rng(3);
  const sim::Box room{Eigen::Vector3d(-2, -2, 0), Eigen::Vector3d(2, 2, 3)};
  log.landmarks = sim::GenerateLandmarks(room, 3.0, rng);
  const double wz = 0.8, g = c.model.gravity;
  for (int i = 0; i <= 2000; ++i) {
    const int64_t t = i * 5'000'000LL;
    ImuSample s;
    s.t_ns = t;
    s.w_I = {0, 0, wz};
    s.a_I = {0, 0, g};
    log.imu.push_back(s);
    GroundTruthState gt;
    gt.t_ns = t;
    gt.p_W_I = {0, 0, 1.5};
    gt.q_W_I = Eigen::AngleAxisd(wz * t * 1e-9, Eigen::Vector3d::UnitZ());
    log.ground_truth.push_back(gt);
    if (i % 29 == 0 && i > 0) {
      const sim::CameraPose pose = sim::CameraPoseOf(c.camera, gt.p_W_I, gt.q_W_I);
      log.features.push_back(sim::ObserveLandmarks(c.camera, c.sim, pose, log.landmarks, t, rng));
    }
  }
  Ekf ekf(c);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(ekf, log, c, ro);
  ASSERT_GT(r.frames.size(), 50u);
  for (const auto& f : r.frames) {
    ASSERT_TRUE(f.x.ToAmbient().allFinite());
    EXPECT_LT((f.x.p_W_B - Eigen::Vector3d(0, 0, 1.5)).norm(), 0.2);
  }
}

// A feature whose observed parallax runs against the camera's motion is pulled to a
// negative inverse depth (a point behind its anchor). It is deleted, not kept: such
// points predict reversed parallax and turn the velocity estimate around.
TEST(EkfFeatureDepth, InverseDepthFeaturePulledBelowZeroIsDeleted) {
  const Config c = test::SimConfig(10.0, 1);
  Ekf ekf(c);
  State x0;
  x0.p_W_B = {0, 0, 1.5};
  const Eigen::Matrix3d R_B_C = c.camera.q_B_C.normalized().toRotationMatrix();
  x0.v_B = R_B_C.col(0);  // 1 m/s across the optical axis
  TangentMatrix P0 = TangentMatrix::Identity() * 1e-6;
  ekf.Initialize(0, x0, P0);
  const CameraIntrinsics& k = c.camera.intrinsics;
  const Eigen::Vector2d uv0(k.cx + 20.0, k.cy + 10.0);
  ekf.UpdateFrame(0, {{7, uv0}});
  ASSERT_EQ(ekf.features().size(), 1u);
  ASSERT_GT(ekf.features()[0].param[5], 0.0);

  BodyImu<double> u;
  u.a_B = {0, 0, c.model.gravity};
  for (int i = 0; i < 10; ++i) ekf.Propagate(u, 0.005);
  const std::vector<FeaturePrediction> pred = ekf.PredictFeatures();
  ASSERT_EQ(pred.size(), 1u);
  const Eigen::Vector2d parallax = pred[0].uv - uv0;
  ASSERT_GT(parallax.norm(), 2.0);
  // Seen with half that parallax the other way (2.5 parallaxes of innovation, inside the
  // χ² gate): only a negative inverse depth explains it.
  const FrameReport report = ekf.UpdateFrame(50'000'000, {{7, uv0 - 0.5 * parallax}});
  EXPECT_TRUE(report.vision_update);
  EXPECT_EQ(report.deleted, 1);
  for (const auto& f : ekf.features()) {
    if (f.kind == FeatureKind::kInverseDepth) {
      EXPECT_GT(f.param[5], 0.0) << "feature " << f.id;
    }
  }
  int64_t behind_anchor = -1;
  for (const auto& [name, count] : ekf.Counters())
    if (name == "features_behind_anchor") behind_anchor = count;
  EXPECT_EQ(behind_anchor, 1);
}

// Images whose observations no hypothesis explains, features.max_failed_associations in a
// row: the map is dropped as a whole and a new one is initialised from the last image,
// including the features initialised during the run of refused images.
TEST(EkfFeatureDepth, MapIsReinitialisedAfterConsecutiveAllOutlierImages) {
  const Config c = test::SimConfig(10.0, 1);
  Ekf ekf(c);
  State x0;
  x0.p_W_B = {0, 0, 1.5};
  TangentMatrix P0 = TangentMatrix::Identity() * 1e-6;
  P0.block<3, 3>(Tangent::kV, Tangent::kV) = Eigen::Matrix3d::Identity();  // 1 m/s
  ekf.Initialize(0, x0, P0);
  const CameraIntrinsics& k = c.camera.intrinsics;
  std::vector<FeatureObservation> obs;
  for (int i = 0; i < 10; ++i)
    obs.push_back({i, Eigen::Vector2d(k.cx + 25.0 * (i % 5 - 2), k.cy + 30.0 * (i / 5 - 0.5))});
  ekf.UpdateFrame(0, obs);
  ASSERT_EQ(ekf.features().size(), 10u);
  BodyImu<double> u;
  u.a_B = {0, 0, c.model.gravity};
  int64_t t_ns = 0;
  int64_t next_id = 100;
  const int n = c.features.max_failed_associations;
  for (int image = 1; image <= n; ++image) {
    for (int s = 0; s < 100; ++s) ekf.Propagate(u, 0.005);
    t_ns += 500'000'000;
    // Every feature in the state seen at a scattered offset, and two new features.
    std::vector<FeatureObservation> scattered;
    for (const auto& f : ekf.features()) {
      const double j = static_cast<double>(f.id % 10 + image);
      scattered.push_back({f.id, obs[f.id % 10].uv + Eigen::Vector2d((f.id % 2 ? 1 : -1) * (12.0 + 9.0 * j),
                                                                     (f.id % 3 - 1) * (15.0 + 7.0 * j))});
    }
    for (int m = 0; m < 2; ++m) scattered.push_back({next_id++, Eigen::Vector2d(k.cx - 100.0 + 50 * m, k.cy + 80.0)});
    const FrameReport report = ekf.UpdateFrame(t_ns, scattered);
    ASSERT_TRUE(report.all_outliers) << "image " << image;
  }
  ASSERT_FALSE(ekf.features().empty());
  for (const auto& f : ekf.features()) EXPECT_EQ(f.added_ns, t_ns) << "feature " << f.id;
  int64_t resets = -1;
  for (const auto& [name, count] : ekf.Counters())
    if (name == "feature_resets") resets = count;
  EXPECT_EQ(resets, 1);
}

}  // namespace
}  // namespace vif
