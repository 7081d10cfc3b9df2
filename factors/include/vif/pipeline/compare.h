#pragma once
/// \file
/// Runs several estimator variants on one log and evaluates each against the log's
/// ground truth: the library side of `vif compare`, `vif demo` and `vif bench`.
///
/// Output folder of Compare (written beside `out_dir` first, then swapped in; see
/// vif/io/output_folder.h for when an existing one is replaced):
/// - `<variant>/`: each variant's run folder (WriteRunFolder);
/// - `metrics.json`: one entry per variant with the evaluate keys (eval::ToJson) plus
///   `timing` (summary.json's), or `{"error": why}` for a variant that failed;
/// - `report.md`: a Table-1-style table, a consistency table, the plots, provenance;
/// - `plots/`: per variant `<variant>.dat` (columns in its header), gnuplot scripts
///   `<variant>_{position,velocity,attitude}.gp`, `nees.gp`, `trajectory_xy.gp`, and
///   the PNGs they render (when gnuplot runs).
///
/// Ground truth for the evaluation is the log's, interpolated (linear in p, v; slerp in
/// q) at every estimate stamp whose bracketing ground-truth states are at most 0.25 s
/// apart, merged with the ground truth's own stamps; estimates are associated with
/// these exactly (|Δt| < 1 µs), while the coverage still refers to the ground truth's span.
/// Estimates are IMU-frame poses \f$ T_{WI} = T_{WB} T_{BI} \f$ with their 6x6 covariance
/// ([δp world, δθ right in I]: \f$ P_{\theta\theta,I} = R_{IB} P_{\theta\theta} R_{IB}^\top \f$), so
/// metrics.json carries NEES.

#include <Eigen/Core>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vif/core/config.h"
#include "vif/eval/evaluate.h"
#include "vif/io/log_types.h"
#include "vif/pipeline/estimator.h"
#include "vif/pipeline/runner.h"

namespace vif {

/// Options of MakeEstimator that are not in Config.
struct EstimatorOptions {
  bool vision = true;  ///< false: inertial + drag only
};

/// The estimator names MakeEstimator knows, in the order they are listed to users.
std::vector<std::string> KnownEstimators();

/// A new estimator by name: "ekf", "smoother" (sliding window) or "batch".
/// \throws InputError (no file) naming the known estimators when `name` is not one.
std::unique_ptr<Estimator> MakeEstimator(const std::string& name, const Config& config,
                                         const EstimatorOptions& options = {});

/// One variant to run: which estimator, which process model, vision on or off.
struct Variant {
  std::string name;  ///< also the run folder's name
  std::string estimator = "ekf";
  ProcessModelKind model = ProcessModelKind::kDrag;
  bool vision = true;
};

/// How the plots are rendered.
struct PlotOptions {
  bool enabled = true;              ///< false: no plots/ folder at all
  std::string gnuplot = "gnuplot";  ///< program run as `<gnuplot> script.gp` inside plots/
};

/// What Compare does beyond the config and log.
struct CompareOptions {
  std::vector<Variant> variants;
  RunOptions run;  ///< shared by every variant (its `progress` is called for each)
  eval::AlignmentMode alignment = eval::AlignmentMode::kPosYaw;
  PlotOptions plots;
  /// Called before each variant runs, with its index in `variants` (progress labels).
  std::function<void(size_t index, const Variant& variant)> on_variant;
  std::string config_name;   ///< provenance: the config file given (report.md)
  std::string generated_at;  ///< provenance: date line of report.md; empty: none
};

/// One variant's outcome.
struct VariantResult {
  Variant variant;
  Config config;  ///< the effective config of this variant
  RunResult run;
  eval::EvaluationResult evaluation;
  std::string error;  ///< why the variant failed (run or evaluation); empty when it did not
  bool ok() const { return error.empty(); }
};

/// What rendering the plots did.
struct PlotReport {
  bool attempted = false;            ///< plots were enabled
  bool rendered = false;             ///< every script ran and every PNG exists
  std::string message;               ///< why not (gnuplot missing, a script failed), else empty
  std::vector<std::string> pngs;     ///< file names inside plots/ that were rendered
  std::vector<std::string> scripts;  ///< gnuplot scripts written inside plots/
};

/// Everything Compare produced.
struct CompareResult {
  std::vector<VariantResult> variants;
  PlotReport plots;
};

/// The IMU-frame ground-truth trajectory of a log (empty when it has none).
Trajectory GroundTruthTrajectory(const FlightLog& log);

/// The variants the estimators offer: EKF, sliding-window smoother and full batch with
/// the drag model (the paper's), EKF and smoother strapdown (the ablation without the
/// dynamic model), and EKF drag without vision. The batch has no covariance (marginals
/// of a whole-log problem are not computed), so its NEES and ±3σ bands are absent.
std::vector<Variant> DefaultVariants();

/// Runs every variant and writes the comparison (see the file comment) into the existing
/// folder `dir`, which the caller owns (no replacement rule applies here); `shown_dir` is
/// where the folder will be once in place, for messages. A variant whose run or evaluation
/// fails (EstimatorError, InputError) is reported with its error and does not stop the
/// others. Plots that cannot be rendered leave their data and scripts and a message in
/// the result. \throws InputError when the log has no ground truth.
CompareResult CompareInto(const Config& config, const FlightLog& log, const CompareOptions& options,
                          const std::filesystem::path& dir, const std::filesystem::path& shown_dir);

/// CompareInto as an output folder of kind "compare" (io::OutputFolder), all or nothing:
/// an existing `out_dir` is replaced only when it is empty or a previous comparison, never
/// when it holds or lies inside the log or the config file; and only when at least one
/// variant succeeded (AnyVariantOk), so a comparison where every variant failed leaves
/// `out_dir` as it was. \throws InputError when the log has no ground truth or the rule
/// refuses `out_dir`.
CompareResult Compare(const Config& config, const FlightLog& log, const CompareOptions& options,
                      const std::filesystem::path& out_dir);

/// Whether at least one variant of `result` succeeded.
bool AnyVariantOk(const CompareResult& result);

/// The Table-1-style table as Markdown: RMS x/y/z, ATE RMSE, rotation RMSE, time per
/// image (median, p99), realtime factor and coverage per variant.
std::string ReportTable(const std::vector<VariantResult>& results);

/// One row of a variant's plot data: estimate and ground truth at one frame stamp,
/// both in the ground truth's world G (estimate moved by the alignment T_GE).
/// Attitude is the body frame B's (ground truth: \f$ q_{WB} = q_{WI} q_{BI}^{-1} \f$) as ZYX
/// Euler angles, \f$ R = R_z(\psi) R_y(\vartheta) R_x(\varphi) \f$, in degrees.
/// σ's are first-order: position \f$ s^2 R_{GE} P_{pp} R_{GE}^\top \f$; world velocity
/// \f$ v_W = R_{WB} v_B \f$ with \f$ J = [R_{WB},\ -R_{WB}[v_B]_\times] \f$ on (δv, δθ), then
/// \f$ s^2 R_{GE}(\cdot)R_{GE}^\top \f$; Euler angles \f$ E^{-1} P_{\theta\theta} E^{-\top} \f$ with
/// RollPitchYawJacobian (exact to first order away from pitch ±90°).
struct SeriesRow {
  double t_s = 0;                        ///< since the log's first IMU sample (s)
  Eigen::Vector3d p_gt, p_est, sigma_p;  ///< m
  Eigen::Vector3d v_gt, v_est, sigma_v;  ///< world velocity, m/s
  /// Roll, pitch, yaw, continuous in time: the truth unwrapped, the estimate = truth + error.
  Eigen::Vector3d rpy_gt_deg, rpy_est_deg, sigma_rpy_deg;
  /// Estimate − truth; the angle errors start within ±180° and are then unwrapped in time
  /// (a drift past half a turn keeps growing instead of jumping).
  Eigen::Vector3d e_p, e_v, e_rpy_deg;
  /// NEES of position, world velocity and attitude (δθ = Log(R̂ᵀR) in B), 3 DoF each;
  /// NaN where the covariance block is not positive definite.
  double nees_p = 0, nees_v = 0, nees_theta = 0;
};

/// The plot rows of one run: every frame estimate whose stamp lies inside the ground
/// truth (bracketing states at most 0.25 s apart), in time order.
std::vector<SeriesRow> ComparisonSeries(const RunResult& run, const FlightLog& log, const Config& config,
                                        const eval::Similarity3& T_G_E);

/// \f$ E^{-1} \f$: maps a body-side rotation perturbation δθ (R → R Exp(δθ)) to the change
/// of the ZYX Euler angles [roll, pitch, yaw] of R (rad per rad).
Eigen::Matrix3d RollPitchYawJacobian(const Eigen::Matrix3d& R_W_B);

/// ZYX Euler angles [roll, pitch, yaw] of R (rad), each in (−π, π].
Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R_W_B);

}  // namespace vif
