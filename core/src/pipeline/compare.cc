#include "vif/pipeline/compare.h"

#include <cstdio>
#include <sstream>

#include "vif/core/error.h"
#include "vif/ekf/ekf.h"
#include "vif/io/json.h"

namespace vif {

Trajectory GroundTruthTrajectory(const FlightLog& log) {
  Trajectory t;
  for (const auto& g : log.ground_truth) {
    TrajectoryPose p;
    p.t_s = g.t_ns * 1e-9;
    p.p = g.p_W_I;
    p.q = g.q_W_I;
    t.poses.push_back(p);
  }
  return t;
}

std::vector<Variant> DefaultVariants() {
  return {{"ekf_drag", "ekf", ProcessModelKind::kDrag, true},
          {"ekf_strapdown", "ekf", ProcessModelKind::kStrapdown, true},
          {"ekf_drag_no_vision", "ekf", ProcessModelKind::kDrag, false}};
}

std::vector<VariantResult> Compare(const Config& config, const FlightLog& log,
                                   const CompareOptions& options,
                                   const std::filesystem::path& out_dir) {
  if (log.ground_truth.empty())
    throw InputError(log.root.string(), 0, "no ground truth (mav0/state_groundtruth_estimate0) to compare against");
  const Trajectory gt = GroundTruthTrajectory(log);
  std::vector<VariantResult> results;
  json::Value metrics = json::Value::Object();
  for (const Variant& v : options.variants) {
    Config c = config;
    c.model.kind = v.model;
    EkfOptions eo;
    eo.vision = v.vision;
    Ekf ekf(c, eo);
    VariantResult r;
    r.variant = v;
    r.run = RunEstimator(ekf, log, c, options.run);
    WriteRunFolder(r.run, log, c, out_dir / v.name);
    eval::EvaluationOptions eval;
    eval.alignment = options.alignment;
    r.evaluation = eval::Evaluate(gt, ToImuTrajectory(r.run.frames, c), eval);
    json::Value m = eval::ToJson(r.evaluation);
    json::Value timing = Summary(r.run, log)["timing"];
    m.Set("timing", timing);
    metrics.Set(v.name, m);
    results.push_back(std::move(r));
  }
  json::WriteFile(metrics, out_dir / "metrics.json");
  WriteFileAtomically(out_dir / "report.md",
                      "# vif comparison\n\nlog: " + log.root.string() + "\n\n" + ReportTable(results));
  return results;
}

std::string ReportTable(const std::vector<VariantResult>& results) {
  std::ostringstream s;
  s << "| estimator | RMS x (m) | RMS y (m) | RMS z (m) | ATE (m) | rot (deg) | ms/image median | p99 | realtime x | coverage |\n"
    << "|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& r : results) {
    const json::Value t = Summary(r.run, FlightLog{})["timing"];
    std::snprintf(buf, sizeof buf, "| %s | %.3f | %.3f | %.3f | %.3f | %.2f | %.3f | %.3f | %.0f | %.1f %% |\n",
                  r.variant.name.c_str(), r.evaluation.rms_xyz_m.x(), r.evaluation.rms_xyz_m.y(),
                  r.evaluation.rms_xyz_m.z(), r.evaluation.ate_m.rmse, r.evaluation.rotation_deg.rmse,
                  t["per_image"]["median_ms"].AsDouble(), t["per_image"]["p99_ms"].AsDouble(),
                  t["realtime_factor"].AsDouble(), 100 * r.evaluation.coverage);
    s << buf;
  }
  return s.str();
}

}  // namespace vif
