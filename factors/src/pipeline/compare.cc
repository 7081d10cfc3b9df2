#include "vif/pipeline/compare.h"
#include "vif/smoother/smoother.h"

#include <sys/wait.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <sstream>

#include "vif/core/chi2.h"
#include "vif/core/error.h"
#include "vif/core/so3.h"
#include "vif/ekf/ekf.h"
#include "vif/io/csv.h"
#include "vif/io/json.h"
#include "vif/io/output_folder.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

constexpr double kNsToS = 1e-9;
constexpr double kRadToDeg = 180.0 / M_PI;
/// Ground truth is interpolated only between states at most this far apart (s).
constexpr double kMaxGroundTruthGapS = 0.25;
/// Estimates and the ground truth interpolated at their stamps pair within this (s).
constexpr double kAssociationDtS = 1e-6;
const std::vector<double> kRpeLengthsM = {1.0, 2.0, 5.0};
/// Line colours of the variants in the plots, in variant order (then repeated).
const char* const kColours[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2"};

double Wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

/// Ground truth at `t_ns` when its bracketing states are at most kMaxGroundTruthGapS apart.
std::optional<GroundTruthState> GroundTruthAt(const std::vector<GroundTruthState>& gt, int64_t t_ns) {
  if (gt.empty() || t_ns < gt.front().t_ns || t_ns > gt.back().t_ns) return std::nullopt;
  const auto it =
      std::lower_bound(gt.begin(), gt.end(), t_ns, [](const GroundTruthState& g, int64_t t) { return g.t_ns < t; });
  if (it != gt.begin() && it->t_ns != t_ns && (it->t_ns - (it - 1)->t_ns) * kNsToS > kMaxGroundTruthGapS)
    return std::nullopt;
  return sim::InterpolateGroundTruth(gt, t_ns);
}

/// The log's ground truth (IMU frame) merged with its interpolation at `stamps_ns`.
Trajectory GroundTruthForEvaluation(const FlightLog& log, const std::vector<int64_t>& stamps_ns) {
  std::vector<GroundTruthState> states = log.ground_truth;
  for (const int64_t t : stamps_ns)
    if (const auto g = GroundTruthAt(log.ground_truth, t)) states.push_back(*g);
  std::stable_sort(states.begin(), states.end(),
                   [](const GroundTruthState& a, const GroundTruthState& b) { return a.t_ns < b.t_ns; });
  states.erase(std::unique(states.begin(), states.end(),
                           [](const GroundTruthState& a, const GroundTruthState& b) { return a.t_ns == b.t_ns; }),
               states.end());
  FlightLog merged;
  merged.ground_truth = std::move(states);
  return GroundTruthTrajectory(merged);
}

/// IMU-frame poses with 6x6 covariances [δp world, δθ right in I]; none when the
/// estimator writes none (the batch's are all zero).
Trajectory EstimateTrajectory(const std::vector<StateEstimate>& frames, const Config& config) {
  Trajectory t = ToImuTrajectory(frames, config);
  if (std::all_of(frames.begin(), frames.end(), [](const StateEstimate& e) { return e.P.isZero(0.0); })) return t;
  const Eigen::Matrix3d R_I_B = config.imu.q_B_I.normalized().toRotationMatrix().transpose();
  for (const auto& e : frames) {
    Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Zero();
    J.topLeftCorner<3, 3>().setIdentity();
    J.bottomRightCorner<3, 3>() = R_I_B;
    Eigen::Matrix<double, 6, 6> P;
    P.topLeftCorner<3, 3>() = e.P.block<3, 3>(Tangent::kP, Tangent::kP);
    P.topRightCorner<3, 3>() = e.P.block<3, 3>(Tangent::kP, Tangent::kTheta);
    P.bottomLeftCorner<3, 3>() = e.P.block<3, 3>(Tangent::kTheta, Tangent::kP);
    P.bottomRightCorner<3, 3>() = e.P.block<3, 3>(Tangent::kTheta, Tangent::kTheta);
    t.covariances.push_back(J * P * J.transpose());
  }
  return t;
}

/// δᵀ Σ⁻¹ δ, NaN when Σ is not positive definite.
double Mahalanobis(const Eigen::Vector3d& d, const Eigen::Matrix3d& S) {
  const Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (S + S.transpose()));
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::quiet_NaN();
  return d.dot(llt.solve(d));
}

Eigen::Vector3d SqrtDiagonal(const Eigen::Matrix3d& S) { return S.diagonal().cwiseMax(0.0).cwiseSqrt(); }

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string DataNumber(double v) {
  if (!std::isfinite(v)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Text safe inside a double-quoted gnuplot string.
std::string GnuplotText(const std::string& s) {
  std::string out;
  for (const char c : s)
    if (c != '"' && c != '\\' && c != '\n') out += c;
  return out;
}

std::string ReadText(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// Writes `<variant>.dat`: one line per SeriesRow, columns named in the header.
void WriteSeriesData(const std::vector<SeriesRow>& rows, const std::string& title, const fs::path& file) {
  std::ostringstream s;
  s << "# vif compare plot data: " << title << "\n"
    << "# columns: 1 t_s | 2-4 p_gt_xyz_m | 5-7 p_est_xyz_m | 8-10 sigma_p_xyz_m | 11-13 v_gt_W_xyz_m_s"
       " | 14-16 v_est_W_xyz_m_s | 17-19 sigma_v_xyz_m_s | 20-22 rpy_gt_deg | 23-25 rpy_est_deg"
       " | 26-28 sigma_rpy_deg | 29-31 e_p_xyz_m | 32-34 e_v_xyz_m_s | 35-37 e_rpy_deg"
       " | 38 nees_p | 39 nees_v | 40 nees_theta\n";
  for (const auto& r : rows) {
    s << DataNumber(r.t_s);
    for (const Eigen::Vector3d* v : {&r.p_gt, &r.p_est, &r.sigma_p, &r.v_gt, &r.v_est, &r.sigma_v, &r.rpy_gt_deg,
                                     &r.rpy_est_deg, &r.sigma_rpy_deg, &r.e_p, &r.e_v, &r.e_rpy_deg})
      for (int k = 0; k < 3; ++k) s << " " << DataNumber((*v)[k]);
    s << " " << DataNumber(r.nees_p) << " " << DataNumber(r.nees_v) << " " << DataNumber(r.nees_theta) << "\n";
  }
  io::WriteFileAtomic(file, s.str());
}

/// The common head of every script: PNG terminal (pngcairo when this gnuplot has it).
std::string ScriptHead(const std::string& what, const std::string& png, int width, int height) {
  std::ostringstream s;
  s << "# " << what << "\n# Generated by vif compare; re-render inside this folder with: gnuplot "
    << fs::path(png).replace_extension(".gp").string() << "\n"
    << "if (strstrt(GPVAL_TERMINALS, \"pngcairo\") > 0) {\n"
    << "  set terminal pngcairo size " << width << "," << height << " font \"sans,10\" noenhanced\n"
    << "} else {\n"
    << "  set terminal png size " << width << "," << height << " noenhanced\n"
    << "}\n"
    << "set encoding utf8\n"
    << "set output \"" << png << "\"\n"
    << "set datafile missing \"NaN\"\n"
    << "set grid\n"
    << "set autoscale xfix\n";
  return s.str();
}

/// A 3x2 multiplot: per axis, estimate vs truth (left) and error with ±3σ (right; the
/// band only when the variant has a covariance). Keys sit in headroom above the curves.
struct Quantity {
  std::string key;    ///< file suffix
  std::string title;  ///< e.g. "position (world, aligned)"
  std::string unit;
  int gt_col, est_col, sigma_col, err_col;
  std::array<std::string, 3> axes;
};

std::string QuantityScript(const std::string& variant, const std::string& colour, const Quantity& q,
                           const std::string& alignment, bool has_covariance) {
  const std::string dat = variant + ".dat";
  const std::string png = variant + "_" + q.key + ".png";
  std::ostringstream s;
  s << ScriptHead(variant + ": " + q.title + " against ground truth, errors" + (has_covariance ? " with ±3σ" : ""), png,
                  1500, 1000)
    << "set key top left horizontal\n"
    << "set offsets 0, 0, graph 0.2, 0\n"
    << "set multiplot layout 3,2 title \"" << GnuplotText(variant) << ": " << q.title << ", alignment " << alignment
    << "; error = estimate - truth"
    << (has_covariance ? ", band ±3σ from the estimate's covariance" : " (this estimator writes no covariance)")
    << "\"\n";
  for (int k = 0; k < 3; ++k) {
    s << (k == 2 ? "set xlabel \"t (s)\"\n" : "unset xlabel\n");
    s << "set ylabel \"" << q.axes[k] << " (" << q.unit << ")\"\n"
      << "plot \"" << dat << "\" using 1:" << q.gt_col + k
      << " with lines lw 2 lc rgb \"black\" title \"ground truth\", \\\n"
      << "     \"\" using 1:" << q.est_col + k << " with lines lw 1.5 lc rgb \"" << colour << "\" title \"estimate\"\n";
    s << "set ylabel \"" << q.axes[k] << " error (" << q.unit << ")\"\n"
      << "plot ";
    if (has_covariance)
      s << "\"" << dat << "\" using 1:(-3*$" << q.sigma_col + k << "):(3*$" << q.sigma_col + k
        << ") with filledcurves fc rgb \"#f6c9c4\" fs solid 1.0 noborder title \"±3σ\", \\\n     ";
    s << "\"" << dat << "\" using 1:" << q.err_col + k << " with lines lw 1.5 lc rgb \"" << colour
      << "\" title \"error\", \\\n"
      << "     0 with lines lw 1 lc rgb \"gray50\" notitle\n";
  }
  s << "unset multiplot\n";
  return s.str();
}

std::string NeesScript(const std::vector<std::string>& variants) {
  const double lo = Chi2Quantile(0.025, 3), hi = Chi2Quantile(0.975, 3);
  std::ostringstream s;
  s << ScriptHead("NEES per frame of every variant (3 DoF each)", "nees.png", 1400, 1100)
    << "set key top left horizontal\n"
    << "set logscale y\n"
    << "set format y \"%g\"\n"
    << "set yrange [1e-3:*]\n"
    << "set offsets 0, 0, graph 0.15, 0\n"
    << "set multiplot layout 3,1 title \"NEES per frame (ideal mean 3; dotted: 95% band of one chi2(3) sample, ["
    << Fixed(lo, 3) << ", " << Fixed(hi, 2) << "])\"\n";
  const char* names[] = {"position NEES", "velocity NEES", "attitude NEES"};
  for (int k = 0; k < 3; ++k) {
    s << (k == 2 ? "set xlabel \"t (s)\"\n" : "unset xlabel\n") << "set ylabel \"" << names[k] << "\"\n"
      << "plot 3 with lines dt 2 lw 1.5 lc rgb \"black\" title \"ideal 3\", \\\n"
      << "     " << lo << " with lines dt 3 lc rgb \"gray40\" notitle, \\\n"
      << "     " << hi << " with lines dt 3 lc rgb \"gray40\" notitle";
    for (size_t v = 0; v < variants.size(); ++v)
      s << ", \\\n     \"" << variants[v] << ".dat\" using 1:" << 38 + k << " with lines lw 1.2 lc rgb \""
        << kColours[v % std::size(kColours)] << "\" title \"" << GnuplotText(variants[v]) << "\"";
    s << "\n";
  }
  s << "unset multiplot\n";
  return s.str();
}

std::string TrajectoryScript(const std::vector<std::string>& variants) {
  std::ostringstream s;
  s << ScriptHead("top view of every variant against ground truth", "trajectory_xy.png", 1000, 1000)
    << "set key top left\nset size ratio -1\nset xlabel \"x (m)\"\nset ylabel \"y (m)\"\n"
    << "set title \"top view, world frame of the ground truth (estimates aligned)\"\n"
    << "plot \"" << variants.front() << ".dat\" using 2:3 with lines lw 2.5 lc rgb \"black\" title \"ground truth\"";
  for (size_t v = 0; v < variants.size(); ++v)
    s << ", \\\n     \"" << variants[v] << ".dat\" using 5:6 with lines lw 1.2 lc rgb \""
      << kColours[v % std::size(kColours)] << "\" title \"" << GnuplotText(variants[v]) << "\"";
  s << "\n";
  return s.str();
}

/// Writes every variant's data and scripts into `dir`; returns the script file names.
std::vector<std::string> WritePlotFiles(const std::vector<VariantResult>& results, const FlightLog& log,
                                        const std::string& alignment, const fs::path& dir) {
  fs::create_directories(dir);
  const std::vector<Quantity> quantities = {
      {"position", "position, world frame", "m", 2, 5, 8, 29, {"x", "y", "z"}},
      {"velocity", "velocity, world frame", "m/s", 11, 14, 17, 32, {"v_x", "v_y", "v_z"}},
      {"attitude", "attitude of the body frame B, ZYX Euler angles", "deg", 20, 23, 26, 35, {"roll", "pitch", "yaw"}}};
  std::vector<std::string> scripts, plotted;
  for (size_t v = 0; v < results.size(); ++v) {
    const VariantResult& r = results[v];
    if (!r.ok()) continue;
    const std::vector<SeriesRow> rows = ComparisonSeries(r.run, log, r.config, r.evaluation.transform);
    if (rows.empty()) continue;
    WriteSeriesData(rows, r.variant.name, dir / (r.variant.name + ".dat"));
    plotted.push_back(r.variant.name);
    for (const Quantity& q : quantities) {
      const std::string name = r.variant.name + "_" + q.key + ".gp";
      io::WriteFileAtomic(dir / name, QuantityScript(r.variant.name, kColours[v % std::size(kColours)], q, alignment,
                                                     r.evaluation.nees.has_value()));
      scripts.push_back(name);
    }
  }
  if (!plotted.empty()) {
    io::WriteFileAtomic(dir / "nees.gp", NeesScript(plotted));
    io::WriteFileAtomic(dir / "trajectory_xy.gp", TrajectoryScript(plotted));
    scripts.push_back("nees.gp");
    scripts.push_back("trajectory_xy.gp");
  }
  return scripts;
}

/// Runs gnuplot on each script inside `dir`. `shown_dir` is where the user will find them.
PlotReport RenderPlots(const fs::path& dir, const std::vector<std::string>& scripts, const std::string& gnuplot,
                       const fs::path& shown_dir) {
  PlotReport report;
  report.attempted = true;
  report.scripts = scripts;
  const std::string how = "render them with: cd " + shown_dir.string() + " && for f in *.gp; do gnuplot \"$f\"; done";
  if (scripts.empty()) {
    report.message = "nothing to plot (no variant has estimates inside the ground truth)";
    return report;
  }
  const int probe = std::system((ShellQuote(gnuplot) + " --version >/dev/null 2>&1").c_str());
  if (probe == -1 || !WIFEXITED(probe) || WEXITSTATUS(probe) != 0) {
    report.message = "gnuplot was not found or does not run ('" + gnuplot +
                     "'); install it (Debian package gnuplot-nox). The plot data and scripts are in " +
                     shown_dir.string() + "; " + how;
    return report;
  }
  const fs::path log_file = dir / "gnuplot.log";
  for (const std::string& script : scripts) {
    const std::string cmd = "cd " + ShellQuote(dir.string()) + " && " + ShellQuote(gnuplot) + " " + ShellQuote(script) +
                            " > gnuplot.log 2>&1";
    const int status = std::system(cmd.c_str());
    const fs::path png = dir / fs::path(script).replace_extension(".png");
    std::error_code ec;
    const bool made = fs::exists(png) && fs::file_size(png, ec) > 0;
    if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0 || !made) {
      std::string out = ReadText(log_file);
      if (out.size() > 600) out = out.substr(0, 600) + "...";
      report.message = "gnuplot failed on " + script + " (exit status " +
                       std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "): " + out +
                       " The data and scripts are in " + shown_dir.string() + " (see gnuplot.log there).";
      return report;
    }
    report.pngs.push_back(png.filename().string());
  }
  fs::remove(log_file);
  report.rendered = true;
  return report;
}

std::string ConsistencyTable(const std::vector<VariantResult>& results) {
  std::ostringstream s;
  s << "| estimator | NEES position (ideal 3) | NEES rotation (ideal 3) | NEES pose (ideal 6) | frames | "
       "frames with vision update | features initialised | zero-velocity updates | IMU readings gated | "
       "degraded events |\n"
    << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.ok()) {
      s << "| " << r.variant.name << " | failed | - | - | - | - | - | - | - | - |\n";
      continue;
    }
    int updates = 0, initialised = 0;
    for (const auto& rep : r.run.reports) {
      updates += rep.vision_update ? 1 : 0;
      initialised += rep.initialised;
    }
    const auto counter = [&](const std::string& name) -> std::string {
      for (const auto& [k, v] : r.run.estimator_counters)
        if (k == name) return std::to_string(v);
      return "-";
    };
    const auto degraded = std::count_if(r.run.events.begin(), r.run.events.end(),
                                        [](const RunEvent& e) { return e.kind != "standstill"; });
    const auto& n = r.evaluation.nees;
    s << "| " << r.variant.name << " | " << (n ? Fixed(n->position_mean, 2) : "-") << " | "
      << (n ? Fixed(n->rotation_mean, 2) : "-") << " | " << (n ? Fixed(n->pose_mean, 2) : "-") << " | "
      << r.run.frames.size() << " | " << updates << " | " << initialised << " | " << counter("standstill_updates")
      << " | " << counter("imu_readings_gated") << " | " << degraded << " |\n";
  }
  return s.str();
}

std::string Report(const std::vector<VariantResult>& results, const PlotReport& plots, const FlightLog& log,
                   const CompareOptions& options) {
  std::ostringstream s;
  s << "# vif comparison\n\n"
    << "Estimator variants run on the same log and evaluated against its ground truth.\n\n"
    << ReportTable(results) << "\n"
    << "RMS x/y/z and ATE: IMU-frame position error after `" << eval::ToString(options.alignment)
    << "` alignment (m). Rotation: RMSE of the rotation error (deg). Time per image: wall time "
       "of one camera cycle (the IMU steps since the last image and the vision update) on this "
       "machine, median and 99th percentile (ms). Realtime x: log time / wall time. Coverage: "
       "part of the ground truth's time span with estimates.\n\n";
  for (const auto& r : results)
    if (!r.ok()) s << "- **" << r.variant.name << " failed:** " << r.error << "\n";
  s << "\n## Consistency\n\n"
    << ConsistencyTable(results) << "\n"
    << "NEES means over the frames: position and rotation 3 DoF, pose 6 DoF; a consistent "
       "filter's are close to the ideal.\n\n## Plots\n\n";
  if (!plots.attempted) {
    s << "Plots were not requested.\n\n";
  } else if (!plots.rendered) {
    s << "Plots were not rendered: " << plots.message << "\n\n";
  } else {
    s << "Per variant: position, velocity and attitude against ground truth (left) and their "
         "errors with ±3σ bounds from the estimate's covariance (right). Attitude is the body "
         "frame's ZYX roll/pitch/yaw; its σ maps the body-side rotation covariance through the "
         "Euler-rate Jacobian (first order). Data and gnuplot scripts are in `plots/`.\n\n";
    s << "![top view](plots/trajectory_xy.png)\n\n![NEES](plots/nees.png)\n\n";
    for (const auto& r : results) {
      if (!r.ok()) continue;
      s << "### " << r.variant.name << "\n\n";
      for (const char* q : {"position", "velocity", "attitude"})
        s << "![" << r.variant.name << " " << q << "](plots/" << r.variant.name << "_" << q << ".png)\n";
      s << "\n";
    }
  }
  s << "## Provenance\n\n"
    << "- vif " << VIF_VERSION << "\n"
    << "- config: " << (options.config_name.empty() ? "(built in)" : options.config_name) << "\n"
    << "- log: " << log.root.string() << " (" << log.imu.size() << " IMU samples, "
    << std::max(log.images.size(), log.features.size()) << " images, " << log.ground_truth.size()
    << " ground-truth states)\n"
    << "- initialisation: "
    << (options.run.initial                  ? "given"
        : options.run.init_from_ground_truth ? "from ground truth"
                                             : "static start")
    << (options.run.duration_s ? ", first " + Fixed(*options.run.duration_s, 1) + " s of the log" : "") << "\n"
    << "- alignment: " << eval::ToString(options.alignment) << "\n";
  for (const auto& r : results)
    s << "- " << r.variant.name << ": estimator " << r.variant.estimator << ", model " << ToString(r.variant.model)
      << ", vision " << (r.variant.vision ? "on" : "off") << "\n";
  if (!options.generated_at.empty()) s << "\nGenerated " << options.generated_at << "\n";
  return s.str();
}

}  // namespace

std::vector<std::string> KnownEstimators() { return {"ekf", "smoother", "batch"}; }

std::unique_ptr<Estimator> MakeEstimator(const std::string& name, const Config& config,
                                         const EstimatorOptions& options) {
  if (name == "ekf") {
    EkfOptions eo;
    eo.vision = options.vision;
    return std::make_unique<Ekf>(config, eo);
  }
  if (name == "smoother" || name == "batch") {
    SmootherOptions so;
    so.vision = options.vision;
    so.batch = name == "batch";
    return std::make_unique<Smoother>(config, so);
  }
  std::string known;
  for (const auto& k : KnownEstimators()) known += (known.empty() ? "" : ", ") + k;
  throw InputError("", 0, "unknown estimator '" + name + "'; this build knows: " + known);
}

Trajectory GroundTruthTrajectory(const FlightLog& log) {
  Trajectory t;
  for (const auto& g : log.ground_truth) {
    TrajectoryPose p;
    p.t_s = g.t_ns * kNsToS;
    p.p = g.p_W_I;
    p.q = g.q_W_I;
    t.poses.push_back(p);
  }
  return t;
}

std::vector<Variant> DefaultVariants() {
  return {{"ekf_drag", "ekf", ProcessModelKind::kDrag, true},
          {"smoother_drag", "smoother", ProcessModelKind::kDrag, true},
          {"batch_drag", "batch", ProcessModelKind::kDrag, true},
          {"ekf_strapdown", "ekf", ProcessModelKind::kStrapdown, true},
          {"smoother_strapdown", "smoother", ProcessModelKind::kStrapdown, true},
          {"ekf_drag_no_vision", "ekf", ProcessModelKind::kDrag, false}};
}

Eigen::Vector3d RollPitchYaw(const Eigen::Matrix3d& R) {
  return {std::atan2(R(2, 1), R(2, 2)), std::asin(std::clamp(-R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0))};
}

Eigen::Matrix3d RollPitchYawJacobian(const Eigen::Matrix3d& R_W_B) {
  // ω_B = E [φ̇, θ̇, ψ̇]ᵀ with E = [1, 0, -sθ; 0, cφ, sφ cθ; 0, -sφ, cφ cθ]; this is E⁻¹.
  const Eigen::Vector3d rpy = RollPitchYaw(R_W_B);
  const double sr = std::sin(rpy[0]), cr = std::cos(rpy[0]);
  const double tp = std::tan(rpy[1]), cp = std::cos(rpy[1]);
  Eigen::Matrix3d E_inv;
  E_inv << 1, sr * tp, cr * tp, 0, cr, -sr, 0, sr / cp, cr / cp;
  return E_inv;
}

std::vector<SeriesRow> ComparisonSeries(const RunResult& run, const FlightLog& log, const Config& config,
                                        const eval::Similarity3& T) {
  std::vector<SeriesRow> rows;
  if (log.imu.empty()) return rows;
  const int64_t t0 = log.imu.front().t_ns;
  const Eigen::Matrix3d R_B_I = config.imu.q_B_I.normalized().toRotationMatrix();
  const double s2 = T.scale * T.scale;
  Eigen::Vector3d prev_gt = Eigen::Vector3d::Zero(), unwrapped_gt = Eigen::Vector3d::Zero();
  Eigen::Vector3d prev_err = Eigen::Vector3d::Zero(), unwrapped_err = Eigen::Vector3d::Zero();
  for (const StateEstimate& e : run.frames) {
    const auto g = GroundTruthAt(log.ground_truth, e.t_ns);
    if (!g) continue;
    SeriesRow r;
    r.t_s = (e.t_ns - t0) * kNsToS;
    const Eigen::Matrix3d R_W_B = e.x.q_W_B.normalized().toRotationMatrix();
    const Eigen::Matrix3d R_G_B = T.R_G_E * R_W_B;
    const Eigen::Matrix3d R_G_B_gt = g->q_W_I.normalized().toRotationMatrix() * R_B_I.transpose();

    r.p_gt = g->p_W_I;
    r.p_est = T.Apply(e.x.p_W_B);
    const Eigen::Matrix3d P_p = s2 * T.R_G_E * e.P.block<3, 3>(Tangent::kP, Tangent::kP) * T.R_G_E.transpose();
    r.sigma_p = SqrtDiagonal(P_p);

    r.v_gt = g->v_W;
    r.v_est = T.scale * T.R_G_E * R_W_B * e.x.v_B;
    Eigen::Matrix<double, 3, 6> Jv;
    Jv.leftCols<3>() = R_W_B;
    Jv.rightCols<3>() = -R_W_B * Hat<double>(e.x.v_B);
    const Eigen::Matrix<double, 6, 6> P_vt = e.P.block<6, 6>(Tangent::kV, Tangent::kV);
    const Eigen::Matrix3d P_v = s2 * T.R_G_E * Jv * P_vt * Jv.transpose() * T.R_G_E.transpose();
    r.sigma_v = SqrtDiagonal(P_v);

    const Eigen::Matrix3d P_t = e.P.block<3, 3>(Tangent::kTheta, Tangent::kTheta);
    const Eigen::Vector3d rpy_gt = RollPitchYaw(R_G_B_gt);
    const Eigen::Vector3d rpy_est = RollPitchYaw(R_G_B);
    const Eigen::Matrix3d Je = RollPitchYawJacobian(R_G_B);
    r.sigma_rpy_deg = kRadToDeg * SqrtDiagonal(Je * P_t * Je.transpose());
    for (int k = 0; k < 3; ++k) {
      const double err = Wrap(rpy_est[k] - rpy_gt[k]);
      unwrapped_gt[k] = rows.empty() ? rpy_gt[k] : unwrapped_gt[k] + Wrap(rpy_gt[k] - prev_gt[k]);
      unwrapped_err[k] = rows.empty() ? err : unwrapped_err[k] + Wrap(err - prev_err[k]);
      prev_err[k] = err;
      r.rpy_gt_deg[k] = kRadToDeg * unwrapped_gt[k];
      r.rpy_est_deg[k] = kRadToDeg * (unwrapped_gt[k] + unwrapped_err[k]);
      r.e_rpy_deg[k] = kRadToDeg * unwrapped_err[k];
    }
    prev_gt = rpy_gt;

    r.e_p = r.p_est - r.p_gt;
    r.e_v = r.v_est - r.v_gt;
    r.nees_p = Mahalanobis(r.e_p, P_p);
    r.nees_v = Mahalanobis(r.e_v, P_v);
    const Eigen::Vector3d d_theta = LogQuat<double>(Eigen::Quaterniond(R_G_B.transpose() * R_G_B_gt));
    r.nees_theta = Mahalanobis(d_theta, P_t);
    rows.push_back(r);
  }
  return rows;
}

CompareResult CompareInto(const Config& config, const FlightLog& log, const CompareOptions& options,
                          const fs::path& dir, const fs::path& shown_dir) {
  if (log.ground_truth.empty())
    throw InputError(log.root.string(), 0,
                     "no ground truth (mav0/state_groundtruth_estimate0/data.csv) to compare against");
  if (options.variants.empty()) throw InputError("Compare: no variants given");
  CompareResult result;
  json::Value metrics = json::Value::object();
  for (size_t i = 0; i < options.variants.size(); ++i) {
    const Variant& v = options.variants[i];
    if (options.on_variant) options.on_variant(i, v);
    VariantResult r;
    r.variant = v;
    r.config = config;
    r.config.model.kind = v.model;
    try {
      EstimatorOptions eo;
      eo.vision = v.vision;
      const std::unique_ptr<Estimator> estimator = MakeEstimator(v.estimator, r.config, eo);
      r.run = RunEstimator(*estimator, log, r.config, options.run);
      WriteRunFolder(r.run, log, r.config, dir / v.name);
      std::vector<int64_t> stamps;
      for (const auto& f : r.run.frames) stamps.push_back(f.t_ns);
      eval::EvaluationOptions eo_eval;
      eo_eval.alignment = options.alignment;
      eo_eval.association.max_dt_s = kAssociationDtS;
      eo_eval.rpe_lengths_m = kRpeLengthsM;
      eo_eval.gt_name = log.root.string() + " ground truth";
      eo_eval.est_name = v.name;
      r.evaluation =
          eval::Evaluate(GroundTruthForEvaluation(log, stamps), EstimateTrajectory(r.run.frames, r.config), eo_eval);
      json::Value m = eval::ToJson(r.evaluation);
      m["timing"] = Summary(r.run, log).at("timing");
      metrics[v.name] = m;
    } catch (const EstimatorError& e) {
      r.error = e.what();
    } catch (const InputError& e) {
      r.error = e.what();
    }
    if (!r.ok()) {
      json::Value m = json::Value::object();
      m["error"] = r.error;
      metrics[v.name] = m;
    }
    result.variants.push_back(std::move(r));
  }
  json::WriteFile(metrics, dir / "metrics.json");
  if (options.plots.enabled) {
    const std::vector<std::string> scripts =
        WritePlotFiles(result.variants, log, eval::ToString(options.alignment), dir / "plots");
    result.plots = RenderPlots(dir / "plots", scripts, options.plots.gnuplot, shown_dir / "plots");
  }
  io::WriteFileAtomic(dir / "report.md", Report(result.variants, result.plots, log, options));
  return result;
}

CompareResult Compare(const Config& config, const FlightLog& log, const CompareOptions& options,
                      const fs::path& out_dir) {
  io::OutputFolder out(out_dir, "compare", {log.root, config.source_file});
  CompareResult result = CompareInto(config, log, options, out.staging(), out.path());
  if (AnyVariantOk(result)) out.Commit();
  return result;
}

bool AnyVariantOk(const CompareResult& result) {
  return std::any_of(result.variants.begin(), result.variants.end(), [](const VariantResult& r) { return r.ok(); });
}

std::string ReportTable(const std::vector<VariantResult>& results) {
  std::ostringstream s;
  s << "| estimator | RMS x (m) | RMS y (m) | RMS z (m) | ATE (m) | sim3 scale | rot (deg) | "
       "ms/image median | ms/image p99 | realtime x | coverage |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.ok()) {
      s << "| " << r.variant.name << " | failed | - | - | - | - | - | - | - | - | - |\n";
      continue;
    }
    const json::Value t = Summary(r.run, FlightLog{}).at("timing");
    const auto& e = r.evaluation;
    s << "| " << r.variant.name << " | " << Fixed(e.rms_xyz_m.x(), 3) << " | " << Fixed(e.rms_xyz_m.y(), 3) << " | "
      << Fixed(e.rms_xyz_m.z(), 3) << " | " << Fixed(e.ate_m.rmse, 3) << " | "
      << (e.sim3_scale ? Fixed(*e.sim3_scale, 4) : std::string("-")) << " | " << Fixed(e.rotation_deg.rmse, 2) << " | "
      << Fixed(t.at("per_image").at("median_ms").get<double>(), 3) << " | "
      << Fixed(t.at("per_image").at("p99_ms").get<double>(), 3) << " | "
      << Fixed(t.at("realtime_factor").get<double>(), 0) << " | " << Fixed(100 * e.coverage, 1) << " % |\n";
  }
  return s.str();
}

}  // namespace vif
