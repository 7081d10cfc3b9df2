// vif demo: simulate the built-in aggressive flight, compare the estimators on it.
#include <iostream>

#include "commands.h"
#include "vif/core/config.h"
#include "vif/pipeline/compare.h"
#include "vif/sim/simulator.h"

namespace vif::cli {

Command DemoCommand() {
  Command c;
  c.name = "demo";
  c.summary = "simulate the built-in flight and compare the estimators on it";
  c.usage =
      "Usage: vif demo [--out DIR]\n\n"
      "Simulates the built-in 60 s aggressive indoor flight with the AR.Drone rig\n"
      "(config/ardrone_sim.yaml), runs the estimators on it, evaluates them against\n"
      "the simulator's ground truth and prints the table. Default DIR: ./vif-demo.\n\n"
      "Example:\n  vif demo && cat vif-demo/report.md";
  c.flags = {{"out", true, "output folder (default ./vif-demo)"}};
  c.run = [](const Args& a) -> int {
    const std::filesystem::path out = a.Get("out", "vif-demo");
    const Config config = LoadConfig(std::filesystem::path(VIF_CONFIG_DIR) / "ardrone_sim.yaml");
    std::cout << "vif demo: simulating " << config.sim.duration_s << " s aggressive flight...\n";
    const sim::Simulation s = sim::Simulate(config);
    sim::WriteSimulation(s, out / "flight");
    CompareOptions options;
    options.variants = DefaultVariants();
    options.run.init_from_ground_truth = true;
    options.alignment = eval::AlignmentMode::kNone;
    const auto results = Compare(s.config, s.log, options, out);
    std::cout << "\n" << ReportTable(results) << "\nreport: " << (out / "report.md").string()
              << "\nmetrics: " << (out / "metrics.json").string() << "\n";
    return kExitOk;
  };
  return c;
}

}  // namespace vif::cli
