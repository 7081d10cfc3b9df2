#include "vif/eval/evaluate.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

#include "vif/core/error.h"
#include "vif/core/so3.h"
#include "vif/io/csv.h"
#include "vif/io/json.h"

namespace vif::eval {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

/// Rotation angle of q in degrees, in [0, 180].
double AngleDeg(const Eigen::Quaterniond& q) { return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())) * kRadToDeg; }

void CheckOptions(const EvaluationOptions& o, const Trajectory& est) {
  std::set<std::string> keys;
  for (double d : o.rpe_lengths_m) {
    if (!(d > 0) || !std::isfinite(d))
      throw InputError("RPE lengths must be positive and finite, got " + io::FormatDouble(d));
    if (!keys.insert(RpeLengthKey(d)).second) throw InputError("RPE length " + RpeLengthKey(d) + " is given twice");
  }
  if (!(o.coverage_max_gap_s > 0)) throw InputError("coverage_max_gap_s must be positive");
  if (!est.covariances.empty() && est.covariances.size() != est.poses.size())
    throw InputError("estimate has " + std::to_string(est.covariances.size()) + " covariances for " +
                     std::to_string(est.poses.size()) + " poses");
}

std::string Span(const Trajectory& t) {
  std::ostringstream os;
  os.precision(17);
  os << "[" << t.poses.front().t_s << ", " << t.poses.back().t_s << "] s";
  return os.str();
}

/// Sorted, disjoint time intervals [a, b] between consecutive stamps at most
/// `max_gap_s` apart (touching intervals merged).
std::vector<std::pair<double, double>> CoveredIntervals(const std::vector<double>& sorted_t, double max_gap_s) {
  std::vector<std::pair<double, double>> out;
  for (size_t k = 0; k + 1 < sorted_t.size(); ++k) {
    if (sorted_t[k + 1] - sorted_t[k] > max_gap_s) continue;
    if (!out.empty() && out.back().second >= sorted_t[k]) {
      out.back().second = sorted_t[k + 1];
    } else {
      out.emplace_back(sorted_t[k], sorted_t[k + 1]);
    }
  }
  return out;
}

double Coverage(const Trajectory& gt, const Trajectory& est, const std::vector<PosePair>& pairs, double max_gap_s) {
  std::vector<double> t_gt;
  t_gt.reserve(gt.poses.size());
  for (const auto& p : gt.poses) t_gt.push_back(p.t_s);
  std::vector<double> t_est;
  t_est.reserve(pairs.size());
  for (const auto& pr : pairs) t_est.push_back(est.poses[pr.est].t_s);
  std::sort(t_est.begin(), t_est.end());
  t_est.erase(std::unique(t_est.begin(), t_est.end()), t_est.end());
  const auto g = CoveredIntervals(t_gt, max_gap_s);
  const auto e = CoveredIntervals(t_est, max_gap_s);
  double observed = 0;
  for (const auto& iv : g) observed += iv.second - iv.first;
  if (!(observed > 0)) return pairs.empty() ? 0.0 : 1.0;
  double covered = 0;
  size_t i = 0, j = 0;
  while (i < g.size() && j < e.size()) {
    covered += std::max(0.0, std::min(g[i].second, e[j].second) - std::max(g[i].first, e[j].first));
    if (g[i].second < e[j].second) {
      ++i;
    } else {
      ++j;
    }
  }
  return std::clamp(covered / observed, 0.0, 1.0);
}

RpeStats ComputeRpe(const std::vector<TrajectoryPose>& G, const std::vector<TrajectoryPose>& E,
                    const std::vector<double>& travelled, double length_m) {
  std::vector<double> trans, rot;
  const size_t n = G.size();
  for (size_t i = 0; i + 1 < n; ++i) {
    const auto first = travelled.begin() + static_cast<std::ptrdiff_t>(i + 1);
    const auto it = std::partition_point(first, travelled.end(), [&](double d) { return d - travelled[i] < length_m; });
    if (it == travelled.end()) break;  // later starts have even less path left
    const size_t j = static_cast<size_t>(it - travelled.begin());
    const Eigen::Quaterniond dq_G = G[i].q.conjugate() * G[j].q;
    const Eigen::Vector3d dp_G = G[i].q.conjugate() * (G[j].p - G[i].p);
    const Eigen::Quaterniond dq_E = E[i].q.conjugate() * E[j].q;
    const Eigen::Vector3d dp_E = E[i].q.conjugate() * (E[j].p - E[i].p);
    trans.push_back((dq_G.conjugate() * (dp_E - dp_G)).norm());
    rot.push_back(AngleDeg(dq_G.conjugate() * dq_E));
  }
  RpeStats r;
  r.length_m = length_m;
  r.translation_m = ComputeErrorStats(trans);
  r.rotation_deg = ComputeErrorStats(rot);
  return r;
}

NeesStats ComputeNees(const std::vector<TrajectoryPose>& G, const std::vector<TrajectoryPose>& E, const Trajectory& est,
                      const std::vector<PosePair>& pairs, const Similarity3& T) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  Mat6 J = Mat6::Identity();
  J.topLeftCorner<3, 3>() = T.scale * T.R_G_E;
  NeesStats s;
  double sum_pose = 0, sum_pos = 0, sum_rot = 0;
  for (size_t k = 0; k < pairs.size(); ++k) {
    const Mat6 P = J * est.covariances[pairs[k].est] * J.transpose();
    Vec6 delta;
    delta.head<3>() = G[k].p - E[k].p;
    delta.tail<3>() = LogQuat<double>(E[k].q.conjugate() * G[k].q);
    const Eigen::LLT<Mat6> llt(P);
    const Eigen::LLT<Eigen::Matrix3d> llt_p(P.topLeftCorner<3, 3>());
    const Eigen::LLT<Eigen::Matrix3d> llt_r(P.bottomRightCorner<3, 3>());
    if (!P.allFinite() || llt.info() != Eigen::Success || llt_p.info() != Eigen::Success ||
        llt_r.info() != Eigen::Success) {
      ++s.skipped;
      continue;
    }
    sum_pose += delta.dot(llt.solve(delta));
    sum_pos += delta.head<3>().dot(llt_p.solve(Eigen::Vector3d(delta.head<3>())));
    sum_rot += delta.tail<3>().dot(llt_r.solve(Eigen::Vector3d(delta.tail<3>())));
    ++s.count;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double n = static_cast<double>(s.count);
  s.pose_mean = s.count ? sum_pose / n : nan;
  s.position_mean = s.count ? sum_pos / n : nan;
  s.rotation_mean = s.count ? sum_rot / n : nan;
  return s;
}

json::Value StatsJson(const ErrorStats& s) {
  json::Value o = json::Value::object();
  o["rmse"] = json::Number(s.rmse);
  o["mean"] = json::Number(s.mean);
  o["median"] = json::Number(s.median);
  o["max"] = json::Number(s.max);
  o["min"] = json::Number(s.min);
  o["std"] = json::Number(s.std);
  o["count"] = s.count;
  return o;
}

json::Value VectorJson(const Eigen::Vector3d& v) {
  json::Value a = json::Value::array();
  for (int k = 0; k < 3; ++k) a.push_back(json::Number(v[k]));
  return a;
}

/// Throws when a position is so large that squared errors overflow: the metrics would be
/// inf or NaN. Names the first such pose (1-based) and its stamp.
void CheckEvaluable(const Trajectory& t, const std::string& name) {
  for (size_t k = 0; k < t.poses.size(); ++k) {
    // Squares of sums of positions must stay finite, with room for thousands of terms.
    if (std::isfinite(1e6 * t.poses[k].p.squaredNorm())) continue;
    std::ostringstream os;
    os << "pose " << k + 1 << " (t = " << t.poses[k].t_s << " s) has position (" << t.poses[k].p.transpose()
       << ") m, too large to evaluate";
    throw InputError(name, 0, os.str());
  }
}

}  // namespace

std::string RpeLengthKey(double length_m) {
  if (!std::isfinite(length_m)) return io::FormatDouble(length_m);
  char buf[400];
  const auto res = std::to_chars(buf, buf + sizeof(buf), length_m, std::chars_format::fixed);
  return std::string(buf, res.ptr);
}

EvaluationResult Evaluate(const Trajectory& gt, const Trajectory& est, const EvaluationOptions& options) {
  CheckOptions(options, est);
  if (gt.poses.empty()) throw InputError(options.gt_name, 0, "ground truth has no poses");
  if (est.poses.empty()) throw InputError(options.est_name, 0, "estimate has no poses");

  EvaluationResult r;
  r.gt_poses = gt.poses.size();
  r.est_poses = est.poses.size();
  r.association = options.association;
  r.alignment = options.alignment;
  r.pair_indices = Associate(gt, est, options.association);
  r.pairs = r.pair_indices.size();
  if (r.pairs == 0) {
    std::ostringstream os;
    os << "no estimate pose is within " << options.association.max_dt_s << " s of a pose of " << options.gt_name
       << " (estimate spans " << Span(est) << ", ground truth spans " << Span(gt)
       << "); are both in the same time base?";
    throw InputError(options.est_name, 0, os.str());
  }
  const size_t needed = MinimumPoints(options.alignment);
  if (r.pairs < needed)
    throw InputError(options.est_name, 0,
                     "only " + std::to_string(r.pairs) + " pose(s) associated with " + options.gt_name + "; " +
                         ToString(options.alignment) + " alignment needs at least " + std::to_string(needed));

  const size_t n = r.pairs;
  Eigen::Matrix3Xd p_E(3, n), p_G(3, n);
  for (size_t k = 0; k < n; ++k) {
    p_E.col(static_cast<Eigen::Index>(k)) = est.poses[r.pair_indices[k].est].p;
    p_G.col(static_cast<Eigen::Index>(k)) = gt.poses[r.pair_indices[k].gt].p;
  }
  CheckEvaluable(est, options.est_name);
  CheckEvaluable(gt, options.gt_name);
  try {
    r.transform = Align(p_E, p_G, options.alignment);
  } catch (const InputError& e) {
    throw InputError(options.est_name, 0, e.what());
  }
  r.scale = r.transform.scale;
  if (n >= MinimumPoints(AlignmentMode::kSim3)) {
    try {
      r.sim3_scale = options.alignment == AlignmentMode::kSim3 ? r.scale : AlignUmeyama(p_E, p_G, true).scale;
    } catch (const InputError&) {
      // Too little spread to fix a scale: sim3_scale stays unset.
    }
  }

  std::vector<TrajectoryPose> G(n), E(n);
  std::vector<double> rot_deg(n);
  r.ate_errors_m.resize(n);
  Eigen::Vector3d sq_xyz = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < n; ++k) {
    G[k] = gt.poses[r.pair_indices[k].gt];
    E[k] = r.transform.Apply(est.poses[r.pair_indices[k].est]);
    const Eigen::Vector3d d = E[k].p - G[k].p;
    r.ate_errors_m[k] = d.norm();
    sq_xyz += d.cwiseAbs2();
    rot_deg[k] = AngleDeg(G[k].q.conjugate() * E[k].q);
  }
  r.ate_m = ComputeErrorStats(r.ate_errors_m);
  r.rms_xyz_m = (sq_xyz / static_cast<double>(n)).cwiseSqrt();
  r.rotation_deg = ComputeErrorStats(rot_deg);
  r.coverage = Coverage(gt, est, r.pair_indices, options.coverage_max_gap_s);

  std::vector<double> travelled(n, 0.0);
  for (size_t k = 1; k < n; ++k) travelled[k] = travelled[k - 1] + (G[k].p - G[k - 1].p).norm();
  for (double length : options.rpe_lengths_m) r.rpe.push_back(ComputeRpe(G, E, travelled, length));

  if (!est.covariances.empty()) r.nees = ComputeNees(G, E, est, r.pair_indices, r.transform);
  return r;
}

json::Value ToJson(const EvaluationResult& r) {
  json::Value o = json::Value::object();
  o["pairs"] = r.pairs;
  o["coverage"] = json::Number(r.coverage);
  o["ate_rmse_m"] = json::Number(r.ate_m.rmse);
  o["ate_mean_m"] = json::Number(r.ate_m.mean);
  o["ate_median_m"] = json::Number(r.ate_m.median);
  o["ate_max_m"] = json::Number(r.ate_m.max);
  o["rms_xyz_m"] = VectorJson(r.rms_xyz_m);
  o["rot_rmse_deg"] = json::Number(r.rotation_deg.rmse);
  o["scale"] = json::Number(r.scale);
  o["sim3_scale"] = r.sim3_scale ? json::Number(*r.sim3_scale) : json::Value();
  json::Value rpe = json::Value::object();
  for (const RpeStats& s : r.rpe) {
    json::Value e = StatsJson(s.translation_m);
    e["rot_rmse_deg"] = json::Number(s.rotation_deg.rmse);
    e["rot_mean_deg"] = json::Number(s.rotation_deg.mean);
    rpe[RpeLengthKey(s.length_m)] = std::move(e);
  }
  o["rpe"] = std::move(rpe);
  o["ate_min_m"] = json::Number(r.ate_m.min);
  o["ate_std_m"] = json::Number(r.ate_m.std);
  o["ate_sse_m2"] = json::Number(r.ate_m.sse);
  o["rot_mean_deg"] = json::Number(r.rotation_deg.mean);
  o["rot_max_deg"] = json::Number(r.rotation_deg.max);
  if (r.nees) {
    json::Value ne = json::Value::object();
    ne["count"] = r.nees->count;
    ne["skipped"] = r.nees->skipped;
    ne["pose_mean"] = json::Number(r.nees->pose_mean);
    ne["position_mean"] = json::Number(r.nees->position_mean);
    ne["rotation_mean"] = json::Number(r.nees->rotation_mean);
    o["nees"] = std::move(ne);
  } else {
    o["nees"] = json::Value();
  }
  o["alignment"] = ToString(r.alignment);
  o["association"] = ToString(r.association.method);
  o["max_dt_s"] = json::Number(r.association.max_dt_s);
  o["gt_poses"] = r.gt_poses;
  o["est_poses"] = r.est_poses;
  json::Value tf = json::Value::object();
  tf["scale"] = json::Number(r.transform.scale);
  json::Value R = json::Value::array();
  for (int i = 0; i < 3; ++i) R.push_back(VectorJson(r.transform.R_G_E.row(i).transpose()));
  tf["R_G_E"] = std::move(R);
  tf["t_G_E"] = VectorJson(r.transform.t_G_E);
  o["transform"] = std::move(tf);
  return o;
}

}  // namespace vif::eval
