#pragma once
// Shared fixtures of the estimator tests: the AR.Drone rig's simulated flight, run
// helpers and error metrics against the simulator's ground truth (on the vif::testing
// kit's fixtures).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/pipeline/runner.h"
#include "vif/sim/simulator.h"
#include "vif/testing/flight_fixture.h"

namespace vif::test {

/// The shipped AR.Drone rig's simulated flight of `duration_s` with `seed`.
inline Config SimConfig(double duration_s, uint64_t seed) {
  return testing::FixtureConfig({"ardrone_sim.yaml", duration_s, seed});
}

inline sim::Simulation SimulateFlight(double duration_s, uint64_t seed) {
  return sim::Simulate(SimConfig(duration_s, seed));
}

inline RunResult RunEkf(const sim::Simulation& s, const Config& c, bool vision = true, bool from_gt = true) {
  EkfOptions o;
  o.vision = vision;
  Ekf ekf(c, o);
  RunOptions ro;
  ro.init_from_ground_truth = from_gt;
  return RunEstimator(ekf, s.log, c, ro);
}

struct Errors {
  Eigen::Vector3d rms_p = Eigen::Vector3d::Zero();  ///< per axis (m)
  double rms_v = 0;                                 ///< |v_B error| RMS (m/s)
  double max_roll_pitch_deg = 0;
  bool finite = true;
};

inline Errors ComputeErrors(const RunResult& r, const FlightLog& log, const Config& c, double skip_s = 0.0) {
  Errors e;
  int n = 0;
  const int64_t t0 = r.frames.empty() ? 0 : r.frames.front().t_ns;
  for (const auto& f : r.frames) {
    if ((f.t_ns - t0) * 1e-9 < skip_s) continue;
    const State x = testing::TrueState(log, c, f.t_ns);
    e.finite = e.finite && f.x.ToAmbient().allFinite() && f.P.allFinite();
    e.rms_p += (f.x.p_W_B - x.p_W_B).cwiseAbs2();
    e.rms_v += (f.x.q_W_B * f.x.v_B - x.q_W_B * x.v_B).squaredNorm();
    // Tilt error: angle between the estimated and true body z axes in W.
    const Eigen::Vector3d z_est = f.x.q_W_B * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d z_true = x.q_W_B * Eigen::Vector3d::UnitZ();
    const double tilt = std::acos(std::clamp(z_est.dot(z_true), -1.0, 1.0)) * 180.0 / M_PI;
    e.max_roll_pitch_deg = std::max(e.max_roll_pitch_deg, tilt);
    ++n;
  }
  if (n > 0) {
    e.rms_p = (e.rms_p / n).cwiseSqrt();
    e.rms_v = std::sqrt(e.rms_v / n);
  }
  return e;
}

}  // namespace vif::test
