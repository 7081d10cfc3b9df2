// vif simulate: fly the simulated quadrotor (or take a real log) and write an ASL folder.
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <optional>
#include <vector>

#include "commands.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/frontend/renderer.h"  // --images
#include "vif/io/output_folder.h"
#include "vif/sim/simulator.h"

namespace vif::cli {
namespace {

namespace fs = std::filesystem;

const char* const kUsage =
    "Usage: vif simulate --out DIR [--config FILE [--log-dir DIR]] [--seed N]\n"
    "                    [--duration S] [--replay FILE | --from-log DIR]\n"
    "                    [--images [--motion-blur S] [--exposure-change A]]\n"
    "\n"
    "Simulates a quadrotor flight with rotor drag and writes an ASL/EuRoC folder:\n"
    "mav0/{imu0,cam0,features0,state_groundtruth_estimate0,landmarks0}/data.csv,\n"
    "imu0/sensor.yaml, cam0/sensor.yaml and the effective config as sim_config.yaml.\n"
    "The folder is written beside DIR first and renamed into place; an existing DIR is\n"
    "replaced only if it is empty or an earlier simulation (it holds .vif-output naming\n"
    "simulate), never a recorded log or an input (see README, Output folders).\n"
    "With --images the camera images of the textured room are rendered too, as\n"
    "mav0/cam0/data/<t>.png (8-bit gray), with the tracker's ground truth beside them\n"
    "(mav0/cam0/landmark_pixels.csv: noise-free landmark pixels; render.yaml); --motion-blur\n"
    "blurs over an exposure of S seconds, --exposure-change varies the gain by up to A.\n"
    "\n"
    "Modes:\n"
    "  (default)        the built-in aggressive indoor flight in a 4x4x3 m room:\n"
    "                   1.5 s still hover, then up to ~1.5 g and a few hundred deg/s\n"
    "  --replay FILE    fly a recorded trajectory (TUM .txt or ASL .csv, IMU-frame poses)\n"
    "                   through a smoothing spline; at most --duration seconds of it\n"
    "  --from-log DIR   keep a real log's IMU and ground truth, add synthetic landmarks\n"
    "                   and features at camera stamps (every N-th IMU stamp)\n"
    "\n"
    "Without --config: " VIF_CONFIG_DIR "/ardrone_sim.yaml (AR.Drone rig), or\n" VIF_CONFIG_DIR
    "/euroc.yaml with --from-log; built-in defaults when absent.\n"
    "$LOG in a config (e.g. euroc.yaml's sensor_yaml) stands for --log-dir, else --from-log.\n"
    "Same config and seed give byte-identical output.\n"
    "\n"
    "Examples:\n"
    "  vif simulate --out sim/aggressive --seed 3 --duration 30\n"
    "  vif simulate --config config/euroc.yaml --log-dir data/V1_01_easy \\\n"
    "               --replay data/ground_truth/V2_01_easy.csv --out sim/v201\n"
    "  vif simulate --config config/euroc.yaml --from-log data/V1_01_easy --out sim/v101_vision\n"
    "\n"
    "Exit status: 0 ok, 1 bad input (config, files), 2 usage.";

/// The config named by --config, else the default for the mode (see kUsage).
/// `$LOG` in the config stands for --log-dir, else for --from-log.
Config ChooseConfig(const Args& args, const std::optional<fs::path>& from_log) {
  std::optional<fs::path> log_dir = from_log;
  if (args.Has("log-dir")) log_dir = fs::path(args.Get("log-dir"));
  if (args.Has("config")) return LoadConfig(args.Get("config"), log_dir);
  const fs::path fallback = fs::path(VIF_CONFIG_DIR) / (from_log ? "euroc.yaml" : "ardrone_sim.yaml");
  if (fs::exists(fallback)) return LoadConfig(fallback, log_dir);
  return Config{};
}

std::string Fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

int Run(const Args& args) {
  const fs::path out = args.OutputPath("out");
  std::optional<fs::path> from_log;
  if (args.Has("from-log")) from_log = fs::path(args.Get("from-log"));
  if (from_log && args.Has("replay")) throw UsageError("--replay and --from-log exclude each other");
  if (from_log && args.Has("duration")) throw UsageError("--duration does not apply to --from-log (the log sets it)");
  const long long seed = args.GetInt("seed", 1);
  if (seed < 0) throw UsageError("--seed wants a non-negative integer");
  const double duration = args.GetDouble("duration", 0.0);
  if (args.Has("duration") && !(duration > 0)) throw UsageError("--duration wants a positive number of seconds");

  // Image rendering options.
  frontend::RenderOptions ro;
  ro.motion_blur_s = args.GetDouble("motion-blur", 0.0);
  ro.exposure_change = args.GetDouble("exposure-change", 0.0);
  if ((args.Has("motion-blur") || args.Has("exposure-change")) && !args.Has("images"))
    throw UsageError("--motion-blur and --exposure-change need --images");
  if (!(ro.motion_blur_s >= 0)) throw UsageError("--motion-blur wants a non-negative exposure in seconds");
  if (!(ro.exposure_change >= 0 && ro.exposure_change <= 0.9))
    throw UsageError("--exposure-change wants a relative amplitude in [0, 0.9]");

  if (from_log && !fs::is_directory(*from_log))
    throw InputError(from_log->string(), 0, "no such log folder (--from-log wants an ASL folder holding mav0/)");
  Config config = ChooseConfig(args, from_log);
  if (args.Has("seed")) config.sim.seed = static_cast<uint64_t>(seed);
  if (args.Has("duration")) {
    config.sim.duration_s = duration;
    for (const ConfigIssue& issue : ValidateConfig(config))
      if (issue.key == "sim.duration_s") throw UsageError("--duration " + issue.why.substr(0, issue.why.find(" (got")));
  }
  if (args.Has("replay")) {
    config.sim.trajectory = "replay";
    config.sim.replay_file = args.Get("replay");
  }

  // --log-dir is read through the config's $LOG; WriteSimulation knows the other inputs.
  std::vector<fs::path> more_inputs;
  if (args.Has("log-dir")) more_inputs.push_back(args.Get("log-dir"));
  std::vector<fs::path> inputs = more_inputs;
  inputs.insert(inputs.end(), {config.source_file, config.sim.replay_file, from_log.value_or(fs::path())});
  io::CheckOutputFolder(out, "simulate", inputs);  // before simulating, not after it

  sim::SimulationRequest request;
  request.from_log = from_log;
  const sim::Simulation result = sim::Simulate(config, request);
  // Shown before writing: the source log's warnings may explain a failure that follows.
  for (const std::string& w : result.log.warnings) std::cerr << "vif simulate: warning: " << w << "\n";
  // The camera images of the room are rendered into the folder before it is put in place.
  std::optional<frontend::RenderSummary> rendered;
  std::function<void(const fs::path&)> render;
  if (args.Has("images")) {
    ro.seed = config.sim.seed;
    render = [&](const fs::path& dir) { rendered = frontend::RenderFlightImages(result, dir, ro); };
  }
  sim::WriteSimulation(result, out, more_inputs, render);
  if (rendered)
    std::cout << "vif simulate: rendered " << rendered->images << " images into "
              << (out / "mav0" / "cam0" / "data").string() << " in " << Fixed(rendered->seconds, 1) << " s\n";

  const sim::SimulationStats& s = result.stats;
  const std::string mode = from_log ? "synthetic vision on " + from_log->string() : config.sim.trajectory + " flight";
  std::cout << "vif simulate: wrote " << out.string() << " (" << mode << ", " << Fixed(s.duration_s, 2) << " s, seed "
            << config.sim.seed << ")\n"
            << "  " << s.imu_samples << " IMU samples, " << s.images << " images at "
            << Fixed(result.config.camera.rate_hz, 3) << " Hz, " << s.landmarks
            << " landmarks, features per image: mean " << Fixed(s.mean_features_per_image, 1) << ", min "
            << s.min_features_per_image << "\n";
  if (!from_log) {
    const Eigen::Vector3d size = s.room.size();
    std::cout << "  max acceleration " << Fixed(s.max_accel_g, 2) << " g (specific force "
              << Fixed(s.max_specific_force_g, 2) << " g), max rate " << Fixed(s.max_rate_deg_s, 0)
              << " deg/s, max speed " << Fixed(s.max_speed_m_s, 2) << " m/s\n"
              << "  camera >= " << Fixed(s.min_camera_margin_m, 2) << " m inside the " << Fixed(size.x(), 1) << " x "
              << Fixed(size.y(), 1) << " x " << Fixed(size.z(), 1)
              << " m room, tracking error <= " << Fixed(s.max_tracking_error_m, 3) << " m";
    if (config.sim.trajectory == "replay") std::cout << ", spline fit RMS " << Fixed(s.replay_fit_rms_m, 4) << " m";
    std::cout << "\n";
  }
  return kExitOk;
}

}  // namespace

Command SimulateCommand() {
  return {"simulate",
          "simulate a quadrotor flight (IMU, camera features, ground truth) as an ASL folder",
          kUsage,
          {{"out", true, "output folder (required)"},
           {"config", true, "YAML config (default: see above)"},
           {"log-dir", true, "the folder $LOG in the config stands for"},
           {"seed", true, "random seed, overrides sim.seed"},
           {"duration", true, "flight length in seconds, overrides sim.duration_s"},
           {"replay", true, "fly this recorded trajectory (TUM or ASL)"},
           {"from-log", true, "real ASL log: keep IMU + ground truth, add synthetic vision"},
           {"images", false, "also render the camera images"},
           {"motion-blur", true, "with --images: exposure time blurred over (s)"},
           {"exposure-change", true, "with --images: relative gain variation, 0..0.9"}},
          Run};
}

}  // namespace vif::cli
