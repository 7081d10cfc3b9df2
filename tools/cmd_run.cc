// vif run: one estimator over one flight log, into a run folder.
#include <iostream>

#include "commands.h"
#include "vif/core/config.h"
#include "vif/ekf/ekf.h"
#include "vif/io/euroc.h"
#include "vif/pipeline/runner.h"
#include "vif/smoother/smoother.h"

namespace vif::cli {

Command RunCommand() {
  Command c;
  c.name = "run";
  c.summary = "run an estimator over a flight log";
  c.usage =
      "Usage: vif run --estimator ekf|smoother|batch --config FILE --log DIR --out DIR\n"
      "               [--model drag|strapdown|constvel] [--init-from-gt] [--no-vision]\n"
      "               [--imu-rate] [--duration S]\n\n"
      "Writes DIR/trajectory.tum (IMU-frame pose in the world at every image), states.csv\n"
      "(full state and covariance diagonal), timing.csv, summary.json and config.yaml.\n\n"
      "Examples:\n"
      "  vif simulate --out /tmp/flight\n"
      "  vif run --estimator ekf --config config/ardrone_sim.yaml --log /tmp/flight --out /tmp/run\n"
      "  vif run --estimator ekf --config config/ardrone_sim.yaml --log /tmp/flight --out /tmp/run_sd \\\n"
      "          --model strapdown --init-from-gt";
  c.flags = {{"estimator", true, "ekf | smoother | batch"},
             {"config", true, "rig and estimator config (YAML)"},
             {"log", true, "ASL/EuRoC folder holding mav0/"},
             {"out", true, "run folder to write (replaced only when the run succeeds)"},
             {"model", true, "process model: drag (default) | strapdown | constvel"},
             {"init-from-gt", false, "initialise from the log's first ground-truth state"},
             {"no-vision", false, "inertial + drag only"},
             {"imu-rate", false, "write the trajectory at every IMU sample"},
             {"duration", true, "use only the first S seconds of the log"}};
  c.run = [](const Args& a) -> int {
    const std::string estimator = a.Require("estimator");
    if (estimator != "ekf" && estimator != "smoother" && estimator != "batch")
      throw UsageError("--estimator must be ekf, smoother or batch, got '" + estimator + "'");
    const std::filesystem::path log_dir = a.Require("log");
    const std::filesystem::path out = a.Require("out");
    Config config = LoadConfig(a.Require("config"), log_dir);
    if (a.Has("model")) config.model.kind = ParseProcessModelKind(a.Get("model"));
    if (a.Has("imu-rate")) config.ekf.output_imu_rate = true;
    RunOptions options;
    options.init_from_ground_truth = a.Has("init-from-gt") || config.init.from_ground_truth;
    options.output_imu_rate = config.ekf.output_imu_rate;
    if (a.Has("duration")) {
      const double d = a.GetDouble("duration", 0);
      if (!(d > 0)) throw UsageError("--duration must be positive");
      options.duration_s = d;
    }
    const FlightLog log = ReadFlightLog(log_dir);
    std::unique_ptr<Estimator> est;
    if (estimator == "ekf") {
      EkfOptions ekf_options;
      ekf_options.vision = !a.Has("no-vision");
      est = std::make_unique<Ekf>(config, ekf_options);
    } else {
      SmootherOptions so;
      so.vision = !a.Has("no-vision");
      so.batch = estimator == "batch";
      est = std::make_unique<Smoother>(config, so);
    }
    const RunResult result = RunEstimator(*est, log, config, options);
    WriteRunFolder(result, log, config, out);
    for (const auto& w : result.warnings) std::cerr << "warning: " << w << "\n";
    for (const auto& e : result.events) std::cerr << "degraded: " << e.kind << ": " << e.detail << "\n";
    std::cout << "vif run: " << estimator << " on " << log_dir.string() << ": " << result.frames.size()
              << " images, " << result.log_seconds << " s of log in " << result.wall_seconds
              << " s; wrote " << out.string() << "\n";
    return kExitOk;
  };
  return c;
}

}  // namespace vif::cli
