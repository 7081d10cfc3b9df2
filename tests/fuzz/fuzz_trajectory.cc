// Fuzzes the trajectory reader (TUM and ASL layouts, told apart by the reader).
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/trajectory_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vif::TrajectoryFormat format;
  std::vector<std::string> warnings;
  try {
    vif::ParseTrajectory(vif::fuzz::AsText(data, size), "fuzz.txt", &format, &warnings);
  } catch (const vif::InputError&) {
  }
  return 0;
}
