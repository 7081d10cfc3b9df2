// Degraded input for every estimator (the EKF issue's cases, asked of the smoother and
// the batch too): features gone for 4 s, an IMU gap, dropped images, every feature an
// outlier for 1.5 s, random pixels for 3 s, to the end or for the whole flight. Each is
// reported as an event, never produces NaN, and recovers or is contained.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <random>

#include "ekf_test_util.h"
#include "vif/io/json.h"
#include "vif/pipeline/compare.h"

namespace vif {
namespace {

class Degraded : public ::testing::TestWithParam<std::string> {
 protected:
  static const sim::Simulation& Flight() {
    static const sim::Simulation s = test::SimulateFlight(20.0, 6);
    return s;
  }
  static RunResult Run(const FlightLog& log) { return RunAs(GetParam(), log); }
  static RunResult RunAs(const std::string& name, const FlightLog& log) {
    const auto estimator = MakeEstimator(name, Flight().config, EstimatorOptions{});
    RunOptions ro;
    ro.init_from_ground_truth = true;
    return RunEstimator(*estimator, log, Flight().config, ro);
  }
  static int Count(const RunResult& r, const std::string& kind) {
    return static_cast<int>(
        std::count_if(r.events.begin(), r.events.end(), [&](const RunEvent& e) { return e.kind == kind; }));
  }
  // Position error over the last 3 s of the run (recovery).
  static double FinalError(const RunResult& r, const FlightLog& log) {
    double e = 0;
    int n = 0;
    const int64_t t_last = r.frames.back().t_ns;
    for (const auto& f : r.frames) {
      if ((t_last - f.t_ns) * 1e-9 > 3.0) continue;
      e += (f.x.p_W_B - testing::TrueState(log, Flight().config, f.t_ns).p_W_B).squaredNorm();
      ++n;
    }
    return std::sqrt(e / n);
  }
  static bool AllFinite(const RunResult& r) {
    for (const auto& f : r.frames)
      if (!f.x.ToAmbient().allFinite() || !f.P.allFinite()) return false;
    for (const auto& f : r.online)
      if (!f.x.ToAmbient().allFinite() || !f.P.allFinite()) return false;
    return !r.frames.empty();
  }
  static int64_t T0() { return Flight().log.imu.front().t_ns; }
  // The flight with every observation in (from_ns, to_ns) a uniform random pixel.
  static FlightLog WithRandomPixels(int64_t from_ns, int64_t to_ns, uint64_t seed) {
    FlightLog log = Flight().log;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 320), v(0, 240);
    for (auto& f : log.features)
      if (f.t_ns > from_ns && f.t_ns < to_ns)
        for (auto& o : f.observations) o.uv = {u(rng), v(rng)};
    return log;
  }
  // Runs `log` and expects finite estimates, the random pixels reported (all outliers; the
  // window and the batch also count a distrust episode and images refused for want of a
  // consensus), and returns the run.
  static RunResult ExpectRandomPixelsReported(const FlightLog& log) {
    RunResult r = Run(log);
    EXPECT_TRUE(AllFinite(r));
    const json::Value summary = Summary(r, log);
    EXPECT_GE(summary.at("degraded").at("all_outliers").get<int64_t>(), 1);
    if (GetParam() != "ekf") {
      EXPECT_GE(summary.at("estimator_counters").at("vision_distrust_episodes").get<int64_t>(), 1);
      EXPECT_GE(summary.at("estimator_counters").at("images_without_consensus").get<int64_t>(), 1);
    }
    return r;
  }
  // Random pixels from `from_ns` to the end: the final error within 2 x the EKF's (the
  // EKF, whose RANSAC finds no support, flies on the IMU and rotor drag alone).
  static void ExpectRandomPixelsContained(int64_t from_ns, uint64_t seed) {
    const FlightLog log = WithRandomPixels(from_ns, std::numeric_limits<int64_t>::max(), seed);
    const RunResult r = ExpectRandomPixelsReported(log);
    const double ekf_error = GetParam() == "ekf" ? FinalError(r, log) : FinalError(RunAs("ekf", log), log);
    const double error = FinalError(r, log);
    std::printf("[ measured ] random pixels from %.1f s: %s %.3f m, ekf %.3f m\n",
                std::max(0.0, (from_ns - T0()) * 1e-9), GetParam().c_str(), error, ekf_error);
    EXPECT_LE(error, 2 * ekf_error);
  }
  // Runs `log` and expects finite estimates, the degradation reported once as `event`, and
  // recovery.
  static RunResult ExpectReportedOnceAndRecovered(const FlightLog& log, const std::string& event) {
    RunResult r = Run(log);
    EXPECT_TRUE(AllFinite(r));
    EXPECT_EQ(Count(r, event), 1);
    EXPECT_LT(FinalError(r, log), 0.15);
    return r;
  }
};

TEST_P(Degraded, ZeroFeaturesForSeveralSeconds) {
  FlightLog log = Flight().log;
  for (auto& f : log.features)
    if (f.t_ns > T0() + 6'000'000'000 && f.t_ns < T0() + 10'000'000'000) f.observations.clear();
  const RunResult r = ExpectReportedOnceAndRecovered(log, "no_features");
  EXPECT_EQ(Summary(r, log).at("degraded").at("no_features").get<int64_t>(), 1);
}

TEST_P(Degraded, ImuGap) {
  FlightLog log = Flight().log;
  log.imu.erase(std::remove_if(
                    log.imu.begin(), log.imu.end(),
                    [&](const ImuSample& s) { return s.t_ns > T0() + 7'000'000'000 && s.t_ns < T0() + 7'200'000'000; }),
                log.imu.end());
  ExpectReportedOnceAndRecovered(log, "imu_gap");
}

TEST_P(Degraded, DroppedImages) {
  FlightLog log = Flight().log;
  log.images.erase(log.images.begin() + 40, log.images.begin() + 43);
  ExpectReportedOnceAndRecovered(log, "dropped_image");
}

TEST_P(Degraded, AllFeaturesOutliers) {
  FlightLog log = Flight().log;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 320), v(0, 240);
  for (auto& f : log.features)
    if (f.t_ns > T0() + 8'000'000'000 && f.t_ns < T0() + 9'500'000'000)
      for (auto& o : f.observations) o.uv = {u(rng), v(rng)};
  const RunResult r = Run(log);
  EXPECT_TRUE(AllFinite(r));
  int rejected = 0;
  for (const auto& rep : r.reports) rejected += rep.rejected_gate + rep.rejected_ransac;
  EXPECT_GT(rejected, 20);
  EXPECT_GE(Count(r, "all_outliers"), 1);
  // Measured 0.64 m (smoother) and 0.91 m (batch) before the smoother refused images the
  // gate mostly refuses: the few random pixels that passed seeded features on outliers.
  EXPECT_LT(FinalError(r, log), 0.15);
}

// Every observation a random pixel from 4 s on, to the end of the flight: no image agrees
// with the state. Measured on e858bdf, before the window distrusted its S, final error:
// window 295 m, batch 307 m, EKF 0.41 m (the gate let a few random pixels through whenever
// few features were matched, and the estimate ran off).
TEST_P(Degraded, RandomPixelFeaturesToTheEndAreContained) { ExpectRandomPixelsContained(T0() + 4'000'000'000, 11); }

// Every observation of the whole flight a random pixel: the first features are seeded on
// garbage too. Measured on e858bdf: window 150 m, batch 195 m, EKF 0.77 m.
TEST_P(Degraded, RandomPixelFeaturesForTheWholeFlightAreContained) { ExpectRandomPixelsContained(T0() - 1, 12); }

// Random pixels for 3 s mid-flight, then the true ones again: the window and the batch
// distrust their S during the burst, and must use vision again after it (every image
// from 11 s on has inliers) and recover. On e858bdf the window counted no distrust
// episode (no such counter; final error 0.004 m). A window that, once it distrusted S,
// found no consensus and let no gate decide (as a reverted attempt did) used none of the
// 62 images from 11 s on (final error 0.09 m, which the bound alone would not catch).
TEST_P(Degraded, VisionReturnsAfterRandomPixels) {
  const FlightLog log = WithRandomPixels(T0() + 7'000'000'000, T0() + 10'000'000'000, 13);
  const RunResult r = ExpectRandomPixelsReported(log);
  int after = 0, without_inliers = 0;
  for (size_t k = 0; k < r.frames.size(); ++k) {
    if (r.frames[k].t_ns < T0() + 11'000'000'000) continue;
    ++after;
    if (r.reports[k].inliers == 0 || r.reports[k].all_outliers) ++without_inliers;
  }
  EXPECT_GT(after, 50);
  EXPECT_EQ(without_inliers, 0) << "of " << after << " images from 11 s on";
  std::printf("[ measured ] random pixels from 7 to 10 s: %s %.3f m\n", GetParam().c_str(), FinalError(r, log));
  EXPECT_LT(FinalError(r, log), 0.15);
}

// Every frame sees a brand-new feature once, and features are scarce: the seen-once
// features are initialised, then deleted after their failed associations.
TEST_P(Degraded, FeaturesSeenOnceAreDeleted) {
  FlightLog log = Flight().log;
  int64_t next_id = 1'000'000;
  for (auto& f : log.features) {
    if (f.observations.size() > 6) f.observations.resize(6);
    f.observations.push_back({next_id++, Eigen::Vector2d(160, 120)});
  }
  const RunResult r = Run(log);
  EXPECT_TRUE(AllFinite(r));
  int deleted = 0;
  for (const auto& rep : r.reports) deleted += rep.deleted;
  EXPECT_GT(deleted, 10);
}

INSTANTIATE_TEST_SUITE_P(EveryEstimator, Degraded, ::testing::Values("ekf", "smoother", "batch"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace vif
