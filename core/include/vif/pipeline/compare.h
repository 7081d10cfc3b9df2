#pragma once
/// \file
/// Runs several estimator variants on one log and evaluates each against the log's
/// ground truth: the library side of `vif compare` and `vif demo`.

#include <filesystem>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/eval/evaluate.h"
#include "vif/io/log_types.h"
#include "vif/pipeline/runner.h"

namespace vif {

/// One variant to run: which estimator, which process model, vision on or off.
struct Variant {
  std::string name;  ///< also the run folder's name
  std::string estimator = "ekf";
  ProcessModelKind model = ProcessModelKind::kDrag;
  bool vision = true;
};

struct CompareOptions {
  std::vector<Variant> variants;
  RunOptions run;
  eval::AlignmentMode alignment = eval::AlignmentMode::kPosYaw;
};

struct VariantResult {
  Variant variant;
  RunResult run;
  eval::EvaluationResult evaluation;
};

/// The IMU-frame ground-truth trajectory of a log (empty when it has none).
Trajectory GroundTruthTrajectory(const FlightLog& log);

/// The EKF variants the estimators offer: drag (the paper), strapdown (the ablation
/// without the dynamic model) and drag without vision.
std::vector<Variant> DefaultVariants();

/// Runs every variant, writes each run folder under `out_dir/<name>`, then
/// `out_dir/metrics.json` (one entry per variant, the evaluate keys) and
/// `out_dir/report.md` (a Table-1-style table). A variant that fails is reported
/// in the table with its error and does not stop the others.
/// \throws InputError when the log has no ground truth.
std::vector<VariantResult> Compare(const Config& config, const FlightLog& log,
                                   const CompareOptions& options,
                                   const std::filesystem::path& out_dir);

/// The report table as Markdown (also printed by `vif demo`).
std::string ReportTable(const std::vector<VariantResult>& results);

}  // namespace vif
