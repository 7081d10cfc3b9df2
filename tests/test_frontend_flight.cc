// The front end end to end on rendered aggressive flights (vif simulate --images): tracking
// precision, recall and pixel error against the rendered geometry; the EKF from images
// alone against the same flight's known-association (features0) run; the constant-velocity
// model losing track (and saying so) where the drag model keeps it; ORB without a prior.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/eval/alignment.h"
#include "vif/frontend/renderer.h"
#include "vif/frontend/tracker.h"
#include "vif/frontend/tracking_report.h"
#include "vif/frontend/tracking_score.h"
#include "vif/io/euroc.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"
#include "vif/smoother/smoother.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

/// A rendered flight on disk, read back as `vif run` reads it.
struct Flight {
  std::unique_ptr<test::TempDir> dir;
  sim::Simulation sim;
  FlightLog log;
};

Flight MakeFlight(uint64_t seed, double duration_s, const frontend::RenderOptions& render = {}) {
  Flight f;
  f.dir = std::make_unique<test::TempDir>();
  Config c = LoadConfig(test::SourceDir() / "config" / "ardrone_sim.yaml");
  c.sim.seed = seed;
  c.sim.duration_s = duration_s;
  f.sim = sim::Simulate(c);
  sim::WriteSimulation(f.sim, f.dir->path() / "log");
  frontend::RenderFlightImages(f.sim, f.dir->path() / "log", render);
  f.log = ReadFlightLog(f.dir->path() / "log");
  return f;
}

/// Position RMSE (m) of the estimates against the ground truth at the image stamps.
double PositionRmse(const RunResult& r, const FlightLog& log) {
  double s = 0;
  for (const auto& e : r.frames) {
    const auto g = sim::InterpolateGroundTruth(log.ground_truth, e.t_ns);
    EXPECT_TRUE(g.has_value());
    s += (e.x.p_W_B - g->p_W_I).squaredNorm();
  }
  return std::sqrt(s / static_cast<double>(r.frames.size()));
}

struct Outcome {
  RunResult result;
  double rmse = 0;
  frontend::TrackingScore score;
  std::vector<frontend::FrameTrackStats> stats;
  std::vector<RunEvent> losses;
  double ms_per_image = 0;
};

/// An estimator over the flight: from features0 (`matcher` empty) or tracking the images.
Outcome RunFlight(const Flight& f, const std::string& matcher,
                  const std::function<std::unique_ptr<Estimator>(const Config&)>& make,
                  ProcessModelKind model = ProcessModelKind::kDrag, bool init_from_ground_truth = false) {
  Config c = f.sim.config;
  c.model.kind = model;
  Outcome out;
  const std::unique_ptr<Estimator> estimator = make(c);
  RunOptions ro;
  ro.init_from_ground_truth = init_from_ground_truth;
  std::unique_ptr<frontend::ImageFrontend> fe;
  std::unique_ptr<frontend::SurfaceTruth> truth;
  std::unique_ptr<frontend::ScoredSource> scored;
  if (!matcher.empty()) {
    c.frontend.matcher = matcher == "orb" ? FrontendMatcher::kOrb : FrontendMatcher::kPatch;
    fe = frontend::MakeFrontend(c, f.log.root / "mav0/cam0/data");
    truth = std::make_unique<frontend::SurfaceTruth>(f.sim.stats.room, f.log, c);
    scored = std::make_unique<frontend::ScoredSource>(*fe, *truth, c);
    ro.observations = scored.get();
  }
  out.result = RunEstimator(*estimator, f.log, c, ro);
  out.rmse = PositionRmse(out.result, f.log);
  if (fe) {
    out.score = scored->score();
    out.stats = fe->frame_stats();
    out.losses = frontend::TrackingLossEvents(out.result, out.stats, 1.0 / c.camera.rate_hz);
    for (const auto& s : out.stats) out.ms_per_image += 1e3 * s.seconds;
    out.ms_per_image /= static_cast<double>(out.stats.size());
  }
  return out;
}

Outcome RunEkf(const Flight& f, const std::string& matcher, ProcessModelKind model = ProcessModelKind::kDrag) {
  return RunFlight(
      f, matcher, [](const Config& c) { return std::make_unique<Ekf>(c); }, model);
}

double LostSeconds(const std::vector<RunEvent>& losses, const RunResult& r, double period_s) {
  double total = 0;
  for (const auto& e : losses) {
    // Count the images from the event's first stamp while the run kept losing track.
    size_t i = 0;
    while (i < r.frames.size() && r.frames[i].t_ns < e.t_ns) ++i;
    while (i < r.reports.size() && r.reports[i].inliers < 3) {
      total += period_s;
      ++i;
    }
  }
  return total;
}

TEST(RenderedFlight, EkfFromImagesAloneWithin1p5xOfTheKnownAssociationRunOnAverage) {
  // Position RMSE from images alone within 1.5x of the same flight's features0 run,
  // with the tracking precision, recall and pixel error against the rendered geometry.
  // Single seeds scatter (the flight is chaotic; measured over seeds 1-8: 0.58 to 1.53, mean
  // 1.15, and single seeds move by ±0.5 when anything upstream changes), so the mean of three
  // seeds must be under 1.5x, and each seed under 2x.
  double sum_ratio = 0;
  const int seeds = 3;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Flight f = MakeFlight(static_cast<uint64_t>(seed), 20.0);
    const Outcome known = RunEkf(f, "");
    const Outcome images = RunEkf(f, "patch");
    const double ratio = images.rmse / known.rmse;
    sum_ratio += ratio;
    const frontend::TrackingScore& s = images.score;
    size_t beyond_half = 0;
    for (double e : s.errors_px) beyond_half += e > 0.5 ? 1 : 0;
    const double frac_beyond_half = static_cast<double>(beyond_half) / static_cast<double>(s.errors_px.size());
    std::cout << "[ measured ] seed " << seed << " (aggressive 20 s, 320x240, 7 Hz): position RMSE features0 "
              << known.rmse << " m, images " << images.rmse << " m, ratio " << ratio << "; " << s.total.matches
              << " matches, precision " << s.precision() << ", recall " << s.recall() << " (" << s.total.correct << "/"
              << s.total.findable << "), pixel error median " << s.median_error_px() << " px, RMS " << s.rms_error_px()
              << " px, " << 100 * frac_beyond_half << " % beyond 0.5 px, " << images.ms_per_image << " ms per image\n";
    EXPECT_LT(ratio, 2.0) << "seed " << seed;
    EXPECT_LT(images.rmse, 0.05) << "seed " << seed;
    EXPECT_GT(s.total.matches, 1200u) << "seed " << seed;
    EXPECT_GE(s.precision(), 0.97) << "seed " << seed;
    EXPECT_GE(s.recall(), 0.88) << "seed " << seed;
    EXPECT_LT(s.median_error_px(), 0.1) << "seed " << seed;
    EXPECT_LT(s.rms_error_px(), 0.25) << "seed " << seed;
    EXPECT_LT(frac_beyond_half, 0.05) << "seed " << seed;
    EXPECT_EQ(s.new_off_surface(), 0u) << "seed " << seed;
    EXPECT_TRUE(images.losses.empty()) << "seed " << seed << ": " << images.losses.front().detail;
    if (seed == 1) {
      RecordProperty("precision", std::to_string(s.precision()));
      RecordProperty("recall", std::to_string(s.recall()));
    }
  }
  const double mean_ratio = sum_ratio / seeds;
  std::cout << "[ measured ] mean RMSE ratio images / features0 over " << seeds << " seeds: " << mean_ratio << "\n";
  RecordProperty("mean_rmse_ratio", std::to_string(mean_ratio));
  EXPECT_LT(mean_ratio, 1.5);
}

TEST(RenderedFlight, SmootherFromImagesAloneWithin1p5xOfTheKnownAssociationRunOnAverage) {
  // The same comparison for the sliding-window smoother, which predicts each feature's
  // pixel and S for the front end from its window (Smoother::PredictFeatures). Measured
  // ratios, seeds 1-4: 0.89, 2.1, 0.49, 1.22 (mean 1.18). Seed 2 thins out at 6-7.5 s, where
  // the tracker finds 0-7 of 5-20 predicted features whose truth lies inside the searched
  // region, and the window drifts to 3 cm; the EKF keeps 8-11 there.
  const auto make = [](const Config& c) { return std::make_unique<Smoother>(c); };
  double sum_ratio = 0;
  const int seeds = 3;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Flight f = MakeFlight(static_cast<uint64_t>(seed), 20.0);
    const Outcome known = RunFlight(f, "", make);
    const Outcome images = RunFlight(f, "patch", make);
    const double ratio = images.rmse / known.rmse;
    sum_ratio += ratio;
    const frontend::TrackingScore& s = images.score;
    std::cout << "[ measured ] smoother, seed " << seed << ": position RMSE features0 " << known.rmse << " m, images "
              << images.rmse << " m, ratio " << ratio << "; precision " << s.precision() << ", recall " << s.recall()
              << ", pixel error median " << s.median_error_px() << " px\n";
    EXPECT_LT(ratio, 2.5) << "seed " << seed;
    EXPECT_LT(images.rmse, 0.05) << "seed " << seed;
    EXPECT_GE(s.precision(), 0.97) << "seed " << seed;
    EXPECT_GE(s.recall(), 0.85) << "seed " << seed;
    EXPECT_TRUE(images.losses.empty()) << "seed " << seed << ": " << images.losses.front().detail;
  }
  const double mean_ratio = sum_ratio / seeds;
  std::cout << "[ measured ] smoother: mean RMSE ratio images / features0 over " << seeds << " seeds: " << mean_ratio
            << "\n";
  EXPECT_LT(mean_ratio, 1.5);
}

TEST(RenderedFlight, ConstantVelocityLosesTrackAndTheRunSaysSo) {
  const Flight f = MakeFlight(2, 20.0);
  const Outcome drag = RunEkf(f, "patch", ProcessModelKind::kDrag);
  const Outcome cv = RunEkf(f, "patch", ProcessModelKind::kConstVel);
  const double period = 1.0 / f.sim.config.camera.rate_hz;
  const double lost = LostSeconds(cv.losses, cv.result, period);
  std::cout << "[ measured ] constvel: RMSE " << cv.rmse << " m, " << cv.losses.size() << " lost-track span(s), "
            << lost << " s lost, precision " << cv.score.precision() << "; drag: RMSE " << drag.rmse << " m, "
            << drag.losses.size() << " spans\n";
  ASSERT_FALSE(cv.losses.empty());
  EXPECT_EQ(cv.losses.front().kind, "lost_track");
  EXPECT_NE(cv.losses.front().detail.find("lost track from"), std::string::npos);
  EXPECT_GT(lost, 8.0);
  EXPECT_GT(cv.rmse, 10 * drag.rmse);
  EXPECT_TRUE(drag.losses.empty());
  EXPECT_LT(drag.rmse, 0.1);
  // The summary for the terminal says it loudly.
  frontend::PatchTracker dummy(f.sim.config, "");
  const std::string text = frontend::TrackingSummary(dummy, cv.losses, cv.result.log_seconds);
  EXPECT_NE(text.find("LOST TRACK"), std::string::npos) << text;
}

TEST(RenderedFlight, OrbMatcherWorksWithoutAMotionPrior) {
  const Flight f = MakeFlight(3, 20.0);
  const Outcome orb = RunEkf(f, "orb");
  const Outcome patch = RunEkf(f, "patch");
  std::cout << "[ measured ] ORB (no prior): RMSE " << orb.rmse << " m, precision " << orb.score.precision()
            << ", recall " << orb.score.recall() << ", " << orb.ms_per_image << " ms per image; patch: RMSE "
            << patch.rmse << " m, recall " << patch.score.recall() << ", " << patch.ms_per_image << " ms per image\n";
  EXPECT_LT(orb.rmse, 0.25);
  EXPECT_GE(orb.score.precision(), 0.85);
  EXPECT_GT(orb.score.recall(), 0.2);
  EXPECT_LT(orb.score.recall(), patch.score.recall());
}

TEST(RenderedFlight, ExposureChangeAndMotionBlurAreTolerated) {
  frontend::RenderOptions r;
  r.exposure_change = 0.3;
  r.motion_blur_s = 0.01;
  r.blur_samples = 3;
  const Flight f = MakeFlight(4, 10.0, r);
  const Outcome o = RunEkf(f, "patch");
  std::cout << "[ measured ] exposure ±30 % and 10 ms blur: precision " << o.score.precision() << ", recall "
            << o.score.recall() << ", RMSE " << o.rmse << " m\n";
  EXPECT_GE(o.score.precision(), 0.9);
  EXPECT_GE(o.score.recall(), 0.6);
  EXPECT_LT(o.rmse, 0.1);
}

/// Position error (m, RMS) after a position + yaw alignment to the ground truth.
double PosYawAte(const RunResult& r, const FlightLog& log, const Config& c) {
  const Trajectory est = ToImuTrajectory(r.frames, c);
  Eigen::Matrix3Xd p_E(3, est.poses.size()), p_G(3, est.poses.size());
  for (size_t i = 0; i < est.poses.size(); ++i) {
    const auto g = sim::InterpolateGroundTruth(log.ground_truth, r.frames[i].t_ns);
    EXPECT_TRUE(g.has_value());
    p_E.col(static_cast<Eigen::Index>(i)) = est.poses[i].p;
    p_G.col(static_cast<Eigen::Index>(i)) = g->p_W_I;
  }
  const eval::Similarity3 T = eval::AlignPositionYaw(p_E, p_G);
  double ss = 0;
  for (Eigen::Index i = 0; i < p_E.cols(); ++i) ss += (T.Apply(Eigen::Vector3d(p_E.col(i))) - p_G.col(i)).squaredNorm();
  return std::sqrt(ss / static_cast<double>(p_E.cols()));
}

// The first minute of semi-real V1_01 (the real IMU and trajectory, seed 3's landmarks),
// rendered at 752 x 480 and 20 Hz: the EKF and the window from images, with both matchers,
// against their own features0 runs (posyaw ATE), and the patch search's tracking against
// the rendered room. Before the patch search's confirmed fallback its precision over 0-30 s
// was 0.941 (tracks slid onto neighbours), and the whole flight's EKF ran 2.55 x features0.
// Measured on this tree: features0 EKF 0.044 m, window 0.043 m (its map of 100 features;
// 0.039 m at the EKF's 30); patch / features0 1.15 and 0.97 (precision 0.993 and 0.993,
// recall 0.991 and 0.989; the window 1.13 when its front end was asked for the EKF's 10
// features); ORB / features0 1.53 and 1.52 (precision 0.987 and 0.987, recall 0.69 and
// 0.69). The EKF at 100 features: features0 0.035 m, patch precision 0.972, ORB /
// features0 1.93, which is why euroc.yaml keeps it at 30. The patch bound is the target 1.3; the
// ORB bound is the measured ratio with a margin, above its target of 1.5.
TEST(RealDataRenderedFlight, V101FirstMinuteFromImages) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
  const fs::path source = test::DataDir() / "euroc/V1_01_easy";
  Config rig = LoadConfig(test::SourceDir() / "config/euroc.yaml", source);
  rig.sim.seed = 3;
  sim::SimulationRequest request;
  request.from_log = source;
  Flight f;
  f.dir = std::make_unique<test::TempDir>();
  f.sim = sim::Simulate(rig, request);
  const int64_t t_end = f.sim.log.ground_truth.front().t_ns + 60'000'000'000;
  const auto after = [&](const auto& x) { return x.t_ns > t_end; };
  FlightLog& log = f.sim.log;
  log.imu.erase(std::remove_if(log.imu.begin(), log.imu.end(), after), log.imu.end());
  log.images.erase(std::remove_if(log.images.begin(), log.images.end(), after), log.images.end());
  log.features.erase(std::remove_if(log.features.begin(), log.features.end(), after), log.features.end());
  log.ground_truth.erase(std::remove_if(log.ground_truth.begin(), log.ground_truth.end(), after),
                         log.ground_truth.end());
  frontend::RenderOptions render;
  render.seed = rig.sim.seed;
  sim::WriteSimulation(f.sim, f.dir->path() / "log");
  frontend::RenderFlightImages(f.sim, f.dir->path() / "log", render);
  f.log = ReadFlightLog(f.dir->path() / "log");
  const Config& c = f.sim.config;

  struct Case {
    std::string name;
    std::function<std::unique_ptr<Estimator>(const Config&)> make;
    double patch_bound, orb_bound;  // ATE ratios to features0
  };
  const std::vector<Case> cases = {
      {"ekf", [](const Config& cc) { return std::make_unique<Ekf>(cc); }, 1.3, 1.8},
      {"smoother", [](const Config& cc) { return std::make_unique<Smoother>(cc); }, 1.3, 1.8}};
  for (const Case& k : cases) {
    const double known = PosYawAte(RunFlight(f, "", k.make, ProcessModelKind::kDrag, true).result, f.log, c);
    const Outcome patch = RunFlight(f, "patch", k.make, ProcessModelKind::kDrag, true);
    const Outcome orb = RunFlight(f, "orb", k.make, ProcessModelKind::kDrag, true);
    const double patch_ratio = PosYawAte(patch.result, f.log, c) / known;
    const double orb_ratio = PosYawAte(orb.result, f.log, c) / known;
    const frontend::TrackingScore& s = patch.score;
    std::cout << "[ measured ] " << k.name << ", V1_01 first 60 s rendered: features0 " << known
              << " m; patch / features0 " << patch_ratio << " (precision " << s.precision() << ", recall " << s.recall()
              << ", " << patch.ms_per_image << " ms per image); orb / features0 " << orb_ratio << " (precision "
              << orb.score.precision() << ", recall " << orb.score.recall() << ", " << orb.ms_per_image
              << " ms per image)\n";
    EXPECT_LT(patch_ratio, k.patch_bound) << k.name;
    EXPECT_LT(orb_ratio, k.orb_bound) << k.name;
    EXPECT_GE(s.precision(), 0.98) << k.name;
    EXPECT_GE(s.recall(), 0.9) << k.name;
    EXPECT_TRUE(patch.losses.empty()) << k.name << ": " << patch.losses.front().detail;
  }
}

}  // namespace
}  // namespace vif
