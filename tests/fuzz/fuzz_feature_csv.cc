// Fuzzes the features0/data.csv reader.
#include <string>
#include <vector>

#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = vif::fuzz::Scratch().Write("features0/data.csv", vif::fuzz::AsText(data, size));
  std::vector<std::string> warnings;
  try {
    vif::ReadFeatureCsv(file, &warnings);
  } catch (const vif::InputError&) {
  }
  return 0;
}
