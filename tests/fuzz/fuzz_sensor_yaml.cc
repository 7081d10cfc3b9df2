// Fuzzes the EuRoC sensor.yaml readers: the same bytes as an IMU and as a camera file.
#include "fuzz_input.h"
#include "vif/core/error.h"
#include "vif/io/euroc.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto file = vif::fuzz::Scratch().Write("sensor.yaml", vif::fuzz::AsText(data, size));
  try {
    vif::ReadImuSensorYaml(file);
  } catch (const vif::InputError&) {
  }
  try {
    vif::ReadCameraSensorYaml(file);
  } catch (const vif::InputError&) {
  }
  return 0;
}
