// vif calibrate-drag: fit the rotor-drag model (k1, accel x/y biases, thrust axis)
// to a log with ground-truth velocity.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "vif/calib/drag_calibration.h"
#include "vif/core/config.h"
#include "vif/io/euroc.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"

namespace vif::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    "Usage: vif calibrate-drag --log DIR [--config FILE] [--json FILE] [--write-config FILE]\n"
    "                          [--cutoff-hz F] [--start S] [--end S]\n"
    "\n"
    "Fits the rotor-drag model of the accelerometer, a_xy = -k1 v_B,xy + b_xy (body frame B,\n"
    "z along thrust), to a log with ground-truth velocity: k1 (1/s), the accelerometer x/y\n"
    "biases and the thrust axis in the IMU frame (the tilt of R_B_I), by least squares of the\n"
    "low-passed (zero-phase, --cutoff-hz, default 2 Hz) accelerometer x/y against the\n"
    "ground-truth body velocity. The thrust axis starts at the mean specific force and is\n"
    "refined with k1 and the biases by Gauss-Newton. B's heading about the thrust axis comes\n"
    "from --config's R_B_I (its x axis, e.g. the camera direction, is kept as close as\n"
    "possible); without --config from the IMU axes. Prints R^2 per axis and the residual\n"
    "sigma of the raw samples: the per-sample noise to put in model.accel_xy_sigma.\n"
    "--write-config writes --config (or the built-in defaults) with k1, R_B_I and\n"
    "accel_xy_sigma replaced (the camera stays where it is on the IMU); it replaces only a\n"
    "config vif wrote itself, never --config or a file inside the log. $LOG in --config\n"
    "stands for --log.\n"
    "\n"
    "JSON keys: k1, bias_xy [2], r2_xy [2], residual_std_xy [2], thrust_axis_imu [3],\n"
    "samples, then k1_std, lowpass_residual_std_xy, thrust_axis_angle_to_imu_xyz_deg, R_B_I,\n"
    "max_speed_xy_m_s, cutoff_hz, iterations.\n"
    "\n"
    "Examples:\n"
    "  vif calibrate-drag --log data/V1_01_easy\n"
    "  vif calibrate-drag --log data/V1_01_easy --config config/euroc.yaml --json drag.json \\\n"
    "                     --write-config my_rig.yaml\n"
    "  vif simulate --out /tmp/flight && vif calibrate-drag --log /tmp/flight --start 2\n"
    "\n"
    "Exit status: 0 ok, 1 bad input (log without ground truth, no horizontal motion,\n"
    "unreadable files), 2 usage.";

std::string Num(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

int Run(const Args& a) {
  const fs::path log_dir = a.Require("log");
  calib::DragFitOptions options;
  options.lowpass_cutoff_hz = a.GetDouble("cutoff-hz", options.lowpass_cutoff_hz);
  if (!(options.lowpass_cutoff_hz > 0)) throw UsageError("flag '--cutoff-hz' wants a positive frequency in Hz");
  if (a.Has("start")) {
    options.t_start_s = a.GetDouble("start", 0);
    if (*options.t_start_s < 0) throw UsageError("flag '--start' wants seconds >= 0");
  }
  if (a.Has("end")) {
    options.t_end_s = a.GetDouble("end", 0);
    if (!(*options.t_end_s > options.t_start_s.value_or(0)))
      throw UsageError("flag '--end' must be after --start (seconds from the first IMU sample)");
  }
  if (!fs::is_directory(log_dir))
    throw InputError(log_dir.string(), 0, "no such log folder (--log wants an ASL folder holding mav0/)");
  const std::string json_path = a.Has("json") ? a.OutputPath("json") : "";
  if (!json_path.empty()) io::CheckJsonOutput(json_path, "calibrate-drag", {log_dir, a.Get("config")});
  const std::string config_out = a.Has("write-config") ? a.OutputPath("write-config") : "";
  if (!config_out.empty()) io::CheckConfigOutput(config_out, kConfigHeaderLine, {log_dir, a.Get("config")});
  Config base;
  if (a.Has("config")) base = LoadConfig(a.Get("config"), log_dir);
  options.q_B_I_reference = base.imu.q_B_I;
  const FlightLog log = ReadFlightLog(log_dir);
  for (const auto& w : log.warnings) std::cerr << "vif calibrate-drag: warning: " << w << "\n";
  const calib::DragFit fit = calib::FitDrag(log, options);

  const Eigen::Vector3d& z = fit.thrust_axis_imu;
  const auto angle = [&](int k) { return std::acos(std::clamp(z[k], -1.0, 1.0)) * 180.0 / M_PI; };
  std::cout << "vif calibrate-drag: " << log_dir.string() << ": " << fit.samples << " IMU samples, low-pass "
            << Num(fit.cutoff_hz, 2) << " Hz, max horizontal speed " << Num(fit.max_speed_xy_m_s, 2) << " m/s\n"
            << "  k1              " << Num(fit.k1, 4) << " 1/s  (standard error " << Num(fit.k1_std, 4)
            << ", optimistic: low-passed samples are correlated)\n"
            << "  bias x, y (B)   " << Num(fit.bias_xy.x(), 4) << ", " << Num(fit.bias_xy.y(), 4) << " m/s^2\n"
            << "  thrust axis (I) [" << Num(z.x(), 5) << ", " << Num(z.y(), 5) << ", " << Num(z.z(), 5) << "]  ("
            << Num(angle(0), 2) << " deg from I x, " << Num(angle(1), 2) << " from I y, " << Num(angle(2), 2)
            << " from I z)\n"
            << "  R^2 x, y        " << Num(fit.r2_xy.x(), 3) << ", " << Num(fit.r2_xy.y(), 3) << "\n"
            << "  residual sigma  " << Num(fit.residual_std_xy.x(), 4) << ", " << Num(fit.residual_std_xy.y(), 4)
            << " m/s^2 per raw sample (model.accel_xy_sigma); low-passed " << Num(fit.lowpass_residual_std_xy.x(), 4)
            << ", " << Num(fit.lowpass_residual_std_xy.y(), 4) << "\n";
  if (!json_path.empty()) {
    json::Value j = calib::ToJson(fit);
    j["log"] = log_dir.string();
    io::WriteJsonOutput(j, json_path, "calibrate-drag", {log_dir, a.Get("config")});
    std::cout << "wrote " << json_path << "\n";
  }
  if (!config_out.empty()) {
    io::CheckConfigOutput(config_out, kConfigHeaderLine, {log_dir, a.Get("config")});
    WriteConfig(calib::ApplyDragFit(base, fit), config_out);
    std::cout << "wrote " << config_out << "\n";
  }
  return kExitOk;
}

}  // namespace

Command CalibrateDragCommand() {
  return {"calibrate-drag",
          "fit rotor drag k1, accel x/y biases and the thrust axis from a log with ground truth",
          kUsage,
          {{"log", true, "ASL/EuRoC folder with IMU and ground-truth velocity, required"},
           {"config", true, "rig config: heading reference for R_B_I and base for --write-config"},
           {"json", true, "write the fit as JSON to this file (atomically)"},
           {"write-config", true, "write the rig config with the fit applied to this file"},
           {"cutoff-hz", true, "low-pass cutoff in Hz (default 2)"},
           {"start", true, "use samples from S seconds after the first IMU sample"},
           {"end", true, "use samples up to S seconds after the first IMU sample"}},
          Run};
}

}  // namespace vif::cli
