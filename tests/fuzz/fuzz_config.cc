// Fuzzes the config loader. $LOG is a scratch log folder holding the EuRoC IMU and camera
// sensor.yaml of the sensor_yaml seed corpus, so configs that refer to them load in full.
// A config that fails validation throws ConfigError (an InputError), the loader's typed refusal.
#include <filesystem>

#include "fuzz_input.h"
#include "vif/core/config.h"
#include "vif/core/error.h"

namespace {

const std::filesystem::path& LogDir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path log = vif::fuzz::Scratch().path() / "log";
    const fs::path sensors = VIF_FUZZ_SENSOR_YAML_DIR;
    fs::create_directories(log / "mav0/imu0");
    fs::create_directories(log / "mav0/cam0");
    fs::copy_file(sensors / "valid_euroc_imu.yaml", log / "mav0/imu0/sensor.yaml",
                  fs::copy_options::overwrite_existing);
    fs::copy_file(sensors / "valid_euroc_cam0.yaml", log / "mav0/cam0/sensor.yaml",
                  fs::copy_options::overwrite_existing);
    return log;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    vif::LoadConfigFromString(vif::fuzz::AsText(data, size), "fuzz.yaml", LogDir());
  } catch (const vif::InputError&) {
    // A config that fails validation (ConfigError) or a file it names that is bad.
  }
  return 0;
}
