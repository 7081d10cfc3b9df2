// The runner's timeline: what input each estimator step is given.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vif/pipeline/estimator.h"
#include "vif/pipeline/runner.h"

namespace vif {
namespace {

/// Records every Propagate call with the interval it covers; does nothing else.
class RecordingEstimator : public Estimator {
 public:
  struct Step {
    double t0_s, t1_s;
    BodyImu<double> u;
  };
  std::string Name() const override { return "recording"; }
  void Initialize(int64_t t_ns, const State& x0, const TangentMatrix& P0) override {
    t_s_ = t_ns * 1e-9;
    x_ = x0;
    P_ = P0;
  }
  void Propagate(const BodyImu<double>& u, double dt) override {
    if (steps.size() >= max_steps) throw std::runtime_error("more than " + std::to_string(max_steps) + " steps");
    steps.push_back({t_s_, t_s_ + dt, u});
    t_s_ += dt;
  }
  void UpdateImu(const BodyImu<double>&) override {}
  void UpdateStandstill(double) override {}
  FrameReport UpdateFrame(int64_t, const std::vector<FeatureObservation>&) override { return {}; }
  StateEstimate Current() const override { return {static_cast<int64_t>(std::llround(t_s_ * 1e9)), x_, P_}; }
  std::vector<FeaturePrediction> PredictFeatures() override { return predictions; }
  std::optional<int> MinTracked() const override { return min_tracked; }

  std::vector<Step> steps;
  std::vector<FeaturePrediction> predictions;  ///< what PredictFeatures returns
  std::optional<int> min_tracked;              ///< what MinTracked returns
  size_t max_steps = 1000000;                  ///< a run that bridges a gap step by step beyond this fails fast

 private:
  double t_s_ = 0;
  State x_;
  TangentMatrix P_ = TangentMatrix::Identity();
};

/// A signal linear in time, so that its value at a step's midpoint is what the two
/// samples either side interpolate to.
Eigen::Vector3d Gyro(double t) { return {0.1 + 0.7 * t, -0.2 * t, 0.05}; }
Eigen::Vector3d Accel(double t) { return {0.3 * t, 0.1, 9.81 + 3.0 * t}; }

TEST(Runner, EachStepGetsTheSamplesInterpolatedAtItsMidpoint) {
  Config c;
  c.init.standstill_zero_velocity = false;
  FlightLog log;
  // 200 Hz for 0.3 s, with a 50 ms IMU gap from 0.1 s (bridged in 5 ms steps).
  for (int k = 0; k <= 60; ++k) {
    if (k > 20 && k < 30) continue;
    const double t = 0.005 * k;
    log.imu.push_back({static_cast<int64_t>(std::llround(t * 1e9)), Gyro(t), Accel(t)});
  }
  // Images between IMU stamps (one inside the gap) and on one.
  for (const int64_t t_ns : {12'000'000LL, 53'300'000LL, 120'000'000LL, 200'000'000LL})
    log.features.push_back({t_ns, {}});
  RecordingEstimator est;
  RunOptions ro;
  ro.initial = StateEstimate{0, State(), TangentMatrix::Identity()};
  const RunResult r = RunEstimator(est, log, c, ro);

  ASSERT_FALSE(est.steps.empty());
  EXPECT_NEAR(est.steps.front().t0_s, 0.0, 1e-12);
  EXPECT_NEAR(est.steps.back().t1_s, 0.3, 1e-9);
  double longest = 0;
  for (const auto& s : est.steps) {
    const double mid = 0.5 * (s.t0_s + s.t1_s);
    longest = std::max(longest, s.t1_s - s.t0_s);
    EXPECT_LT((s.u.w_B - Gyro(mid)).norm(), 1e-9) << "step [" << s.t0_s << ", " << s.t1_s << "]";
    EXPECT_LT((s.u.a_B - Accel(mid)).norm(), 1e-9) << "step [" << s.t0_s << ", " << s.t1_s << "]";
  }
  EXPECT_LE(longest, 0.005 + 1e-9);
  const auto gaps =
      std::count_if(r.events.begin(), r.events.end(), [](const RunEvent& e) { return e.kind == "imu_gap"; });
  EXPECT_EQ(gaps, 1);
}

/// 200 Hz for 0.3 s (61 samples), stamps from 0.
FlightLog ShortImuLog() {
  FlightLog log;
  for (int k = 0; k <= 60; ++k) {
    const double t = 0.005 * k;
    log.imu.push_back({static_cast<int64_t>(std::llround(t * 1e9)), Gyro(t), Accel(t)});
  }
  return log;
}

TEST(Runner, AJumpLongerThanTheBridgedGapEndsTheRunAsAnImuGap) {
  Config c;
  c.init.standstill_zero_velocity = false;
  FlightLog log = ShortImuLog();
  log.imu.back().t_ns += 1'000'000'000'000'000;  // +1e6 s on the last row
  for (const int64_t t_ns : {100'000'000LL, 200'000'000LL}) log.features.push_back({t_ns, {}});
  RecordingEstimator est;
  RunOptions ro;
  ro.initial = StateEstimate{0, State(), TangentMatrix::Identity()};
  const RunResult r = RunEstimator(est, log, c, ro);
  // The 59 intervals before the jump, none across it.
  EXPECT_EQ(est.steps.size(), 59u);
  EXPECT_NEAR(est.steps.back().t1_s, 0.295, 1e-9);
  EXPECT_EQ(r.frames.size(), 2u);
  const auto gap =
      std::find_if(r.events.begin(), r.events.end(), [](const RunEvent& e) { return e.kind == "imu_gap"; });
  ASSERT_NE(gap, r.events.end());
  EXPECT_EQ(std::count_if(r.events.begin(), r.events.end(), [](const RunEvent& e) { return e.kind == "imu_gap"; }), 1);
  EXPECT_NE(gap->detail.find("longer than imu.max_bridged_gap_s = 1 s: not bridged; the run ends here"),
            std::string::npos)
      << gap->detail;
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_EQ(r.warnings.back(), gap->detail);
}

TEST(Runner, AGapUpToTheBridgedLimitIsStillBridged) {
  Config c;
  c.init.standstill_zero_velocity = false;
  FlightLog log = ShortImuLog();
  log.imu.back().t_ns += 900'000'000;  // a 0.905 s gap before the last sample
  RecordingEstimator est;
  RunOptions ro;
  ro.initial = StateEstimate{0, State(), TangentMatrix::Identity()};
  const RunResult r = RunEstimator(est, log, c, ro);
  EXPECT_EQ(est.steps.size(), 59u + 181u);
  EXPECT_NEAR(est.steps.back().t1_s, 1.2, 1e-9);
  ASSERT_EQ(r.events.size(), 1u);
  EXPECT_EQ(r.events[0].kind, "imu_gap");
  EXPECT_NE(r.events[0].detail.find("bridged by interpolating"), std::string::npos) << r.events[0].detail;
}

TEST(Runner, ADurationBeyondTheNanosecondRangeRunsToTheEnd) {
  Config c;
  c.init.standstill_zero_velocity = false;
  FlightLog log = ShortImuLog();
  for (const int64_t t_ns : {100'000'000LL, 200'000'000LL}) log.features.push_back({t_ns, {}});
  RecordingEstimator est;
  RunOptions ro;
  ro.initial = StateEstimate{0, State(), TangentMatrix::Identity()};
  ro.duration_s = 1e10;  // 1e19 ns does not fit an int64
  const RunResult r = RunEstimator(est, log, c, ro);
  EXPECT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(est.steps.size(), 60u);
}

// An image front end is asked for the new features the estimator wants: its own minimum
// (the window's smoother.min_tracked) less what it predicts, or features.min_tracked when
// the estimator names none.
TEST(Runner, TheFrontEndIsAskedForTheNewFeaturesTheEstimatorWants) {
  class Wanted : public ObservationSource {
   public:
    std::vector<FeatureObservation> Observe(int64_t, const ImageStamp&, const std::vector<FeaturePrediction>&,
                                            int new_wanted) override {
      asked.push_back(new_wanted);
      return {};
    }
    std::vector<int> asked;
  };
  Config c;
  c.init.standstill_zero_velocity = false;
  c.features.min_tracked = 10;
  FlightLog log = ShortImuLog();
  for (const int64_t t_ns : {100'000'000LL, 200'000'000LL}) log.images.push_back({t_ns, "unused.png"});
  const auto asked = [&](std::optional<int> min_tracked) {
    RecordingEstimator est;
    est.predictions.resize(3);
    est.min_tracked = min_tracked;
    Wanted source;
    RunOptions ro;
    ro.initial = StateEstimate{0, State(), TangentMatrix::Identity()};
    ro.observations = &source;
    RunEstimator(est, log, c, ro);
    return source.asked;
  };
  EXPECT_EQ(asked(25), (std::vector<int>{22, 22}));
  EXPECT_EQ(asked(std::nullopt), (std::vector<int>{7, 7}));
  EXPECT_EQ(asked(2), (std::vector<int>{0, 0}));
}

}  // namespace
}  // namespace vif
