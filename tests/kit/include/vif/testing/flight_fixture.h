#pragma once
/// \file
/// Simulated-flight fixtures for tests: vif's shipped rig configs, a seeded flight, and
/// the true state at any stamp.

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "vif/core/config.h"
#include "vif/core/state.h"
#include "vif/io/log_types.h"
#include "vif/sim/simulator.h"

namespace vif::testing {

/// Where vif's rig configs are: $VIF_CONFIG_DIR when set, else the folder the build or the
/// installed package defines (VIF_SHIPPED_CONFIG_DIR, a compile definition of vif::testing),
/// else `config` under the working folder.
inline std::filesystem::path ShippedConfigDir() {
  if (const char* dir = std::getenv("VIF_CONFIG_DIR"); dir && *dir) return dir;
#ifdef VIF_SHIPPED_CONFIG_DIR
  return VIF_SHIPPED_CONFIG_DIR;
#else
  return "config";
#endif
}

/// A simulated flight: which rig, how long, which seed.
struct FlightFixture {
  std::string rig = "ardrone_sim.yaml";  ///< a config in ShippedConfigDir(), or a path
  double duration_s = 20.0;
  uint64_t seed = 1;
};

/// The fixture's config: the rig file with sim.duration_s and sim.seed set.
Config FixtureConfig(const FlightFixture& fixture);

/// Simulates the fixture's flight (the simulator's own aggressive indoor flight).
sim::Simulation SimulateFixture(const FlightFixture& fixture);

/// The true vehicle state at `t_ns` from the log's ground truth, in the body frame B of
/// `config` (imu.q_B_I). ω is not in the ground truth and is left zero. Throws
/// std::out_of_range when `t_ns` is outside the ground truth.
State TrueState(const FlightLog& log, const Config& config, int64_t t_ns);

}  // namespace vif::testing
