// vif demo: simulate the built-in aggressive flight, compare the estimators on it.
#include <cstdlib>
#include <iostream>

#include "commands.h"
#include "vif/core/config.h"
#include "vif/io/output_folder.h"
#include "vif/pipeline/compare.h"
#include "vif/sim/simulator.h"

namespace vif::cli {

Command DemoCommand() {
  Command c;
  c.name = "demo";
  c.summary = "simulate the built-in flight and compare the estimators on it";
  c.usage =
      "Usage: vif demo [--out DIR] [--duration S] [--no-plots] [--quiet]\n\n"
      "Simulates the built-in 60 s aggressive indoor flight with the AR.Drone rig\n"
      "(config/ardrone_sim.yaml, seed 1), runs every estimator variant on it from the\n"
      "simulator's ground truth, evaluates them without alignment and writes the\n"
      "comparison (report.md, metrics.json, plots/, one run folder per variant) and the\n"
      "simulated log (flight/) into DIR (default ./vif-demo). Prints the table and where\n"
      "the report is. DIR is written beside itself and swapped in when complete; an\n"
      "existing DIR is replaced only if it is empty or a previous demo (it holds\n"
      ".vif-output naming demo; see README, Output folders).\n\n"
      "Examples:\n"
      "  vif demo && less vif-demo/report.md\n"
      "  vif demo --out /tmp/demo --duration 20 --quiet\n\n"
      "Exit status: 0 ok, 1 the output folder cannot be written, 2 usage.";
  c.flags = {{"out", true, "output folder (default ./vif-demo)"},
             {"duration", true, "flight length in seconds (default 60)"},
             {"no-plots", false, "skip the plots"},
             {"quiet", false, "no progress bar"}};
  c.run = [](const Args& a) -> int {
    const std::filesystem::path out = a.OutputPath("out", "vif-demo");
    const std::filesystem::path config_path = std::filesystem::path(VIF_CONFIG_DIR) / "ardrone_sim.yaml";
    Config config = std::filesystem::exists(config_path) ? LoadConfig(config_path) : Config{};
    if (a.Has("duration")) {
      const double d = a.GetDouble("duration", 0);
      if (!(d > 2)) throw UsageError("flag '--duration' wants more than 2 seconds (the flight hovers for 1.5 s first)");
      config.sim.duration_s = d;
    }
    io::OutputFolder folder(out, "demo", {config.source_file});
    std::cout << "vif demo: simulating the " << config.sim.duration_s << " s aggressive flight...\n";
    sim::Simulation s = sim::Simulate(config);
    s.log.root = out / "flight";  // where the log is once the demo folder is in place
    CompareOptions options;
    options.variants = DefaultVariants();
    options.run.init_from_ground_truth = true;
    options.alignment = eval::AlignmentMode::kNone;
    options.plots.enabled = !a.Has("no-plots");
    if (const char* gp = std::getenv("VIF_GNUPLOT")) options.plots.gnuplot = gp;
    options.config_name = std::filesystem::exists(config_path) ? config_path.string() : "(built in)";
    options.generated_at = UtcTimestamp();
    const int status = RunComparison(options, out, a.Has("quiet"), "vif demo", [&](const CompareOptions& o) {
      CompareResult result = CompareInto(s.config, s.log, o, folder.staging(), folder.path());
      if (AnyVariantOk(result)) {
        sim::WriteSimulation(s, folder.staging() / "flight");
        folder.Commit();
      }
      return result;
    });
    if (status == kExitOk) std::cout << "flight:  " << (out / "flight").string() << " (the simulated log)\n";
    return status;
  };
  return c;
}

}  // namespace vif::cli
