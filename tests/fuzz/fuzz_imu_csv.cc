// Fuzzes the imu0/data.csv reader.
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = vif::fuzz::Scratch().Write("imu0/data.csv", vif::fuzz::AsText(data, size));
  std::vector<std::string> warnings;
  try {
    vif::ReadImuCsv(file, 0.02, &warnings);
  } catch (const vif::InputError&) {
  }
  return 0;
}
