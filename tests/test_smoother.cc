// The smoother: equivalence with the EKF in the filter-equivalent configuration,
// accuracy of the sliding window, and the window approaching the full batch.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <optional>
#include <set>
#include <tuple>

#include "ekf_test_util.h"
#include "vif/smoother/smoother.h"
#include "vif/testing/nees.h"
#include "vif/testing/numerical_derivative.h"

namespace vif {
namespace {

using test::SimulateFlight;

struct Pair {
  RunResult ekf, smoother;
};

Pair RunBoth(const sim::Simulation& s, Config c, bool vision,
             const std::function<void(Estimator&)>& after_init = nullptr, double duration = 0) {
  EkfOptions eo;
  eo.vision = vision;
  Ekf ekf(c, eo);
  SmootherOptions so;
  so.filter_equivalent = true;
  so.vision = vision;
  Smoother sm(c, so);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  ro.after_initialize = after_init;
  if (duration > 0) ro.duration_s = duration;
  Pair p;
  p.ekf = RunEstimator(ekf, s.log, c, ro);
  p.smoother = RunEstimator(sm, s.log, c, ro);
  return p;
}

// Largest relative difference of state (tangent, against the covariance scale) and
// covariance over all frames.
void ExpectEquivalent(const Pair& p, double tol, const std::string& what, size_t frames = SIZE_MAX) {
  ASSERT_EQ(p.ekf.frames.size(), p.smoother.frames.size());
  frames = std::min(frames, p.ekf.frames.size());
  ASSERT_GT(frames, 5u);
  double worst_x = 0, worst_P = 0;
  for (size_t i = 0; i < frames; ++i) {
    const StateEstimate& a = p.ekf.frames[i];
    const StateEstimate& b = p.smoother.frames[i];
    ASSERT_EQ(a.t_ns, b.t_ns);
    const TangentVector<double> d = b.x.Minus(a.x);
    for (int k = 0; k < 18; ++k) worst_x = std::max(worst_x, std::abs(d[k]) / std::sqrt(a.P(k, k)));
    worst_P = std::max(worst_P, (b.P - a.P).norm() / a.P.norm());
  }
  std::cout << what << ": worst state difference " << worst_x << " σ, covariance " << worst_P << " relative\n";
  EXPECT_LT(worst_x, tol) << what;
  EXPECT_LT(worst_P, tol) << what;
}

TEST(SmootherEquivalence, InertialAndDragOnlyMatchesTheEkfExactly) {
  const sim::Simulation s = SimulateFlight(3.0, 11);
  // Tolerance 1e-8 relative (state in units of its σ; covariance in Frobenius norm).
  ExpectEquivalent(RunBoth(s, s.config, /*vision=*/false), 1e-8, "inertial + drag");
}

// Zero-velocity updates while the flight's initial 1.5 s rest lasts (off in the
// simulator's config, whose flight starts hovering): 11 updates, each on the node the
// IMU reading at that stamp has just updated. Measured: 2.6e-11 σ and 2.0e-11 relative
// covariance with σ_z = 0.01 m/s (1.8e-6 and 9e-7 when the smoother solved the second
// update against a prior still linearised before the first: the rotation Jacobian of
// the two steps composed, not the EKF's two resets). Tolerance 1e-8.
TEST(SmootherEquivalence, ZeroVelocityUpdatesAtRestMatchTheEkf) {
  const sim::Simulation s = SimulateFlight(3.0, 11);
  Config c = s.config;
  c.init.standstill_zero_velocity = true;
  c.init.standstill_sigma_v = 0.01;
  const Pair p = RunBoth(s, c, /*vision=*/false);
  ASSERT_GT(p.ekf.events.size(), 0u);
  EXPECT_EQ(p.ekf.events.front().kind, "standstill");
  ExpectEquivalent(p, 1e-8, "zero-velocity updates");
}

TEST(SmootherEquivalence, KnownEuclideanLandmarksAgreeWithTheEkf) {
  const sim::Simulation s = SimulateFlight(3.0, 12);
  Config c = s.config;
  c.features.min_tracked = 0;                    // only the known landmarks, never new features
  c.features.max_failed_associations = 1 << 30;  // the EKF must not delete unseen landmarks
  c.ekf.ransac = false;
  c.ekf.chi2_probability = 1 - 1e-12;  // both gate alike (nothing, in effect)
  c.smoother.vision_gate_probability = c.ekf.chi2_probability;
  c.smoother.imu_gate_probability = c.ekf.chi2_probability;
  const Eigen::Matrix3d P_X = 1e-4 * Eigen::Matrix3d::Identity();
  const auto add = [&](Estimator& e) {
    // The landmarks of the first image, so the test stays small.
    std::set<int64_t> first;
    for (const auto& o : s.log.features.front().observations) first.insert(o.id);
    for (const auto& l : s.log.landmarks) {
      if (!first.count(l.id)) continue;
      if (auto* ekf = dynamic_cast<Ekf*>(&e)) ekf->AddEuclideanFeature(l.id, l.p_W, P_X);
      if (auto* sm = dynamic_cast<Smoother*>(&e)) sm->AddEuclideanLandmark(l.id, l.p_W, P_X);
    }
  };
  // Tolerance 1e-8 relative (measured 1.1e-10 σ, 2.1e-11 covariance): exact, because the
  // filter-equivalent smoother keeps each vision Jacobian at the predicted state and takes
  // the image's update from the values the reading at that stamp left, as the EKF does.
  ExpectEquivalent(RunBoth(s, c, true, add), 1e-8, "known Euclidean landmarks");
}

// Inverse-depth features, initialised undelayed by both. Formulation difference: the
// EKF's anchor is exactly the camera centre at first sight (a deterministic function
// of the state), the smoother's is a parameter tied to it by a residual of σ_anchor.
// Measured over the images where both keep the same features: 6.8e-8 σ and 2.2e-7
// relative covariance at σ_anchor 1e-6 m (3.2e-5 σ, 2.0e-6 when the smoother solved an
// image's new features in the same step as its tracked ones, from the pre-update node).
// What remains is the anchor parameter: the spring grows as σ_anchor² (2.8e-6 σ at 1e-5 m,
// 2.8e-4 at 1e-4), the round-off of its 1/σ_anchor² information in the joint Cholesky as
// 1/σ_anchor² (5e-5 relative covariance at 1e-7 m); 1e-6 m is about where the two meet.
// Tolerance 1e-6. Aligned for the test: no gating, no RANSAC, no Euclidean conversion
// (the smoother keeps inverse depth), one failed match deletes.
TEST(SmootherEquivalence, InverseDepthFeaturesAgreeWithTheEkfUpToTheAnchorStiffness) {
  const sim::Simulation s = SimulateFlight(3.0, 13);
  Config c = s.config;
  c.features.max_failed_associations = 1;
  c.features.convert_to_euclidean = false;
  c.ekf.ransac = false;
  c.ekf.chi2_probability = 1 - 1e-12;
  EkfOptions eo;
  Ekf ekf(c, eo);
  SmootherOptions so;
  so.filter_equivalent = true;
  so.sigma_anchor_m = 1e-6;
  Smoother sm(c, so);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  Pair p;
  p.ekf = RunEstimator(ekf, s.log, c, ro);
  p.smoother = RunEstimator(sm, s.log, c, ro);
  // Compared up to the first image where the two keep different features (the EKF
  // counts a failed match only for a feature predicted inside the image).
  size_t same = 0;
  while (same < p.ekf.reports.size()) {
    const auto& a = p.ekf.reports[same];
    const auto& b = p.smoother.reports[same];
    if (a.initialised != b.initialised || a.inliers != b.inliers || a.in_state != b.in_state) break;
    ++same;
  }
  std::cout << "inverse-depth features: same feature bookkeeping for " << same << " of " << p.ekf.reports.size()
            << " images\n";
  ASSERT_GE(same, 10u);
  ExpectEquivalent(p, 1e-6, "inverse-depth features", same);
}

// RMS position difference between two runs' frame estimates (same stamps).
double RmsPositionDifference(const RunResult& a, const RunResult& b) {
  EXPECT_EQ(a.frames.size(), b.frames.size());
  double sum = 0;
  for (size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_EQ(a.frames[i].t_ns, b.frames[i].t_ns);
    sum += (a.frames[i].x.p_W_B - b.frames[i].x.p_W_B).squaredNorm();
  }
  return std::sqrt(sum / std::max<size_t>(1, a.frames.size()));
}

// One run of a smoother with `c` from ground truth: its result and its counters.
std::pair<RunResult, SmootherCounters> RunFromTruth(const sim::Simulation& s, const Config& c,
                                                    const SmootherOptions& so = {}) {
  Smoother sm(c, so);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  RunResult r = RunEstimator(sm, s.log, c, ro);
  return {std::move(r), sm.counters()};
}

// As the window grows, the fixed-lag smoother's output approaches the full batch; a
// window longer than the log never marginalises and is the batch up to its stopping rule.
TEST(Smoother, GrowingWindowApproachesTheFullBatch) {
  const sim::Simulation s = SimulateFlight(4.0, 1);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  SmootherOptions bo;
  bo.batch = true;
  Smoother batch(s.config, bo);
  const RunResult b = RunEstimator(batch, s.log, s.config, ro);
  std::vector<double> diff;
  for (const int w : {3, 8, 40}) {
    Config c = s.config;
    c.smoother.window_frames = w;
    Smoother sm(c);
    diff.push_back(RmsPositionDifference(RunEstimator(sm, s.log, c, ro), b));
    std::cout << "window " << w << " frames: RMS position difference to the batch " << diff.back() << " m\n";
  }
  EXPECT_GT(diff[0], diff[1]);
  EXPECT_GT(diff[1], diff[2]);
  EXPECT_LT(diff[2], 1e-3);
}

TEST(Smoother, SlidingWindowIsAccurateOnTheAggressiveFlight) {
  const sim::Simulation s = SimulateFlight(12.0, 1);
  Smoother sm(s.config);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const RunResult r = RunEstimator(sm, s.log, s.config, ro);
  const test::Errors e = test::ComputeErrors(r, s.log, s.config);
  ASSERT_TRUE(e.finite);
  for (int a = 0; a < 3; ++a) EXPECT_LT(e.rms_p[a], 0.05) << "axis " << a;
  std::cout << "12 s sliding-window RMS x/y/z: " << e.rms_p.transpose() << " m; nodes marginalised "
            << sm.counters().nodes_marginalized << "\n";
  EXPECT_GT(sm.counters().nodes_marginalized, 0);
}

// Lost features kept in the window's state (smoother.keep_lost_features) are matched
// again when the 4x4 m room's walls come back into view: the window then needs fewer new
// features and its error falls below the one that marginalises them with their last frame.
// Measured on this 30 s flight (seed 1, known associations): kept, RMS position 3.6 mm,
// 61 lost features matched again, 54 features initialised; marginalised, 5.1 mm and 119.
TEST(Smoother, KeptLostFeaturesAreMatchedAgainWhenTheyReturn) {
  const sim::Simulation s = SimulateFlight(30.0, 1);
  const auto run = [&](bool keep) {
    Config c = s.config;
    c.smoother.keep_lost_features = keep;
    // The EKF's 10 tracked features: fewer tracked, more lost (at the window's default
    // 20: 25 matched again, 2.4 against 2.9 mm).
    c.smoother.min_tracked = 10;
    const auto [r, counters] = RunFromTruth(s, c);
    const test::Errors e = test::ComputeErrors(r, s.log, s.config);
    EXPECT_TRUE(e.finite);
    int64_t initialised = 0;
    for (const FrameReport& f : r.reports) initialised += f.initialised;
    return std::make_tuple(e.rms_p.norm(), counters, initialised);
  };
  const auto [rms_kept, kept, init_kept] = run(true);
  const auto [rms_lost, lost, init_lost] = run(false);
  std::cout << "[ measured ] kept: RMS position " << rms_kept << " m, " << kept.lost_features_rematched
            << " lost features matched again, " << init_kept << " features initialised; marginalised with "
            << "their last frame: " << rms_lost << " m, " << init_lost << " initialised\n";
  EXPECT_EQ(lost.lost_features_rematched, 0);
  EXPECT_GT(kept.lost_features_rematched, 30);
  EXPECT_LT(init_kept, init_lost);
  EXPECT_LT(rms_kept, 0.85 * rms_lost);
}

// The window's own feature cap (smoother.max_features) holds more lost features than the
// EKF's features.max_in_state: fewer are evicted to make room, more come back into view
// and are matched again. The state never holds more than the cap. On this simulated
// flight that buys no accuracy; on semi-real V1_01 a larger map does
// (test_estimators_realdata). Measured on this 20 s flight (seed 1, 10 tracked features):
// cap 30 (the EKF's), RMS position 4.1 mm, 14 evicted, 37 matched again; cap 60, 4.4 mm,
// none evicted, 52 matched again, at most 46 in the state.
TEST(Smoother, TheWindowsFeatureCapKeepsMoreLostFeatures) {
  const sim::Simulation s = SimulateFlight(20.0, 1);
  const auto run = [&](int max_features) {
    Config c = s.config;
    c.smoother.min_tracked = 10;
    c.smoother.max_features = max_features;
    const auto [r, counters] = RunFromTruth(s, c);
    const test::Errors e = test::ComputeErrors(r, s.log, s.config);
    EXPECT_TRUE(e.finite);
    int64_t evicted = 0;
    int most = 0;
    for (const FrameReport& f : r.reports) {
      evicted += f.evicted;
      most = std::max(most, f.in_state);
    }
    std::cout << "[ measured ] cap " << (max_features == 0 ? c.features.max_in_state : max_features)
              << ": RMS position " << e.rms_p.norm() << " m, " << evicted << " evicted, "
              << counters.lost_features_rematched << " matched again, at most " << most << " in the state\n";
    return std::make_tuple(e.rms_p.norm(), evicted, counters.lost_features_rematched, most);
  };
  const auto [rms_30, evicted_30, rematched_30, most_30] = run(0);
  const auto [rms_60, evicted_60, rematched_60, most_60] = run(60);
  EXPECT_LE(most_30, s.config.features.max_in_state);
  EXPECT_LE(most_60, 60);
  EXPECT_GT(most_60, s.config.features.max_in_state);
  EXPECT_LT(evicted_60, evicted_30);
  EXPECT_GT(rematched_60, rematched_30);
  EXPECT_LT(rms_60, 1.25 * rms_30);
}

// The full batch joins the features of a track that came back after its feature had left
// the window into its first Euclidean point (smoother.batch_join_tracks), so the track's
// later observations close the loop to it. The window wants 20 tracked features (its
// default), so it evicts lost features to make room and some of them come back. Measured on this
// 30 s flight (seed 1): 11 features joined, RMS position 1.99 mm against 2.03 mm apart;
// on V1_01 the batch's ATE goes from 0.038 to 0.031 m (test_estimators_realdata).
TEST(Smoother, BatchJoinsTheFeaturesOfReturningTracks) {
  const sim::Simulation s = SimulateFlight(30.0, 1);
  const auto run = [&](bool join) {
    Config c = s.config;
    c.smoother.batch_join_tracks = join;
    SmootherOptions so;
    so.batch = true;
    const auto [r, counters] = RunFromTruth(s, c, so);
    const test::Errors e = test::ComputeErrors(r, s.log, s.config);
    EXPECT_TRUE(e.finite);
    return std::make_pair(e.rms_p.norm(), counters.features_joined);
  };
  const auto [rms_joined, joined] = run(true);
  const auto [rms_apart, apart] = run(false);
  std::cout << "[ measured ] " << joined << " features joined: RMS position " << rms_joined
            << " m; left apart: " << rms_apart << " m\n";
  EXPECT_EQ(apart, 0);
  EXPECT_GT(joined, 5);
  EXPECT_LT(rms_joined, rms_apart);
}

// Keyframes (smoother.keyframes): a frame that is neither a keyframe nor recent is dropped,
// its vision residuals with it and its IMU intervals joined. Every image still has its
// fixed-lag estimate, in time order, and the full batch keeps the dropped frames' original
// factors. On this 30 s flight at 7 Hz (seed 1) the frames move fast, so only the start's
// hover frames are dropped, and the window loses by it. Measured: RMS position 3.7 mm with
// keyframes against 2.4 mm consecutive, 16 of 206 frames dropped; the batches 2.3 and 2.0 mm
// (the window kept other features with keyframes, and its gate refused others).
TEST(Smoother, KeyframeWindowDropsFramesAndKeepsEveryOutput) {
  const sim::Simulation s = SimulateFlight(30.0, 1);
  Config kf = s.config;
  kf.smoother.keyframes = true;
  const auto [r_kf, n_kf] = RunFromTruth(s, kf);
  const auto [r_all, n_all] = RunFromTruth(s, s.config);
  ASSERT_EQ(r_kf.frames.size(), r_all.frames.size());
  for (size_t i = 1; i < r_kf.frames.size(); ++i) ASSERT_LT(r_kf.frames[i - 1].t_ns, r_kf.frames[i].t_ns);
  const test::Errors e_kf = test::ComputeErrors(r_kf, s.log, s.config);
  const test::Errors e_all = test::ComputeErrors(r_all, s.log, s.config);
  ASSERT_TRUE(e_kf.finite);
  std::cout << "[ measured ] keyframes: RMS position " << e_kf.rms_p.norm() << " m, " << n_kf.frames_dropped << " of "
            << r_kf.frames.size() << " frames dropped (" << n_kf.observations_dropped
            << " observations); consecutive: " << e_all.rms_p.norm() << " m\n";
  EXPECT_EQ(n_all.frames_dropped, 0);
  EXPECT_GE(n_kf.frames_dropped, 10);
  EXPECT_GT(n_kf.observations_dropped, 10 * n_kf.frames_dropped);
  EXPECT_LT(e_kf.rms_p.norm(), 2.0 * e_all.rms_p.norm());
  SmootherOptions bo;
  bo.batch = true;
  const auto [b_kf, bn_kf] = RunFromTruth(s, kf, bo);
  const auto [b_all, bn_all] = RunFromTruth(s, s.config, bo);
  const test::Errors eb_kf = test::ComputeErrors(b_kf, s.log, s.config);
  const test::Errors eb_all = test::ComputeErrors(b_all, s.log, s.config);
  std::cout << "[ measured ] batch with keyframes: RMS position " << eb_kf.rms_p.norm() << " m, without "
            << eb_all.rms_p.norm() << " m\n";
  EXPECT_GT(bn_kf.frames_dropped, 0);
  EXPECT_EQ(b_kf.frames.size(), b_all.frames.size());
  EXPECT_LT(eb_kf.rms_p.norm(), 1.25 * eb_all.rms_p.norm());
}

// A settled inverse-depth feature becomes a Euclidean point by a change of variables at
// the current values, y -> (x0, X_W), with the free anchor x0 marginalised: the window's
// estimates and covariances stay those of the run that keeps inverse depth, up to the
// second-order terms of the priors now linear in X_W instead of y. Solved to convergence,
// so the comparison is not one of two early stops. Measured: worst 0.064 sigma and 0.5 %
// of the covariance; with the anchor's Jacobian left out of the change of variables,
// 1.3 sigma and 93 % (at the default stopping rule the correct conversion gives 0.20 sigma).
TEST(Smoother, ConvertingSettledFeaturesKeepsTheEstimate) {
  const sim::Simulation s = SimulateFlight(10.0, 3);
  const auto run = [&](bool convert) {
    Config c = s.config;
    c.features.convert_to_euclidean = convert;
    // Only converted features can be kept when lost; the run that keeps inverse depth
    // would marginalise them instead, a different estimator.
    c.smoother.keep_lost_features = false;
    // Measured at 10 tracked features; at the window's default 20, 35 are converted and
    // the worst difference is 0.29 sigma (covariance 0.8 %): more second-order terms.
    c.smoother.min_tracked = 10;
    c.smoother.max_iterations = 50;
    c.smoother.function_tolerance = 1e-12;
    return RunFromTruth(s, c);
  };
  const auto [kept, kept_counters] = run(false);
  const auto [converted, converted_counters] = run(true);
  EXPECT_EQ(kept_counters.features_converted, 0);
  EXPECT_GT(converted_counters.features_converted, 20);
  ASSERT_EQ(kept.frames.size(), converted.frames.size());
  double worst_x = 0, worst_P = 0;
  for (size_t i = 0; i < kept.frames.size(); ++i) {
    const StateEstimate& a = kept.frames[i];
    const StateEstimate& b = converted.frames[i];
    ASSERT_EQ(a.t_ns, b.t_ns);
    ASSERT_TRUE(b.x.ToAmbient().allFinite() && b.P.allFinite());
    const TangentVector<double> d = b.x.Minus(a.x);
    for (int k = 0; k < 18; ++k) worst_x = std::max(worst_x, std::abs(d[k]) / std::sqrt(a.P(k, k)));
    worst_P = std::max(worst_P, (b.P - a.P).norm() / a.P.norm());
  }
  std::cout << "[ measured ] " << converted_counters.features_converted
            << " features converted: worst state difference to inverse depth throughout " << worst_x
            << " sigma, covariance " << worst_P << " relative\n";
  EXPECT_LT(worst_x, 0.15);
  EXPECT_LT(worst_P, 0.02);
}

// Gross outliers in known associations: every fifth re-observation of a feature moved by
// 25 px. The χ² gate against the predicted pixel and S refuses those of features in the
// window, and the window stays within 3 cm; with the gate off they get in.
TEST(Smoother, VisionGateRefusesOutliersInKnownAssociations) {
  const sim::Simulation s = SimulateFlight(8.0, 2);
  FlightLog log = s.log;
  int moved = 0;
  std::set<int64_t> seen;
  for (auto& f : log.features)
    for (auto& o : f.observations) {
      if (seen.insert(o.id).second) continue;  // a first sight initialises the feature
      if (++moved % 5 == 0) o.uv += Eigen::Vector2d(25.0, -25.0);
    }
  RunOptions ro;
  ro.init_from_ground_truth = true;
  const auto run = [&](double gate_probability) {
    Config c = s.config;
    c.smoother.vision_gate_probability = gate_probability;
    Smoother sm(c);
    const RunResult r = RunEstimator(sm, log, c, ro);
    int rejected = 0, used = 0;
    for (const auto& rep : r.reports) {
      rejected += rep.rejected_gate;
      used += rep.inliers;
    }
    return std::make_tuple(test::ComputeErrors(r, log, c), rejected, used);
  };
  const auto [gated, rejected, used] = run(0.999);
  const auto [open, rejected_open, used_open] = run(1.0);
  std::cout << "[ measured ] 1 in 5 re-observations moved 25 px: gate on: " << rejected << " refused, " << used
            << " used, RMS x/y/z " << gated.rms_p.transpose() << " m; gate off: " << used_open << " used, RMS "
            << open.rms_p.transpose() << " m\n";
  ASSERT_TRUE(gated.finite);
  EXPECT_EQ(rejected_open, 0);
  // Moved re-observations of features that had already left the window come back as
  // new features (not gated), so fewer than moved / 5 are refused (measured 232 of 434).
  EXPECT_GT(rejected, 150);
  EXPECT_LE(rejected, moved / 5);
  for (int a = 0; a < 3; ++a) EXPECT_LT(gated.rms_p[a], 0.03) << "axis " << a;
  EXPECT_LT(10 * gated.rms_p.norm(), open.rms_p.norm());  // measured 0.02 against 0.8 m
}

// Both outputs over the EKF's Monte-Carlo runs: the newest state's marginal as it was
// made (the measure) and the fixed-lag one (each frame as it leaves the window,
// with its marginal covariance then). Measured, newest / fixed-lag: position 2.84 / 2.89
// (band 2.02-4.16), attitude 3.14 / 2.82, vehicle 14.40 / 14.03 (band 12.7-17.5), with
// lost features kept and 20 tracked (2.77 / 2.85, 2.69 / 2.31, 14.06 / 13.67 before). With
// the drag taken at the step's start velocity (half a step late) the fixed-lag attitude
// was 1.91 and its b_a block 4.97: a smoother that marginalised nothing measured the
// same, so it was the model, not the window.
TEST(Smoother, MeanNeesOverSeededMonteCarloRuns) {
  for (const testing::NeesOutput output : {testing::NeesOutput::kOnline, testing::NeesOutput::kFrames}) {
    const testing::MonteCarloNees m = testing::MeanNeesOverSeeds(
        20, {"ardrone_sim.yaml", 15.0, 1}, 2.0, [](const Config& c) { return std::make_unique<Smoother>(c); }, output);
    const std::string which = output == testing::NeesOutput::kOnline ? "smoother newest" : "smoother fixed-lag";
    std::cout << m.Report(which);
    EXPECT_GT(m.position, m.Band(3).first) << which;
    EXPECT_LT(m.position, m.Band(3).second) << which;
    EXPECT_GT(m.vehicle, m.Band(15).first) << which;
    EXPECT_LT(m.vehicle, m.Band(15).second) << which;
    EXPECT_GT(m.attitude, m.Band(3).first) << which;
    EXPECT_LT(m.attitude, m.Band(3).second) << which;
    EXPECT_GT(m.pose, m.Band(6).first) << which;
    EXPECT_LT(m.pose, m.Band(6).second) << which;
  }
}

// States every 5 IMU samples over the same Monte-Carlo draws (seeds 1-4, 6 s). The
// startup solves run to convergence (smoother.startup_*): with the ordinary 10-iteration
// cap, seeds 2 and 4 diverged from their drawn initial errors (position NEES 650 and 47
// over 15 s), because the tight integration noise between close states makes the start
// converge slowly and the half-converged estimate became the first prior.
TEST(Smoother, StatesBetweenFramesConvergeFromThePriorDraws) {
  const testing::MonteCarloNees m =
      testing::MeanNeesOverSeeds(4, {"ardrone_sim.yaml", 6.0, 1}, 2.0, [](const Config& c0) {
        Config c = c0;
        c.smoother.state_stride = 5;
        c.smoother.linear_solver = ceres::SPARSE_NORMAL_CHOLESKY;
        return std::make_unique<Smoother>(c);
      });
  std::cout << m.Report("smoother, state_stride 5");
  EXPECT_LT(m.position, m.Band(3).second);
  EXPECT_LT(m.vehicle, m.Band(15).second);
}

// IMU-rate states with the dense Schur solver work, but slowly: the run says so in its
// warnings (summary.json), and the defaults give none.
TEST(Smoother, WarnsOfTheDenseSolverAtImuRateStates) {
  Config c;
  EXPECT_TRUE(Smoother(c).ConfigWarnings().empty());
  c.smoother.state_stride = 1;
  c.smoother.linear_solver = ceres::DENSE_SCHUR;
  const std::vector<std::string> w = Smoother(c).ConfigWarnings();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("smoother.linear_solver DENSE_SCHUR with state_stride 1"), std::string::npos) << w[0];
  c.smoother.linear_solver = ceres::SPARSE_NORMAL_CHOLESKY;
  EXPECT_TRUE(Smoother(c).ConfigWarnings().empty());
  const sim::Simulation s = SimulateFlight(2.5, 1);
  Config slow = s.config;
  slow.smoother.state_stride = 1;
  Smoother sm(slow);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  ro.duration_s = 0.5;
  const RunResult r = RunEstimator(sm, s.log, slow, ro);
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(),
                          [](const std::string& x) { return x.find("DENSE_SCHUR") != std::string::npos; }));
}

// Same input, same output, bit for bit: single-threaded solves, no wall-time cap,
// for the window (fixed-lag and online outputs, covariances) and the batch.
TEST(Smoother, DeterministicForTheSameInput) {
  const sim::Simulation s = SimulateFlight(6.0, 4);
  RunOptions ro;
  ro.init_from_ground_truth = true;
  for (const bool batch : {false, true}) {
    SmootherOptions so;
    so.batch = batch;
    Smoother first(s.config, so), second(s.config, so);
    const RunResult a = RunEstimator(first, s.log, s.config, ro);
    const RunResult b = RunEstimator(second, s.log, s.config, ro);
    ASSERT_EQ(a.frames.size(), b.frames.size());
    ASSERT_EQ(a.online.size(), b.online.size());
    ASSERT_GT(a.frames.size(), 30u);
    for (size_t i = 0; i < a.frames.size(); ++i) {
      EXPECT_EQ(a.frames[i].x.ToAmbient(), b.frames[i].x.ToAmbient()) << (batch ? "batch" : "window") << " frame " << i;
      EXPECT_EQ(a.frames[i].P, b.frames[i].P) << (batch ? "batch" : "window") << " frame " << i;
    }
    for (size_t i = 0; i < a.online.size(); ++i) EXPECT_EQ(a.online[i].x.ToAmbient(), b.online[i].x.ToAmbient());
    EXPECT_EQ(a.estimator_counters, b.estimator_counters);
  }
}

// Consistency of the window's linearisation: visual-inertial odometry cannot observe
// global translation and yaw, so the window's information (its priors and factors,
// linearised at the current estimate) must have no component along those 4 directions.
// Checked after every image of a 60 s flight (the window slides inside UpdateFrame),
// with the initial prior uninformative along them (variance 1e8 added: it is folded into
// the marginalisation prior). Per direction n: the information nᵀHn relative to
// Σᵢ nᵢ² Hᵢᵢ, the information the same components would carry were they independent
// (0 for an exact null direction, 1 for one as informed as its blocks).
// Measured on this tree (seed 1, 413 images): translation x/y/z at most 1.6e-16, 2.4e-16,
// 2.1e-16 (implied σ of a global shift >= 690 m); yaw 1.0e-2 at 3.5 s (implied σ 9.4e-5
// rad), 4.4e-3 before the first marginalisation. Split by factor type, every factor is
// yaw-invariant (at most 3e-11 before the first slide, interval factors); what carries yaw
// is (a) before the first slide, the yaw direction taken for an inverse-depth feature whose
// elevation φ has left [-π/2, π/2] (the solver does not wrap the angles): dφ there is the
// derivative of atan2's branch, of the wrong sign; (b) after it, the marginalisation prior
// alone (7.4e-3 at its own linearisation point), through the change of variables
// y -> (x0, X_W) of a feature turned Euclidean, whose φ row has the same wrong sign for such
// a feature (11 of the 83 converted). With both signs taken from the feature's own
// angles: 3.1e-11 before the first slide, 1.8e-6 over the flight (implied σ 7.9e-3 rad).
// nᵀHn / Σᵢ nᵢ² Hᵢᵢ for the window's unobservable direction k (0 when its blocks carry no
// information at all).
double RelativeInformationAlong(const WindowInformation& w, int k) {
  const Eigen::VectorXd n = w.N.col(k);
  const double scale = n.cwiseAbs2().dot(w.H.diagonal());
  return scale > 0 ? n.dot(w.H * n) / scale : 0.0;
}

// The window nullspace check's tolerances: translation x, y, z, yaw. The prior's 1e8
// variance alone leaves far less than these; yaw's allows the 1.8e-6 measured with both
// signs taken from the feature's own angles.
constexpr double kNullspaceTolerance[] = {1e-6, 1e-6, 1e-6, 1e-5};

// The initial estimate with variance 1e8 added along global translation and yaw, so that
// its prior, folded into the marginalisation prior, does not inform them.
StateEstimate UninformativeAlongTheNullspace(StateEstimate init) {
  Eigen::Matrix<double, Tangent::kDim, 4> N0 = Eigen::Matrix<double, Tangent::kDim, 4>::Zero();
  N0.block<3, 3>(Tangent::kP, 0).setIdentity();
  N0.block<3, 1>(Tangent::kP, 3) = Eigen::Vector3d::UnitZ().cross(init.x.p_W_B);
  N0.block<3, 1>(Tangent::kTheta, 3) = init.x.q_W_B.conjugate() * Eigen::Vector3d::UnitZ();
  init.P += 1e8 * N0 * N0.transpose();
  return init;
}

TEST(SmootherConsistency, WindowInformationHasNoComponentAlongGlobalTranslationOrYaw) {
  const sim::Simulation s = SimulateFlight(60.0, 1);
  const Config& c = s.config;
  Smoother sm(c);
  RunOptions ro;
  ro.initial = UninformativeAlongTheNullspace(InitialEstimate(s.log, c, /*from_ground_truth=*/true));
  std::array<double, 4> worst{};
  std::array<double, 4> at_s{};
  std::array<double, 4> least_sigma{1e300, 1e300, 1e300, 1e300};  // 1/√(nᵀHn): m, rad
  std::array<double, 4> before_first_slide{};                     // every factor still at one linearisation point
  int checks = 0;
  ro.progress = [&](double, double log_s) {
    const WindowInformation w = sm.Information();
    for (int k = 0; k < 4; ++k) {
      const Eigen::VectorXd n = w.N.col(k);
      const double along = n.dot(w.H * n);
      const double relative = RelativeInformationAlong(w, k);
      if (along > 0) least_sigma[k] = std::min(least_sigma[k], 1 / std::sqrt(along));
      if (sm.counters().nodes_marginalized == 0) before_first_slide[k] = std::max(before_first_slide[k], relative);
      if (relative > worst[k]) {
        worst[k] = relative;
        at_s[k] = log_s;
      }
    }
    ++checks;
  };
  RunEstimator(sm, s.log, c, ro);
  EXPECT_GT(checks, 400);  // 414 images
  EXPECT_GT(sm.counters().nodes_marginalized, 300);
  const char* names[] = {"translation x", "translation y", "translation z", "yaw"};
  for (int k = 0; k < 4; ++k) {
    std::cout << "[ measured ] " << names[k] << ": largest relative information " << worst[k] << " at " << at_s[k]
              << " s, over " << checks << " images; least implied σ " << least_sigma[k]
              << "; before the first marginalisation " << before_first_slide[k] << "\n";
    EXPECT_LT(before_first_slide[k], kNullspaceTolerance[k]) << names[k];
    EXPECT_LT(worst[k], kNullspaceTolerance[k]) << names[k];
  }
}

// The check above can fail. A test double of a window that linearises one state at two
// points: the window's information at an image, plus a landmark X seen from the newest
// node by a factor whose Jacobian is taken with that node moved by δp, while every other
// factor sees the node where it is. The factor, r = R_W_Bᵀ (X − p_W_B) / σ, is invariant
// to global translation and yaw, so at one linearisation point it adds nothing along
// them (checked: δp = 0); at two, it gives the window yaw information, about
// (|δp_xy| / σ)² along the yaw direction. The check measures that relative to the
// information of the yaw direction's blocks, so it sees a two-point linearisation only
// once it is large against the whole window: measured (seed 1, the image after 8 s) yaw
// 7.6e-7 for the window, the same at one point, 1.1e-6 for σ = 1 mm moved by 6 cm (under
// the tolerance) and 1.2e-3 for σ = 0.1 mm moved by 37 cm (over it); translation stays at
// rounding level at both points.
TEST(SmootherConsistency, TheNullspaceCheckFailsWhenOneStateIsLinearisedAtTwoPoints) {
  const sim::Simulation s = SimulateFlight(10.0, 1);
  const Config& c = s.config;
  Smoother sm(c);
  RunOptions ro;
  ro.initial = UninformativeAlongTheNullspace(InitialEstimate(s.log, c, /*from_ground_truth=*/true));
  std::optional<WindowInformation> w;
  State x_B;  // the newest node
  int newest = -1;
  ro.progress = [&](double, double log_s) {
    if (w || log_s < 8.0) return;
    w = sm.Information();
    x_B = sm.Current().x;
    newest = (sm.window_nodes() - 1) * Tangent::kDim;
  };
  RunEstimator(sm, s.log, c, ro);
  ASSERT_TRUE(w.has_value());
  ASSERT_GT(sm.counters().nodes_marginalized, 20);
  // The newest node's rows of N are its yaw direction (e_z × p_W_B, R_W_Bᵀ e_z).
  const Eigen::Vector3d e_z = Eigen::Vector3d::UnitZ();
  ASSERT_LT((w->N.block<3, 1>(newest + Tangent::kP, 3) - e_z.cross(x_B.p_W_B)).norm(), 1e-9);
  ASSERT_LT((w->N.block<3, 1>(newest + Tangent::kTheta, 3) - x_B.q_W_B.conjugate() * e_z).norm(), 1e-9);

  const Eigen::Vector3d X_W = x_B.p_W_B + x_B.q_W_B * Eigen::Vector3d(2.0, 0.3, -0.2);
  const auto landmark_in_body = [](const State& x, const Eigen::Vector3d& X) -> Eigen::VectorXd {
    return x.q_W_B.conjugate() * (X - x.p_W_B);
  };
  // The window with X appended (N's rows for a point: I and e_z × X) and the factor on
  // (newest node, X) linearised with the node at x_B ⊞ δp.
  const auto with_factor_moved_by = [&](const Eigen::Vector3d& dp, double sigma_m) {
    TangentVector<double> d = TangentVector<double>::Zero();
    d.segment<3>(Tangent::kP) = dp;
    const State x_lin = x_B.Plus(d);
    Eigen::MatrixXd J(3, Tangent::kDim + 3);
    J.leftCols(Tangent::kDim) = testing::NumericJacobianThroughPlus(
        [&](const State& x) -> Eigen::VectorXd { return landmark_in_body(x, X_W); }, x_lin);
    J.rightCols(3) = testing::NumericJacobian(
        [&](const Eigen::VectorXd& dX) -> Eigen::VectorXd { return landmark_in_body(x_lin, X_W + dX); }, 3);
    const Eigen::Index n = w->H.rows();
    WindowInformation v;
    v.H = Eigen::MatrixXd::Zero(n + 3, n + 3);
    v.H.topLeftCorner(n, n) = w->H;
    v.N = Eigen::MatrixXd::Zero(n + 3, 4);
    v.N.topRows(n) = w->N;
    v.N.block<3, 3>(n, 0).setIdentity();
    v.N.block<3, 1>(n, 3) = e_z.cross(X_W);
    const Eigen::MatrixXd JtJ = J.transpose() * J / (sigma_m * sigma_m);
    const Eigen::Index at[] = {newest, n};
    const Eigen::Index size[] = {Tangent::kDim, 3};
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j)
        v.H.block(at[i], at[j], size[i], size[j]) += JtJ.block(i * Tangent::kDim, j * Tangent::kDim, size[i], size[j]);
    return v;
  };
  const WindowInformation one_point = with_factor_moved_by(Eigen::Vector3d::Zero(), 1e-3);
  const WindowInformation small_shift = with_factor_moved_by(Eigen::Vector3d(0.05, -0.03, 0.02), 1e-3);
  const WindowInformation two_points = with_factor_moved_by(Eigen::Vector3d(0.3, -0.2, 0.1), 1e-4);
  std::cout << "[ measured ] yaw: window " << RelativeInformationAlong(*w, 3) << ", with the factor at one point "
            << RelativeInformationAlong(one_point, 3) << ", at two points (1 mm, 6 cm) "
            << RelativeInformationAlong(small_shift, 3) << ", (0.1 mm, 37 cm) "
            << RelativeInformationAlong(two_points, 3) << "; translation x at one / two points "
            << RelativeInformationAlong(one_point, 0) << " / " << RelativeInformationAlong(two_points, 0) << "\n";
  for (int k = 0; k < 4; ++k) EXPECT_LT(RelativeInformationAlong(one_point, k), kNullspaceTolerance[k]) << k;
  EXPECT_GT(RelativeInformationAlong(two_points, 3), kNullspaceTolerance[3]);
  for (int k = 0; k < 3; ++k) EXPECT_LT(RelativeInformationAlong(two_points, k), kNullspaceTolerance[k]) << k;
}

}  // namespace
}  // namespace vif
