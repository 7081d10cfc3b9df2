// Fuzzes the config loader. $LOG is a scratch log folder holding the IMU and camera
// sensor.yaml of the default config, so configs that refer to them load in full.
// A config that fails validation throws ConfigError, the loader's typed refusal.
#include "fuzz_input.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/sim/simulator.h"

namespace {

const std::filesystem::path& LogDir() {
  static const std::filesystem::path dir = [] {
    const vif::Config defaults;
    const auto& scratch = vif::fuzz::Scratch();
    scratch.Write("log/mav0/imu0/sensor.yaml", vif::ImuSensorYaml(defaults.imu));
    scratch.Write("log/mav0/cam0/sensor.yaml", vif::CameraSensorYaml(defaults.camera, defaults.imu));
    return scratch.path() / "log";
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    vif::LoadConfigFromString(vif::fuzz::AsText(data, size), "fuzz.yaml", LogDir());
  } catch (const vif::InputError&) {
  } catch (const vif::ConfigError&) {
  }
  return 0;
}
