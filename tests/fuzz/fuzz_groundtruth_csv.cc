// Fuzzes the state_groundtruth_estimate0/data.csv reader (17 columns).
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = vif::fuzz::Scratch().Write("state_groundtruth_estimate0/data.csv", vif::fuzz::AsText(data, size));
  std::vector<std::string> warnings;
  try {
    vif::ReadGroundTruthCsv(file, &warnings);
  } catch (const vif::InputError&) {
  }
  return 0;
}
