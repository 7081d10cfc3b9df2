// Fuzzes what `vif simulate --replay FILE` does with FILE before flying: the trajectory
// reader, then the smoothing spline fitted to the recorded poses.
#include <Eigen/Geometry>

#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/trajectory_io.h"
#include "vif/sim/reference.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = vif::fuzz::Scratch().Write("replay.txt", vif::fuzz::AsText(data, size));
  try {
    const vif::Trajectory recorded = vif::ReadTrajectory(file);
    const vif::sim::SplineReference reference(recorded.poses, Eigen::Quaterniond::Identity(), file.string());
    reference.Evaluate(0.5 * reference.duration());
  } catch (const vif::InputError&) {
  }
  return 0;
}
