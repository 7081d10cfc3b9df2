// The runner's timeline: what input each estimator step is given.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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
    steps.push_back({t_s_, t_s_ + dt, u});
    t_s_ += dt;
  }
  void UpdateImu(const BodyImu<double>&) override {}
  void UpdateStandstill(double) override {}
  FrameReport UpdateFrame(int64_t, const std::vector<FeatureObservation>&) override { return {}; }
  StateEstimate Current() const override { return {static_cast<int64_t>(std::llround(t_s_ * 1e9)), x_, P_}; }

  std::vector<Step> steps;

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
  const auto gaps = std::count_if(r.events.begin(), r.events.end(), [](const RunEvent& e) { return e.kind == "imu_gap"; });
  EXPECT_EQ(gaps, 1);
}

}  // namespace
}  // namespace vif
