#include "vif/calib/drag_calibration.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "vif/core/error.h"
#include "vif/core/so3.h"
#include "vif/io/json.h"
#include "vif/sim/simulator.h"

namespace vif::calib {
namespace {

constexpr double kNsToS = 1e-9;
/// A longer pause between IMU samples, or between the ground-truth states bracketing a
/// sample, ends a contiguous stretch (s).
constexpr double kMaxImuGapS = 0.1;
constexpr double kMaxGroundTruthGapS = 0.25;

/// One IMU sample with its ground truth: raw and low-passed specific force and velocity in I.
struct Sample {
  Eigen::Vector3d a_raw, v_raw, a, v;
};

/// Zero-phase low-pass: a first-order filter with time constant `tau` (s) run forward,
/// then backward, over `x` sampled at `t` (s); each pass starts at its first value.
void ForwardBackwardLowPass(const std::vector<double>& t, double tau, std::vector<Eigen::Vector3d>* x) {
  auto& v = *x;
  for (size_t k = 1; k < v.size(); ++k) {
    const double dt = t[k] - t[k - 1];
    v[k] = v[k - 1] + dt / (tau + dt) * (v[k] - v[k - 1]);
  }
  for (size_t k = v.size() - 1; k-- > 0;) {
    const double dt = t[k + 1] - t[k];
    v[k] = v[k + 1] + dt / (tau + dt) * (v[k] - v[k + 1]);
  }
}

/// R_B_I with thrust axis `z` (in I) and heading from `q_ref` (see the header).
Eigen::Matrix3d RotationFromThrustAxis(const Eigen::Vector3d& z_in, const Eigen::Quaterniond& q_ref) {
  const Eigen::Vector3d z = z_in.normalized();
  const Eigen::Matrix3d R_ref = q_ref.normalized().toRotationMatrix();
  const Eigen::Vector3d x_ref = R_ref.row(0).transpose();
  const Eigen::Vector3d y_ref = R_ref.row(1).transpose();
  Eigen::Vector3d x, y;
  if (std::abs(x_ref.dot(z)) < std::cos(25.0 * M_PI / 180.0)) {
    x = (x_ref - x_ref.dot(z) * z).normalized();
    y = z.cross(x);
  } else {
    y = (y_ref - y_ref.dot(z) * z).normalized();
    x = y.cross(z);
  }
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

/// Low-passed residuals r_i = S R (a_i + k1 v_i) - b, stacked [x0, y0, x1, y1, ...].
Eigen::VectorXd Residuals(const std::vector<Sample>& s, const Eigen::Matrix3d& R, double k1, const Eigen::Vector2d& b) {
  Eigen::VectorXd r(2 * s.size());
  for (size_t i = 0; i < s.size(); ++i) r.segment<2>(2 * i) = (R * (s[i].a + k1 * s[i].v)).head<2>() - b;
  return r;
}

/// Linear least squares of (k1, b) at a fixed R; returns [k1, bx, by] and the normal matrix.
Eigen::Vector3d SolveLinear(const std::vector<Sample>& s, const Eigen::Matrix3d& R, Eigen::Matrix3d* normal) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (const auto& x : s) {
    const Eigen::Vector2d a = (R * x.a).head<2>();
    const Eigen::Vector2d v = (R * x.v).head<2>();
    // a = -k1 v + b: rows [-v_j, e_j^T].
    for (int j = 0; j < 2; ++j) {
      const Eigen::Vector3d row(-v[j], j == 0 ? 1.0 : 0.0, j == 1 ? 1.0 : 0.0);
      H += row * row.transpose();
      g += row * a[j];
    }
  }
  if (normal) *normal = H;
  return H.ldlt().solve(g);
}

double StdDev(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double ss = 0;
  for (double x : v) ss += (x - m) * (x - m);
  return std::sqrt(ss / static_cast<double>(v.size() - 1));
}

std::string Fixed(double x, int digits) {
  std::ostringstream s;
  s.precision(digits);
  s << std::fixed << x;
  return s.str();
}

json::Value Array(const Eigen::VectorXd& v) {
  json::Value a = json::Value::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

}  // namespace

DragFit FitDrag(const FlightLog& log, const DragFitOptions& options) {
  if (!(options.lowpass_cutoff_hz > 0) || !std::isfinite(options.lowpass_cutoff_hz))
    throw InputError("DragFitOptions: lowpass_cutoff_hz must be positive");
  if (!(options.edge_time_constants >= 0)) throw InputError("DragFitOptions: edge_time_constants must be >= 0");
  if (options.max_iterations < 1) throw InputError("DragFitOptions: max_iterations must be >= 1");
  const std::string source = log.root.string();
  if (log.ground_truth.size() < 2)
    throw InputError(source, 0,
                     "no ground truth with velocity (mav0/state_groundtruth_estimate0/data.csv): "
                     "the drag fit needs the true velocity");
  if (log.imu.empty()) throw InputError(source, 0, "no IMU samples (mav0/imu0/data.csv)");

  const int64_t t0 = log.imu.front().t_ns;
  const auto in_window = [&](int64_t t) {
    const double s = (t - t0) * kNsToS;
    return (!options.t_start_s || s >= *options.t_start_s) && (!options.t_end_s || s <= *options.t_end_s);
  };

  // Contiguous stretches of IMU samples inside the ground truth.
  std::vector<std::vector<size_t>> stretches(1);
  size_t gt_index = 0;
  const auto& gt = log.ground_truth;
  for (size_t i = 0; i < log.imu.size(); ++i) {
    const int64_t t = log.imu[i].t_ns;
    while (gt_index + 1 < gt.size() && gt[gt_index + 1].t_ns < t) ++gt_index;
    const bool inside = t >= gt.front().t_ns && t <= gt.back().t_ns && in_window(t);
    const bool bracket_ok = inside && gt_index + 1 < gt.size() &&
                            (gt[gt_index + 1].t_ns - gt[gt_index].t_ns) * kNsToS <= kMaxGroundTruthGapS;
    const bool imu_ok =
        !stretches.back().empty() && (t - log.imu[stretches.back().back()].t_ns) * kNsToS <= kMaxImuGapS;
    if (!bracket_ok) {
      if (!stretches.back().empty()) stretches.emplace_back();
      continue;
    }
    if (!stretches.back().empty() && !imu_ok) stretches.emplace_back();
    stretches.back().push_back(i);
  }

  const double tau = 1.0 / (2.0 * M_PI * options.lowpass_cutoff_hz);
  const double edge_s = options.edge_time_constants * tau;
  std::vector<Sample> samples;
  for (const auto& idx : stretches) {
    if (idx.size() < 3) continue;
    std::vector<double> t(idx.size());
    std::vector<Eigen::Vector3d> a(idx.size()), v(idx.size());
    for (size_t k = 0; k < idx.size(); ++k) {
      const ImuSample& s = log.imu[idx[k]];
      const auto g = sim::InterpolateGroundTruth(gt, s.t_ns);
      t[k] = (s.t_ns - t0) * kNsToS;
      a[k] = s.a_I;
      v[k] = g->q_W_I.conjugate() * g->v_W;
    }
    const std::vector<Eigen::Vector3d> a_raw = a, v_raw = v;
    ForwardBackwardLowPass(t, tau, &a);
    ForwardBackwardLowPass(t, tau, &v);
    for (size_t k = 0; k < idx.size(); ++k) {
      if (t[k] - t.front() < edge_s || t.back() - t[k] < edge_s) continue;
      samples.push_back({a_raw[k], v_raw[k], a[k], v[k]});
    }
  }
  if (samples.size() < 100) {
    std::ostringstream why;
    why << "only " << samples.size() << " IMU samples overlap the ground truth (after dropping " << Fixed(edge_s, 2)
        << " s at each end of every stretch); the drag fit needs at least 100";
    throw InputError(source, 0, why.str());
  }

  // 1. Initial thrust axis: the mean low-passed specific force.
  Eigen::Vector3d mean_a = Eigen::Vector3d::Zero();
  for (const auto& s : samples) mean_a += s.a;
  mean_a /= static_cast<double>(samples.size());
  if (mean_a.norm() < 1.0)
    throw InputError(source, 0,
                     "the mean specific force is " + Fixed(mean_a.norm(), 3) +
                         " m/s² (expected about g): the accelerometer data cannot be from a hovering vehicle");
  Eigen::Matrix3d R = RotationFromThrustAxis(mean_a, options.q_B_I_reference);

  // Observability: k1 needs horizontal body speed.
  double max_speed = 0;
  for (const auto& s : samples) max_speed = std::max(max_speed, (R * s.v).head<2>().norm());
  if (max_speed < 0.05)
    throw InputError(source, 0,
                     "the horizontal body speed never exceeds " + Fixed(max_speed, 3) +
                         " m/s in the samples used: k1 is not observable; use a log with horizontal motion");

  Eigen::Matrix3d normal;
  Eigen::Vector3d lin = SolveLinear(samples, R, &normal);
  double k1 = lin[0];
  Eigen::Vector2d b = lin.tail<2>();

  // 2. Levenberg-Marquardt-damped Gauss-Newton over (φx, φy, k1, bx, by).
  double cost = Residuals(samples, R, k1, b).squaredNorm();
  double lambda = 1e-6;
  int iterations = 0;
  for (; iterations < options.max_iterations; ++iterations) {
    Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    for (const auto& s : samples) {
      const Eigen::Vector3d f = R * (s.a + k1 * s.v);
      const Eigen::Vector3d Rv = R * s.v;
      Eigen::Matrix<double, 2, 5> J;
      J.leftCols<2>() = (-Hat<double>(f)).topLeftCorner<2, 2>();
      J.col(2) = Rv.head<2>();
      J.rightCols<2>() = -Eigen::Matrix2d::Identity();
      const Eigen::Vector2d r = f.head<2>() - b;
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    bool accepted = false;
    Eigen::Matrix<double, 5, 1> step = Eigen::Matrix<double, 5, 1>::Zero();
    for (int attempt = 0; attempt < 20 && !accepted; ++attempt) {
      Eigen::Matrix<double, 5, 5> A = H;
      A.diagonal() += lambda * H.diagonal();
      step = -A.ldlt().solve(g);
      const Eigen::Matrix3d R_try = ExpMat<double>(Eigen::Vector3d(step[0], step[1], 0.0)) * R;
      const double k1_try = k1 + step[2];
      const Eigen::Vector2d b_try = b + step.tail<2>();
      const double cost_try = Residuals(samples, R_try, k1_try, b_try).squaredNorm();
      if (cost_try <= cost) {
        R = R_try;
        k1 = k1_try;
        b = b_try;
        cost = cost_try;
        lambda = std::max(1e-9, lambda / 10);
        accepted = true;
      } else {
        lambda *= 10;
      }
    }
    if (!accepted || step.norm() < 1e-10) {
      ++iterations;
      break;
    }
  }

  // 3. Heading about the fitted thrust axis from the reference, then (k1, b) again there.
  R = RotationFromThrustAxis(R.row(2).transpose(), options.q_B_I_reference);
  lin = SolveLinear(samples, R, &normal);
  k1 = lin[0];
  b = lin.tail<2>();

  DragFit fit;
  fit.k1 = k1;
  fit.bias_xy = b;
  fit.thrust_axis_imu = R.row(2).transpose();
  fit.q_B_I = Eigen::Quaterniond(R).normalized();
  fit.samples = samples.size();
  fit.iterations = iterations;
  fit.cutoff_hz = options.lowpass_cutoff_hz;

  const Eigen::VectorXd r = Residuals(samples, R, k1, b);
  std::vector<double> res[2], raw[2];
  Eigen::Vector2d mean_axis = Eigen::Vector2d::Zero();
  for (const auto& s : samples) mean_axis += (R * s.a).head<2>();
  mean_axis /= static_cast<double>(samples.size());
  Eigen::Vector2d ss_tot = Eigen::Vector2d::Zero(), ss_res = Eigen::Vector2d::Zero();
  fit.max_speed_xy_m_s = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector2d a = (R * samples[i].a).head<2>();
    ss_tot += (a - mean_axis).cwiseAbs2();
    ss_res += r.segment<2>(2 * i).cwiseAbs2();
    const Eigen::Vector2d r_raw = (R * (samples[i].a_raw + k1 * samples[i].v_raw)).head<2>() - b;
    for (int j = 0; j < 2; ++j) {
      res[j].push_back(r[2 * i + j]);
      raw[j].push_back(r_raw[j]);
    }
    fit.max_speed_xy_m_s = std::max(fit.max_speed_xy_m_s, (R * samples[i].v).head<2>().norm());
  }
  for (int j = 0; j < 2; ++j) {
    fit.r2_xy[j] = ss_tot[j] > 0 ? 1.0 - ss_res[j] / ss_tot[j] : 0.0;
    fit.residual_std_xy[j] = StdDev(raw[j]);
    fit.lowpass_residual_std_xy[j] = StdDev(res[j]);
  }
  const double dof = static_cast<double>(2 * samples.size()) - 5.0;
  const double sigma2 = (ss_res[0] + ss_res[1]) / dof;
  fit.k1_std = std::sqrt(sigma2 * normal.inverse()(0, 0));
  return fit;
}

json::Value ToJson(const DragFit& fit) {
  json::Value j = json::Value::object();
  j["k1"] = fit.k1;
  j["bias_xy"] = Array(fit.bias_xy);
  j["r2_xy"] = Array(fit.r2_xy);
  j["residual_std_xy"] = Array(fit.residual_std_xy);
  j["thrust_axis_imu"] = Array(fit.thrust_axis_imu);
  j["samples"] = static_cast<int64_t>(fit.samples);
  j["k1_std"] = fit.k1_std;
  j["lowpass_residual_std_xy"] = Array(fit.lowpass_residual_std_xy);
  Eigen::Vector3d angles;
  for (int k = 0; k < 3; ++k) angles[k] = std::acos(std::clamp(fit.thrust_axis_imu[k], -1.0, 1.0)) * 180.0 / M_PI;
  j["thrust_axis_angle_to_imu_xyz_deg"] = Array(angles);
  const Eigen::Matrix3d R = fit.q_B_I.toRotationMatrix();
  json::Value rows = json::Value::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rows.push_back(R(r, c));
  j["R_B_I"] = rows;
  j["max_speed_xy_m_s"] = fit.max_speed_xy_m_s;
  j["cutoff_hz"] = fit.cutoff_hz;
  j["iterations"] = static_cast<int64_t>(fit.iterations);
  return j;
}

Config ApplyDragFit(const Config& base, const DragFit& fit) {
  Config c = base;
  const Eigen::Matrix3d R_old = base.imu.q_B_I.normalized().toRotationMatrix();
  const Eigen::Matrix3d R_new = fit.q_B_I.normalized().toRotationMatrix();
  const Eigen::Matrix3d R_new_old = R_new * R_old.transpose();
  c.imu.q_B_I = fit.q_B_I.normalized();
  c.camera.q_B_C = Eigen::Quaterniond(R_new_old * base.camera.q_B_C.normalized().toRotationMatrix()).normalized();
  c.camera.p_B_C = R_new_old * base.camera.p_B_C;
  c.model.k1 = fit.k1;
  c.model.accel_xy_sigma = std::sqrt(0.5 * fit.residual_std_xy.squaredNorm());
  return c;
}

}  // namespace vif::calib
