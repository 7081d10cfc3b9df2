// Trajectory evaluation: association, alignment, ATE/RPE/NEES/coverage, JSON
// and the `vif evaluate` command. The acceptance test reproduces evo's and the
// TUM benchmark's published numbers on eval/tum_fr2_desk.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>

#include "support/test_support.h"
#include "vif/core/error.h"
#include "vif/core/so3.h"
#include "vif/eval/evaluate.h"
#include "vif/io/json.h"
#include "vif/io/trajectory_io.h"

namespace vif::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// A wiggly 3-D trajectory with varying orientation, `n` poses at `dt` s.
Trajectory MakeTrajectory(size_t n, double dt, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng));
  Trajectory t;
  for (size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) * dt;
    TrajectoryPose p;
    p.t_s = 100.0 + s;
    p.p = Eigen::Vector3d(2 * std::sin(0.5 * s) + a.x() * s, std::cos(0.3 * s) + a.y(),
                          0.5 * std::sin(0.7 * s) + a.z() * 0.1 * s);
    p.q = ExpQuat<double>(Eigen::Vector3d(0.3 * std::sin(s + b.x()), 0.2 * std::cos(0.5 * s + b.y()), 0.8 * s + b.z()));
    t.poses.push_back(p);
  }
  return t;
}

/// Applies p -> s R p + t, q -> R q to every pose.
Trajectory Transform(const Trajectory& in, double s, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Similarity3 T;
  T.scale = s;
  T.R_G_E = R;
  T.t_G_E = t;
  Trajectory out = in;
  for (auto& p : out.poses) p = T.Apply(p);
  return out;
}

Eigen::Matrix3d Yaw(double psi) { return Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

void AddPositionNoise(Trajectory* t, double sigma, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, sigma);
  for (auto& p : t->poses) p.p += Eigen::Vector3d(n(rng), n(rng), n(rng));
}

std::string ErrorOf(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& o) {
  try {
    Evaluate(gt, est, o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// --- acceptance: published numbers -----------------------------------------

TEST(RealDataEvaluate, ReproducesEvoOnTumFr2Desk) {
  VIF_REQUIRE_DATA_PATH("eval/tum_fr2_desk");
  const auto dir = test::DataDir() / "eval/tum_fr2_desk";
  const Trajectory gt = ReadTrajectory(dir / "groundtruth.txt");
  const Trajectory est = ReadTrajectory(dir / "estimate_orb.txt");
  EvaluationOptions o;
  o.alignment = AlignmentMode::kSe3;
  o.association.max_dt_s = 0.01;
  const EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_EQ(r.pairs, 2174u);
  EXPECT_NEAR(r.ate_m.rmse, 0.008119, 1e-6);
  EXPECT_NEAR(r.ate_m.mean, 0.007492, 1e-6);
  EXPECT_NEAR(r.ate_m.median, 0.007415, 1e-6);
  EXPECT_NEAR(r.ate_m.max, 0.024300, 1e-6);
  EXPECT_NEAR(r.ate_m.min, 0.000350, 1e-6);
  EXPECT_NEAR(r.ate_m.sse, 0.143305, 1e-6);
  EXPECT_EQ(r.scale, 1.0);
  // ORB tracks throughout; the 20 s of motion-capture dropouts do not count.
  EXPECT_GT(r.coverage, 0.95);
  EXPECT_LE(r.coverage, 1.0);
}

TEST(RealDataEvaluate, ReproducesTumBenchmarkGreedyAssociation) {
  VIF_REQUIRE_DATA_PATH("eval/tum_fr2_desk");
  const auto dir = test::DataDir() / "eval/tum_fr2_desk";
  const Trajectory gt = ReadTrajectory(dir / "groundtruth.txt");
  const Trajectory est = ReadTrajectory(dir / "estimate_orb.txt");
  EvaluationOptions o;
  o.alignment = AlignmentMode::kSe3;
  o.association = {AssociationMethod::kGreedyUnique, 0.02};
  const EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_EQ(r.pairs, 2223u);
  EXPECT_NEAR(r.ate_m.rmse, 0.008144, 1e-6);
  EXPECT_NEAR(r.ate_m.mean, 0.007514, 1e-6);
  EXPECT_NEAR(r.ate_m.median, 0.007432, 1e-6);
  EXPECT_NEAR(r.ate_m.max, 0.024329, 1e-6);
}

// --- association -----------------------------------------------------------

TEST(Association, NearestFollowsEvoRules) {
  const AssociationOptions o{AssociationMethod::kNearest, 0.5};
  // Estimate shorter: each estimate stamp takes its nearest ground truth;
  // |dt| == max_dt is accepted; a tie takes the earlier stamp; a ground-truth
  // stamp may be used twice.
  EXPECT_EQ(AssociateStamps({0, 1, 2, 3}, {0.5, 0.75, 10}, o), (std::vector<PosePair>{{0, 0}, {1, 1}}));
  EXPECT_EQ(AssociateStamps({0, 1, 2}, {0.0, 0.25}, o), (std::vector<PosePair>{{0, 0}, {0, 1}}));
  // Ground truth shorter: ground truth stamps take the nearest estimate.
  EXPECT_EQ(AssociateStamps({0, 1}, {0.0, 0.125, 0.25, 1.125}, o), (std::vector<PosePair>{{0, 0}, {1, 3}}));
  // Equal lengths: the estimate is the one iterated.
  EXPECT_EQ(AssociateStamps({0, 0.25}, {0.125, 5}, o), (std::vector<PosePair>{{0, 0}}));
  // Nothing within reach, empty inputs.
  EXPECT_TRUE(AssociateStamps({0, 1}, {3, 4}, o).empty());
  EXPECT_TRUE(AssociateStamps({}, {3, 4}, o).empty());
  EXPECT_TRUE(AssociateStamps({0, 1}, {}, o).empty());
  EXPECT_THROW(AssociateStamps({0}, {0}, {AssociationMethod::kNearest, 0.0}), InputError);
  EXPECT_THROW(AssociateStamps({0}, {0}, {AssociationMethod::kNearest, -1}), InputError);
}

TEST(Association, GreedyIsOneToOneClosestFirstAndStrict) {
  const AssociationOptions o{AssociationMethod::kGreedyUnique, 0.5};
  // One-to-one: est 0.25 would like gt 0 too, but est 0 got it first (|dt| 0).
  EXPECT_EQ(AssociateStamps({0, 1, 2}, {0.0, 0.25}, o), (std::vector<PosePair>{{0, 0}}));
  // |dt| == max_dt is rejected.
  EXPECT_TRUE(AssociateStamps({0}, {0.5}, o).empty());
  // Closest pair first: gt 1 takes est 1 (|dt| 0), so gt 0.75 falls back to est 0.4375.
  EXPECT_EQ(AssociateStamps({0.75, 1}, {0.4375, 1}, o), (std::vector<PosePair>{{0, 0}, {1, 1}}));
  // Ties in |dt|: the earlier ground-truth stamp wins.
  EXPECT_EQ(AssociateStamps({0, 0.5}, {0.25}, o), (std::vector<PosePair>{{0, 0}}));
  EXPECT_TRUE(AssociateStamps({}, {0.25}, o).empty());
}

// --- alignment -------------------------------------------------------------

TEST(Alignment, Sim3RecoversAKnownTransformExactly) {
  const Trajectory gt = MakeTrajectory(300, 0.1, 1);
  const Eigen::Matrix3d R = ExpMat<double>(Eigen::Vector3d(0.4, -1.1, 2.0));
  const Eigen::Vector3d t(3, -7, 0.5);
  const double s = 0.37;
  // est = T^-1(gt): p_E = R^T (p_G - t) / s.
  const Trajectory est = Transform(gt, 1.0 / s, R.transpose(), -R.transpose() * t / s);
  EvaluationOptions o;
  o.alignment = AlignmentMode::kSim3;
  const EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_EQ(r.pairs, 300u);
  EXPECT_NEAR(r.scale, s, 1e-12);
  EXPECT_LT((r.transform.R_G_E - R).norm(), 1e-12);
  EXPECT_LT((r.transform.t_G_E - t).norm(), 1e-11);
  EXPECT_LT(r.ate_m.max, 1e-11);
  EXPECT_LT(r.rotation_deg.max, 1e-8);
  // se3 cannot fix the scale, but reports the sim3 scale beside its ATE.
  o.alignment = AlignmentMode::kSe3;
  const EvaluationResult se3 = Evaluate(gt, est, o);
  EXPECT_GT(se3.ate_m.rmse, 0.1);
  EXPECT_EQ(se3.scale, 1.0);
  ASSERT_TRUE(se3.sim3_scale.has_value());
  EXPECT_NEAR(*se3.sim3_scale, s, 1e-12);
  EXPECT_NEAR(ToJson(se3).at("sim3_scale").get<double>(), s, 1e-12);
}

TEST(Alignment, Se3MatchesUmeyamaOnNoisyData) {
  const Trajectory gt = MakeTrajectory(200, 0.1, 2);
  const Eigen::Matrix3d R = ExpMat<double>(Eigen::Vector3d(-0.3, 0.2, 1.0));
  Trajectory est = Transform(gt, 1.0, R, Eigen::Vector3d(1, 2, 3));
  AddPositionNoise(&est, 0.01, 3);
  EvaluationOptions o;
  o.alignment = AlignmentMode::kSe3;
  const EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_LT((r.transform.R_G_E - R.transpose()).norm(), 0.01);
  // Optimal: any other rotation gives a larger sum of squares.
  for (int k = 0; k < 3; ++k) {
    Similarity3 other = r.transform;
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    d[k] = 1e-3;
    other.R_G_E = r.transform.R_G_E * ExpMat<double>(d);
    Eigen::Matrix3Xd pe(3, gt.poses.size()), pg(3, gt.poses.size());
    for (size_t i = 0; i < gt.poses.size(); ++i) {
      pe.col(static_cast<Eigen::Index>(i)) = est.poses[i].p;
      pg.col(static_cast<Eigen::Index>(i)) = gt.poses[i].p;
    }
    // The best translation for this rotation is the centroid difference.
    other.t_G_E = pg.rowwise().mean() - other.R_G_E * pe.rowwise().mean();
    double sse = 0;
    for (size_t i = 0; i < gt.poses.size(); ++i) sse += (other.Apply(est.poses[i].p) - gt.poses[i].p).squaredNorm();
    EXPECT_GT(sse, r.ate_m.sse) << k;
  }
}

TEST(Alignment, PosYawRecoversYawAndTranslationAndIsInvariant) {
  const Trajectory gt = MakeTrajectory(250, 0.1, 4);
  const Eigen::Vector3d t(-2, 5, 1.5);
  const double psi = 2.5;
  const Trajectory est = Transform(gt, 1.0, Yaw(psi), t);
  EvaluationOptions o;  // posyaw is the default
  ASSERT_EQ(o.alignment, AlignmentMode::kPosYaw);
  o.rpe_lengths_m = {1.0};
  EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_LT((r.transform.R_G_E - Yaw(-psi)).norm(), 1e-12);
  EXPECT_LT((r.transform.t_G_E + Yaw(-psi) * t).norm(), 1e-12);
  EXPECT_LT(r.ate_m.max, 1e-12);
  EXPECT_LT(r.rotation_deg.max, 1e-9);
  EXPECT_EQ(r.scale, 1.0);

  // With noise, metrics do not depend on a further yaw + translation of the estimate.
  Trajectory noisy = est;
  AddPositionNoise(&noisy, 0.02, 5);
  const EvaluationResult a = Evaluate(gt, noisy, o);
  const EvaluationResult b = Evaluate(gt, Transform(noisy, 1.0, Yaw(-1.2), Eigen::Vector3d(10, -3, 7)), o);
  EXPECT_GT(a.ate_m.rmse, 0.01);
  EXPECT_NEAR(a.ate_m.rmse, b.ate_m.rmse, 1e-12);
  EXPECT_NEAR(a.ate_m.max, b.ate_m.max, 1e-12);
  EXPECT_NEAR(a.rotation_deg.rmse, b.rotation_deg.rmse, 1e-9);
  EXPECT_NEAR(a.rpe[0].translation_m.rmse, b.rpe[0].translation_m.rmse, 1e-12);
  // ... but a roll is not absorbed.
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_GT(Evaluate(gt, Transform(noisy, 1.0, roll, Eigen::Vector3d::Zero()), o).ate_m.rmse, a.ate_m.rmse + 0.05);
}

TEST(Alignment, NoneKeepsTheEstimateAndParsesModes) {
  const Trajectory gt = MakeTrajectory(50, 0.1, 6);
  const Trajectory est = Transform(gt, 1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.1, 0, 0));
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  const EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_NEAR(r.ate_m.rmse, 0.1, 1e-12);
  EXPECT_NEAR(r.ate_m.min, 0.1, 1e-12);
  EXPECT_NEAR(r.ate_m.std, 0.0, 1e-12);
  EXPECT_NEAR(r.ate_m.sse, 50 * 0.01, 1e-12);
  EXPECT_LT((r.rms_xyz_m - Eigen::Vector3d(0.1, 0, 0)).norm(), 1e-12);
  EXPECT_TRUE(r.transform.R_G_E.isIdentity());
  for (const char* m : {"none", "se3", "sim3", "posyaw"}) EXPECT_EQ(ToString(*ParseAlignmentMode(m)), m);
  EXPECT_FALSE(ParseAlignmentMode("SE3").has_value());
}

TEST(Alignment, TooFewPairsAndDegenerateInputAreClearErrors) {
  const Trajectory gt = MakeTrajectory(10, 0.1, 7);
  Trajectory est = gt;
  est.poses.resize(2);
  EvaluationOptions o;
  o.alignment = AlignmentMode::kSe3;
  o.est_name = "est.txt";
  EXPECT_NE(ErrorOf(gt, est, o)
                .find("est.txt: only 2 pose(s) associated with ground truth; se3 "
                      "alignment needs at least 3"),
            std::string::npos);
}

TEST(Alignment, PositionsThatDoNotFixTheTransformAreRefused) {
  // A standing estimate 1 cm off a standing ground truth: sim3 gave scale 0 and ATE 0.
  Trajectory gt = MakeTrajectory(200, 0.05, 8);
  for (auto& p : gt.poses) p.p = Eigen::Vector3d(0.3, -1.7, 0.9);
  Trajectory still = gt;
  for (auto& p : still.poses) p.p += Eigen::Vector3d(0.01, 0, 0);
  EvaluationOptions o;
  o.est_name = "est.txt";
  for (AlignmentMode m : {AlignmentMode::kSim3, AlignmentMode::kSe3, AlignmentMode::kPosYaw}) {
    o.alignment = m;
    EXPECT_NE(ErrorOf(gt, still, o).find("est.txt: " + ToString(m) + " alignment is degenerate"), std::string::npos)
        << ToString(m);
  }
  o.alignment = AlignmentMode::kNone;
  EXPECT_NEAR(Evaluate(gt, still, o).ate_m.rmse, 0.01, 1e-12);

  // Two poses 0.5 mm apart with posyaw: the yaw came from noise (151 degrees off).
  const Trajectory moving = MakeTrajectory(2, 0.0005, 9);
  Trajectory yawed = Transform(moving, 1.0, Yaw(2.6), Eigen::Vector3d(0.2, 0, 0));
  AddPositionNoise(&yawed, 0.001, 10);
  o.alignment = AlignmentMode::kPosYaw;
  EXPECT_NE(ErrorOf(moving, yawed, o).find("horizontal plane"), std::string::npos);

  // A straight line leaves the rotation about it free: se3 and sim3 refuse, posyaw fixes it.
  Trajectory line = MakeTrajectory(100, 0.1, 11);
  for (size_t i = 0; i < line.poses.size(); ++i)
    line.poses[i].p = Eigen::Vector3d(0.1, 0.05, 0.01) * static_cast<double>(i);
  o.alignment = AlignmentMode::kSe3;
  EXPECT_NE(ErrorOf(line, line, o).find("off their main axis"), std::string::npos);
  o.alignment = AlignmentMode::kPosYaw;
  EXPECT_LT(Evaluate(line, line, o).ate_m.max, 1e-9);
}

TEST(Metrics, PositionsTooLargeToEvaluateAreRefusedByPose) {
  const Trajectory gt = MakeTrajectory(50, 0.1, 12);
  Trajectory est = gt;
  est.poses[7].p.x() = 1e300;  // finite, but its square is not
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  o.est_name = "est.txt";
  const std::string e = ErrorOf(gt, est, o);
  EXPECT_NE(e.find("est.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("pose 8"), std::string::npos) << e;
}

// --- metrics ---------------------------------------------------------------

TEST(Metrics, StatsOfKnownValues) {
  const ErrorStats s = ComputeErrorStats({3, 1, 4, 2});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.sse, 30);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 4);
  EXPECT_EQ(ComputeErrorStats({5, 1, 3}).median, 3);
  EXPECT_TRUE(std::isnan(ComputeErrorStats({}).rmse));
}

TEST(Metrics, RpeOfAConstantVelocityDrift) {
  // Straight line along x at 1 m/s, 8 Hz (exact binary steps of 0.125 m), and
  // an estimate drifting 0.01 m/s sideways: over d metres the error is 0.01 d.
  Trajectory gt, est;
  const size_t n = 400;
  for (size_t k = 0; k < n; ++k) {
    TrajectoryPose p;
    p.t_s = 0.125 * static_cast<double>(k);
    p.p = Eigen::Vector3d(p.t_s, 0, 0);
    gt.poses.push_back(p);
    p.p.y() += 0.01 * p.t_s;
    est.poses.push_back(p);
  }
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  o.rpe_lengths_m = {1, 2, 0.5, 1000};
  const EvaluationResult r = Evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 4u);
  const size_t steps[] = {8, 16, 4};
  for (int k = 0; k < 3; ++k) {
    const auto& s = r.rpe[static_cast<size_t>(k)];
    EXPECT_EQ(s.translation_m.count, n - steps[k]) << s.length_m;
    EXPECT_NEAR(s.translation_m.rmse, 0.01 * s.length_m, 1e-12) << s.length_m;
    EXPECT_NEAR(s.translation_m.max, 0.01 * s.length_m, 1e-12) << s.length_m;
    EXPECT_NEAR(s.translation_m.min, 0.01 * s.length_m, 1e-12) << s.length_m;
    EXPECT_NEAR(s.rotation_deg.max, 0.0, 1e-12);
  }
  EXPECT_EQ(r.rpe[3].translation_m.count, 0u);  // longer than the trajectory

  // A constant yaw-rate drift of 0.02 rad/s shows as 0.02 rad per metre (1 s).
  for (auto& p : est.poses) {
    p.p = Eigen::Vector3d(p.t_s, 0, 0);
    p.q = Eigen::Quaterniond(Eigen::AngleAxisd(0.02 * p.t_s, Eigen::Vector3d::UnitZ()));
  }
  o.rpe_lengths_m = {1};
  const EvaluationResult rr = Evaluate(gt, est, o);
  EXPECT_NEAR(rr.rpe[0].rotation_deg.rmse, 0.02 * 180 / kPi, 1e-9);
  EXPECT_NEAR(rr.rpe[0].rotation_deg.min, 0.02 * 180 / kPi, 1e-9);
}

TEST(Metrics, BadRpeLengthsAreRejected) {
  const Trajectory gt = MakeTrajectory(20, 0.1, 8);
  EvaluationOptions o;
  o.rpe_lengths_m = {1, 1.0};
  EXPECT_THROW(Evaluate(gt, gt, o), InputError);
  o.rpe_lengths_m = {-1};
  EXPECT_THROW(Evaluate(gt, gt, o), InputError);
}

TEST(Metrics, CoverageCountsOnlyCoveredTime) {
  Trajectory gt, est;
  for (int k = 0; k <= 100; ++k) {
    TrajectoryPose p;
    p.t_s = 0.1 * k;
    p.p = Eigen::Vector3d(std::cos(p.t_s), std::sin(p.t_s), 0.1 * p.t_s);
    gt.poses.push_back(p);
    // estimates for [2, 4] s and [6, 8] s only
    if ((p.t_s > 1.95 && p.t_s < 4.05) || (p.t_s > 5.95 && p.t_s < 8.05)) est.poses.push_back(p);
  }
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  EvaluationResult r = Evaluate(gt, est, o);
  EXPECT_EQ(r.pairs, 42u);
  EXPECT_NEAR(r.coverage, 0.4, 1e-9);
  o.coverage_max_gap_s = 5;  // the 2 s gap now counts as covered
  r = Evaluate(gt, est, o);
  EXPECT_NEAR(r.coverage, 0.6, 1e-9);
}

TEST(Metrics, CoverageIgnoresGroundTruthGaps) {
  Trajectory gt, est;
  for (int k = 0; k <= 100; ++k) {
    TrajectoryPose p;
    p.t_s = 0.1 * k;
    p.p = Eigen::Vector3d(std::cos(p.t_s), std::sin(p.t_s), 0.1 * p.t_s);
    if (p.t_s < 4.05 || p.t_s > 5.95) gt.poses.push_back(p);  // no ground truth in (4, 6) s
    est.poses.push_back(p);                                   // estimates everywhere
  }
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  EXPECT_NEAR(Evaluate(gt, est, o).coverage, 1.0, 1e-9);
  est.poses.resize(41);  // estimates for [0, 4] s only: half of the observed 8 s
  EXPECT_NEAR(Evaluate(gt, est, o).coverage, 0.5, 1e-9);
}

TEST(Metrics, NeesOfACorrectCovarianceAveragesItsDimension) {
  const size_t n = 4000;
  const Trajectory gt = MakeTrajectory(n, 0.05, 9);
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Identity() * 0.02;
  A(0, 3) = 0.01;
  A(2, 1) = -0.015;
  A(5, 0) = 0.005;
  A(4, 4) = 0.005;
  const Eigen::Matrix<double, 6, 6> P = A * A.transpose();
  std::mt19937_64 rng(10);
  std::normal_distribution<double> nd(0, 1);
  Trajectory est = gt;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix<double, 6, 1> z;
    for (int k = 0; k < 6; ++k) z[k] = nd(rng);
    const Eigen::Matrix<double, 6, 1> d = A * z;  // d ~ N(0, P) = truth ⊟ estimate
    est.poses[i].p = gt.poses[i].p - d.head<3>();
    est.poses[i].q = gt.poses[i].q * ExpQuat<double>(Eigen::Vector3d(-d.tail<3>()));
    est.covariances.push_back(P);
  }
  EvaluationOptions o;
  o.alignment = AlignmentMode::kNone;
  const EvaluationResult r = Evaluate(gt, est, o);
  ASSERT_TRUE(r.nees.has_value());
  EXPECT_EQ(r.nees->count, n);
  EXPECT_EQ(r.nees->skipped, 0u);
  // Standard deviation of the mean: sqrt(2k/n) = 0.055 (k=6), 0.039 (k=3).
  EXPECT_NEAR(r.nees->pose_mean, 6.0, 0.25);
  EXPECT_NEAR(r.nees->position_mean, 3.0, 0.18);
  EXPECT_NEAR(r.nees->rotation_mean, 3.0, 0.18);
  // An overconfident covariance shows up.
  for (auto& c : est.covariances) c = P * 0.25;
  EXPECT_NEAR(Evaluate(gt, est, o).nees->pose_mean, 24.0, 1.0);
  // Not positive definite: skipped and counted. Wrong count: refused.
  est.covariances[3].setZero();
  EXPECT_EQ(Evaluate(gt, est, o).nees->skipped, 1u);
  est.covariances.pop_back();
  EXPECT_THROW(Evaluate(gt, est, o), InputError);
  est.covariances.clear();
  EXPECT_FALSE(Evaluate(gt, est, o).nees.has_value());
}

TEST(Metrics, NoPairsIsAClearError) {
  const Trajectory gt = MakeTrajectory(20, 0.1, 11);
  Trajectory est = gt;
  for (auto& p : est.poses) p.t_s -= 100;
  EvaluationOptions o;
  o.gt_name = "gt.txt";
  o.est_name = "est.txt";
  const std::string e = ErrorOf(gt, est, o);
  EXPECT_NE(e.find("est.txt: no estimate pose is within 0.01 s of a pose of gt.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("same time base"), std::string::npos) << e;
}

// --- JSON ------------------------------------------------------------------

TEST(EvaluateJson, HasTheContractKeys) {
  const Trajectory gt = MakeTrajectory(100, 0.1, 12);
  Trajectory est = gt;
  AddPositionNoise(&est, 0.01, 13);
  EvaluationOptions o;
  o.rpe_lengths_m = {1, 0.5, 1e6};
  const EvaluationResult r = Evaluate(gt, est, o);
  const json::Value j = ToJson(r);
  const char* keys[] = {"pairs",     "coverage",     "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
                        "rms_xyz_m", "rot_rmse_deg", "scale",      "sim3_scale", "rpe"};
  for (size_t k = 0; k < 10; ++k) {
    ASSERT_LT(k, j.size());
    EXPECT_EQ(std::next(j.begin(), k).key(), keys[k]);
  }
  EXPECT_EQ(j.at("pairs").get<int64_t>(), 100);
  EXPECT_EQ(j.at("ate_rmse_m").get<double>(), r.ate_m.rmse);
  EXPECT_EQ(j.at("rms_xyz_m").size(), 3u);
  EXPECT_EQ(j.at("rms_xyz_m").at(2).get<double>(), r.rms_xyz_m.z());
  EXPECT_EQ(j.at("scale").get<double>(), 1.0);
  const json::Value& rpe = j.at("rpe");
  ASSERT_EQ(rpe.size(), 3u);
  EXPECT_EQ(std::next(rpe.begin(), 0).key(), "1");
  EXPECT_EQ(std::next(rpe.begin(), 1).key(), "0.5");
  EXPECT_EQ(std::next(rpe.begin(), 2).key(), "1000000");
  for (const char* k : {"rmse", "mean", "median", "max", "count"}) EXPECT_TRUE(rpe.at("1").contains(k)) << k;
  EXPECT_EQ(rpe.at("1").at("count").get<int64_t>(), static_cast<int64_t>(r.rpe[0].translation_m.count));
  EXPECT_TRUE(rpe.at("1000000").at("rmse").is_null());  // no segment that long: null, never NaN
  EXPECT_TRUE(j.at("nees").is_null());
  const std::string text = json::Dump(j);
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(json::Parse(text), j);
}

// --- CLI -------------------------------------------------------------------

class EvaluateCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const Trajectory gt = MakeTrajectory(200, 0.05, 14);
    Trajectory est = Transform(gt, 1.0, Yaw(0.3), Eigen::Vector3d(1, 2, 0));
    AddPositionNoise(&est, 0.005, 15);
    WriteTrajectoryTum(gt, dir_ / "gt.tum");
    WriteTrajectoryTum(est, dir_ / "est.tum");
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  test::TempDir dir_;
};

TEST_F(EvaluateCli, PrintsTableAndWritesJson) {
  const auto r = test::RunVif("evaluate --gt " + Path("gt.tum") + " --est " + Path("est.tum") +
                              " --rpe-lengths 0.5,1 --json " + Path("m.json"));
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_NE(r.output.find("200 pairs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("posyaw"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("ATE (m)"), std::string::npos) << r.output;
  const json::Value j = json::ReadFile(dir_ / "m.json");
  EXPECT_EQ(j.at("pairs").get<int64_t>(), 200);
  EXPECT_LT(j.at("ate_rmse_m").get<double>(), 0.02);
  EXPECT_TRUE(j.at("rpe").contains("0.5"));
  EXPECT_EQ(j.at("alignment").get<std::string>(), "posyaw");
  // Deterministic: the same run gives the same bytes.
  const std::string first = test::ReadFile(dir_ / "m.json");
  ASSERT_EQ(test::RunVif("evaluate --gt " + Path("gt.tum") + " --est " + Path("est.tum") +
                         " --rpe-lengths 0.5,1 --json " + Path("m.json"))
                .exit_status,
            0);
  EXPECT_EQ(test::ReadFile(dir_ / "m.json"), first);
}

TEST_F(EvaluateCli, HelpHasExamples) {
  const auto r = test::RunVif("evaluate --help");
  EXPECT_EQ(r.exit_status, 0);
  EXPECT_NE(r.output.find("Examples:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--rpe-lengths"), std::string::npos) << r.output;
}

TEST_F(EvaluateCli, BadFlagsExitWithUsage) {
  const std::string files = " --gt " + Path("gt.tum") + " --est " + Path("est.tum");
  const struct {
    std::string args, message;
  } cases[] = {
      {"evaluate --est " + Path("est.tum"), "missing required flag '--gt'"},
      {"evaluate" + files + " --align se4", "flag '--align' wants none, se3, sim3 or posyaw, got 'se4'"},
      {"evaluate" + files + " --max-dt -1", "flag '--max-dt' wants a positive number"},
      {"evaluate" + files + " --max-dt abc", "flag '--max-dt' wants a number"},
      {"evaluate" + files + " --rpe-lengths 1,x", "flag '--rpe-lengths' wants positive lengths"},
      {"evaluate" + files + " --rpe-lengths 1,1", "lists 1 twice"},
      {"evaluate" + files + " --association best", "flag '--association' wants nearest or greedy"},
      {"evaluate" + files + " --bogus", "unknown flag '--bogus'"},
  };
  for (const auto& c : cases) {
    const auto r = test::RunVif(c.args);
    EXPECT_EQ(r.exit_status, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
  }
}

TEST_F(EvaluateCli, BadFilesExitWithInputError) {
  test::WriteFile(dir_ / "broken.tum", "# header\n0 0 0 0 0 0 0 1\n1 0 0 zz 0 0 0 1\n");
  auto r = test::RunVif("evaluate --gt " + Path("gt.tum") + " --est " + Path("broken.tum"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find(Path("broken.tum") + ":3: column 4 (tz) is not a number: 'zz'"), std::string::npos)
      << r.output;

  r = test::RunVif("evaluate --gt " + Path("absent.tum") + " --est " + Path("est.tum"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find(Path("absent.tum") + ": file not found"), std::string::npos) << r.output;

  r = test::RunVif("evaluate --gt " + Path("gt.tum") + " --est /dev/null");
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("/dev/null: not a regular file"), std::string::npos) << r.output;

  test::WriteFile(dir_ / "late.tum", "5000 0 0 0 0 0 0 1\n5001 0 0 0 0 0 0 1\n5002 1 0 0 0 0 0 1\n");
  r = test::RunVif("evaluate --gt " + Path("gt.tum") + " --est " + Path("late.tum"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("no estimate pose is within 0.01 s"), std::string::npos) << r.output;

  r = test::RunVif("evaluate --gt " + Path("gt.tum") + " --est " + Path("est.tum") + " --json " +
                   Path("no/such/dir/m.json"));
  EXPECT_EQ(r.exit_status, 1) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;
}

TEST(RealDataEvaluateCli, TumFr2DeskSe3) {
  VIF_REQUIRE_DATA_PATH("eval/tum_fr2_desk");
  const auto dir = test::DataDir() / "eval/tum_fr2_desk";
  test::TempDir tmp;
  const auto r = test::RunVif("evaluate --gt " + (dir / "groundtruth.txt").string() + " --est " +
                              (dir / "estimate_orb.txt").string() + " --align se3 --max-dt 0.01 --json " +
                              (tmp / "m.json").string());
  ASSERT_EQ(r.exit_status, 0) << r.output;
  EXPECT_NE(r.output.find("2174 pairs"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("rmse 0.008119"), std::string::npos) << r.output;
  const json::Value j = json::ReadFile(tmp / "m.json");
  EXPECT_EQ(j.at("pairs").get<int64_t>(), 2174);
  EXPECT_NEAR(j.at("ate_rmse_m").get<double>(), 0.008119, 1e-6);
}

}  // namespace
}  // namespace vif::eval
