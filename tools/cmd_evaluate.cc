// vif evaluate: trajectory accuracy of an estimate against ground truth
// (association, alignment, ATE, rotation error, RPE, NEES, coverage).
#include <cmath>
#include <cstdio>
#include <iostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.h"
#include "vif/eval/evaluate.h"
#include "vif/io/csv.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"
#include "vif/io/trajectory_io.h"

namespace vif::cli {
namespace {

constexpr const char* kUsage =
    "Usage: vif evaluate --gt FILE --est FILE [--align none|se3|sim3|posyaw]\n"
    "                    [--association nearest|greedy] [--max-dt S]\n"
    "                    [--rpe-lengths L1,L2,...|none] [--json FILE]\n"
    "\n"
    "Compares an estimated trajectory with ground truth and prints a table.\n"
    "Files are TUM ('t x y z qx qy qz qw', seconds) or ASL CSV (EuRoC pose or\n"
    "state ground truth, nanoseconds); the format is detected from the content.\n"
    "Association 'nearest' (default, as evo): each pose of the shorter trajectory\n"
    "takes the nearest stamp of the other within --max-dt (default 0.01 s);\n"
    "'greedy' (as the TUM benchmark): one-to-one, closest first, |dt| < --max-dt\n"
    "(default 0.02 s). The estimate is aligned to the ground truth first (default\n"
    "posyaw: translation + yaw, for gravity-aligned worlds). RPE is computed over\n"
    "sub-trajectories of the given travelled lengths in metres (default 1,2,5).\n"
    "--json writes the metrics with \"vif_output\": \"evaluate\"; an existing FILE is replaced\n"
    "only if it is such a file, never --gt or --est (see README, Output folders).\n"
    "\n"
    "Examples:\n"
    "  vif evaluate --gt mav0/state_groundtruth_estimate0/data.csv --est out/trajectory.tum\n"
    "  vif evaluate --gt groundtruth.txt --est estimate.txt --align se3 --max-dt 0.01 \\\n"
    "               --rpe-lengths 0.5,1 --json metrics.json\n"
    "  vif evaluate --gt gt.txt --est mono.txt --align sim3 --association greedy\n"
    "\n"
    "Exit status: 0 ok, 1 bad or unmatched input files, 2 bad flags.";

std::vector<double> ParseLengths(const std::string& text) {
  std::vector<double> out;
  if (text == "none") return out;
  std::set<std::string> seen;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t pos = 0;
    double v = 0;
    try {
      v = std::stod(item, &pos);
    } catch (const std::exception&) {
      pos = 0;
    }
    if (item.empty() || pos != item.size() || !std::isfinite(v) || !(v > 0))
      throw UsageError(
          "flag '--rpe-lengths' wants positive lengths in metres like 1,2,5 (or "
          "'none'), got '" +
          text + "'");
    if (!seen.insert(eval::RpeLengthKey(v)).second) throw UsageError("flag '--rpe-lengths' lists " + item + " twice");
    out.push_back(v);
  }
  if (out.empty() || text.back() == ',')
    throw UsageError(
        "flag '--rpe-lengths' wants positive lengths in metres like 1,2,5 (or "
        "'none'), got '" +
        text + "'");
  return out;
}

/// A number with `digits` decimals, or "-" when undefined.
std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string Pad(const std::string& s, size_t width) {
  return s.size() >= width ? s : std::string(width - s.size(), ' ') + s;
}

void PrintTable(const eval::EvaluationResult& r, const std::string& gt_path, TrajectoryFormat gt_format,
                const std::string& est_path, TrajectoryFormat est_format) {
  std::ostringstream o;
  o << "estimate      " << est_path << " (" << r.est_poses << " poses, " << ToString(est_format) << ")\n";
  o << "ground truth  " << gt_path << " (" << r.gt_poses << " poses, " << ToString(gt_format) << ")\n";
  o << "association   " << eval::ToString(r.association.method) << ", max dt "
    << io::FormatDouble(r.association.max_dt_s) << " s: " << r.pairs << " pairs, coverage "
    << Num(100.0 * r.coverage, 1) << " %\n";
  o << "alignment     " << eval::ToString(r.alignment) << " (scale " << Num(r.scale, 6) << "); sim3 scale "
    << (r.sim3_scale ? Num(*r.sim3_scale, 6) : std::string("undefined")) << "\n";
  o << "\n";
  const auto& a = r.ate_m;
  o << "ATE (m)       rmse " << Num(a.rmse, 6) << "  mean " << Num(a.mean, 6) << "  median " << Num(a.median, 6)
    << "  std " << Num(a.std, 6) << "  min " << Num(a.min, 6) << "  max " << Num(a.max, 6) << "  sse " << Num(a.sse, 6)
    << "\n";
  o << "  per axis    rms x " << Num(r.rms_xyz_m.x(), 6) << "  y " << Num(r.rms_xyz_m.y(), 6) << "  z "
    << Num(r.rms_xyz_m.z(), 6) << "\n";
  o << "rot (deg)     rmse " << Num(r.rotation_deg.rmse, 3) << "  mean " << Num(r.rotation_deg.mean, 3) << "  max "
    << Num(r.rotation_deg.max, 3) << "\n";
  if (!r.rpe.empty()) {
    o << "\nRPE  length (m)   pairs   rmse (m)   mean (m) median (m)    max (m)  rot rmse (deg)\n";
    for (const auto& s : r.rpe) {
      const auto& t = s.translation_m;
      o << "     " << Pad(io::FormatDouble(s.length_m), 10) << Pad(std::to_string(t.count), 8)
        << Pad(Num(t.rmse, 6), 11) << Pad(Num(t.mean, 6), 11) << Pad(Num(t.median, 6), 11) << Pad(Num(t.max, 6), 11)
        << Pad(Num(s.rotation_deg.rmse, 3), 16) << "\n";
    }
  }
  if (r.nees) {
    o << "\nNEES          pose " << Num(r.nees->pose_mean, 3) << " (ideal 6)  position "
      << Num(r.nees->position_mean, 3) << " (ideal 3)  rotation " << Num(r.nees->rotation_mean, 3) << " (ideal 3) over "
      << r.nees->count << " pairs";
    if (r.nees->skipped > 0) o << ", " << r.nees->skipped << " skipped (covariance not positive definite)";
    o << "\n";
  }
  std::cout << o.str();
}

int Run(const Args& args) {
  const std::string gt_path = args.Require("gt");
  const std::string est_path = args.Require("est");
  const std::string json_path = args.Has("json") ? args.OutputPath("json") : "";
  if (!json_path.empty()) io::CheckJsonOutput(json_path, "evaluate", {gt_path, est_path});

  eval::EvaluationOptions options;
  const std::string align = args.Get("align", "posyaw");
  const auto mode = eval::ParseAlignmentMode(align);
  if (!mode) throw UsageError("flag '--align' wants none, se3, sim3 or posyaw, got '" + align + "'");
  options.alignment = *mode;

  const std::string association = args.Get("association", "nearest");
  if (association == "nearest") {
    options.association.method = eval::AssociationMethod::kNearest;
  } else if (association == "greedy") {
    options.association.method = eval::AssociationMethod::kGreedyUnique;
  } else {
    throw UsageError("flag '--association' wants nearest or greedy, got '" + association + "'");
  }
  const double default_dt = options.association.method == eval::AssociationMethod::kNearest ? 0.01 : 0.02;
  options.association.max_dt_s = args.GetDouble("max-dt", default_dt);
  if (!(options.association.max_dt_s > 0))
    throw UsageError("flag '--max-dt' wants a positive number of seconds, got '" + args.Get("max-dt") + "'");
  options.rpe_lengths_m = ParseLengths(args.Get("rpe-lengths", "1,2,5"));
  options.gt_name = gt_path;
  options.est_name = est_path;

  TrajectoryFormat gt_format = TrajectoryFormat::kTum;
  TrajectoryFormat est_format = TrajectoryFormat::kTum;
  std::vector<std::string> warnings;
  const Trajectory gt = ReadTrajectory(gt_path, &gt_format, &warnings);
  const Trajectory est = ReadTrajectory(est_path, &est_format, &warnings);
  for (const auto& w : warnings) std::cerr << "vif evaluate: warning: " << w << "\n";
  const eval::EvaluationResult result = eval::Evaluate(gt, est, options);

  PrintTable(result, gt_path, gt_format, est_path, est_format);
  if (!json_path.empty()) {
    json::Value j = eval::ToJson(result);
    j["gt_file"] = gt_path;
    j["est_file"] = est_path;
    io::WriteJsonOutput(j, json_path, "evaluate", {gt_path, est_path});
    std::cout << "\nwrote " << json_path << "\n";
  }
  return kExitOk;
}

}  // namespace

Command EvaluateCommand() {
  return {"evaluate",
          "trajectory accuracy against ground truth (ATE, RPE, NEES)",
          kUsage,
          {{"gt", true, "ground-truth trajectory (TUM or ASL CSV), required"},
           {"est", true, "estimated trajectory (TUM or ASL CSV), required"},
           {"align", true, "none | se3 | sim3 | posyaw (default posyaw)"},
           {"association", true, "nearest (evo, default) | greedy (TUM benchmark)"},
           {"max-dt", true, "largest stamp difference in s (default 0.01 nearest, 0.02 greedy)"},
           {"rpe-lengths", true, "RPE lengths in m, comma separated, or none (default 1,2,5)"},
           {"json", true, "also write the metrics as JSON to this file (atomically; replaces only an earlier one)"}},
          Run};
}

}  // namespace vif::cli
