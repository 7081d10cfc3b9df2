// vif compare: every estimator variant on one log, evaluated against its ground
// truth, with report.md, metrics.json and gnuplot plots.
#include <algorithm>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <set>
#include <sstream>

#include "commands.h"
#include "progress.h"
#include "vif/core/config.h"
#include "vif/io/euroc.h"
#include "vif/io/output_folder.h"
#include "vif/pipeline/compare.h"

namespace vif::cli {
namespace {

namespace fs = std::filesystem;

constexpr const char* kUsage =
    "Usage: vif compare --config FILE --log DIR --out DIR [--init-from-gt]\n"
    "                   [--align none|se3|sim3|posyaw] [--variants A,B,...] [--duration S]\n"
    "                   [--no-plots] [--quiet]\n"
    "\n"
    "Runs the estimator variants on the same log (default: all of ekf_drag, ekf_strapdown,\n"
    "ekf_drag_no_vision), evaluates each against the log's ground truth and writes into DIR:\n"
    "  <variant>/      each variant's run folder (trajectory.tum, states.csv, summary.json, ...)\n"
    "  metrics.json    one entry per variant with the `vif evaluate` keys and the timing\n"
    "  report.md       Table-1-style table (RMS x/y/z, ATE, rotation, time per image, realtime\n"
    "                  factor, coverage), NEES table, plots and provenance\n"
    "  plots/          position, velocity and attitude against ground truth with +-3 sigma\n"
    "                  error bounds per variant, NEES and a top view: PNGs rendered by gnuplot,\n"
    "                  with their data and scripts (re-render: cd DIR/plots && gnuplot X.gp)\n"
    "DIR is written beside itself first and swapped in when complete, and only when at least\n"
    "one variant succeeded; an existing DIR is replaced only if it is empty or a previous\n"
    "comparison (it holds .vif-output naming compare), never the log or the config (see\n"
    "README, Output folders). The estimate is aligned to the ground truth first (default\n"
    "posyaw; use none when the run starts from ground truth, as in simulation). $VIF_GNUPLOT names the gnuplot program "
    "(default gnuplot).\n"
    "\n"
    "Examples:\n"
    "  vif simulate --out /tmp/flight --duration 30\n"
    "  vif compare --config config/ardrone_sim.yaml --log /tmp/flight --out /tmp/cmp \\\n"
    "              --init-from-gt --align none\n"
    "  vif simulate --config config/euroc.yaml --from-log data/V1_01_easy --out /tmp/v101\n"
    "  vif compare --config config/euroc.yaml --log /tmp/v101 --out /tmp/cmp_v101 --variants ekf_drag\n"
    "\n"
    "Exit status: 0 ok (also when some variants failed: see the report), 1 bad input\n"
    "(config, log, output folder) or every variant failed, 2 usage.";

std::vector<Variant> ChooseVariants(const std::string& list) {
  const std::vector<Variant> all = DefaultVariants();
  if (list.empty() || list == "all") return all;
  std::string names;
  for (const auto& v : all) names += (names.empty() ? "" : ", ") + v.name;
  std::vector<Variant> out;
  std::set<std::string> seen;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto it = std::find_if(all.begin(), all.end(), [&](const Variant& v) { return v.name == item; });
    if (it == all.end())
      throw UsageError("flag '--variants': unknown variant '" + item + "' (known: " + names + ", or all)");
    if (!seen.insert(item).second) throw UsageError("flag '--variants' lists '" + item + "' twice");
    out.push_back(*it);
  }
  if (out.empty() || list.back() == ',')
    throw UsageError("flag '--variants' wants a comma-separated list of " + names + ", got '" + list + "'");
  return out;
}

int Run(const Args& a) {
  const fs::path config_path = a.Require("config");
  const fs::path log_dir = a.Require("log");
  const fs::path out = a.OutputPath("out");
  CompareOptions options;
  options.variants = ChooseVariants(a.Get("variants"));
  const std::string align = a.Get("align", "posyaw");
  const auto mode = eval::ParseAlignmentMode(align);
  if (!mode) throw UsageError("flag '--align' wants none, se3, sim3 or posyaw, got '" + align + "'");
  options.alignment = *mode;
  if (a.Has("duration")) {
    const double d = a.GetDouble("duration", 0);
    if (!(d > 0)) throw UsageError("flag '--duration' wants a positive number of seconds");
    options.run.duration_s = d;
  }
  io::CheckOutputFolder(out, "compare", {log_dir, config_path});  // before the long part
  const Config config = LoadConfig(config_path, log_dir);
  const FlightLog log = ReadFlightLog(log_dir, LogReadOptionsFor(config));
  options.run.init_from_ground_truth = a.Has("init-from-gt") || config.init.from_ground_truth;
  options.plots.enabled = !a.Has("no-plots");
  if (const char* gp = std::getenv("VIF_GNUPLOT")) options.plots.gnuplot = gp;
  options.config_name = config_path.string();
  options.generated_at = UtcTimestamp();
  for (const auto& w : log.warnings) std::cerr << "vif compare: warning: " << w << "\n";
  return RunComparison(options, out, a.Has("quiet"), "vif compare",
                       [&](const CompareOptions& o) { return Compare(config, log, o, out); });
}

}  // namespace

std::string UtcTimestamp() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

int RunComparison(CompareOptions options, const fs::path& out, bool quiet, const std::string& who,
                  const std::function<CompareResult(const CompareOptions&)>& compare) {
  ProgressBar bar(ProgressWanted(quiet));
  const size_t n = options.variants.size();
  options.run.quiet = quiet;
  options.run.progress = bar.Callback();
  options.on_variant = [&](size_t i, const Variant& v) {
    if (i > 0) bar.Finish();
    bar.Start("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + v.name);
  };
  const CompareResult result = compare(options);
  bar.Finish();
  std::cout << "\n" << ReportTable(result.variants) << "\n";
  for (const auto& r : result.variants) {
    if (r.ok()) continue;
    std::cerr << who << ": variant " << r.variant.name << " failed: " << r.error << "\n";
  }
  if (result.plots.attempted && !result.plots.rendered)
    std::cerr << who << ": warning: plots not rendered: " << result.plots.message << "\n";
  if (!AnyVariantOk(result)) {
    std::cerr << who << ": error: every variant failed; " << out.string() << " left as it was\n";
    return kExitBadInput;
  }
  std::cout << "report:  " << (out / "report.md").string() << "\n"
            << "metrics: " << (out / "metrics.json").string() << "\n";
  if (result.plots.rendered)
    std::cout << "plots:   " << (out / "plots").string() << " (" << result.plots.pngs.size() << " PNGs)\n";
  return kExitOk;
}

Command CompareCommand() {
  return {"compare",
          "run every estimator variant on one log; report, metrics and plots",
          kUsage,
          {{"config", true, "rig and estimator config (YAML), required"},
           {"log", true, "ASL/EuRoC folder holding mav0/ with ground truth, required"},
           {"out", true, "output folder (required; replaced only when complete)"},
           {"init-from-gt", false, "initialise every variant from the first ground-truth state"},
           {"align", true, "none | se3 | sim3 | posyaw (default posyaw)"},
           {"variants", true, "comma-separated subset of ekf_drag, ekf_strapdown, ekf_drag_no_vision"},
           {"duration", true, "use only the first S seconds of the log"},
           {"no-plots", false, "skip the plots"},
           {"quiet", false, "no progress bar"}},
          Run};
}

}  // namespace vif::cli
