#include "vif/core/config.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "vif/io/csv.h"
#include "vif/io/euroc.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

/// Tolerances on given rotations: max |R^T R - I| entry, |det R - 1|, | |q| - 1 |.
constexpr double kRotationTolerance = 1e-6;
constexpr double kQuaternionNormTolerance = 1e-6;

/// Upper bounds of plausible values: noise densities and standard deviations (SI units
/// per key), rates (Hz), the drag coefficient (1/s), |g| (m/s²), focal lengths (px),
/// image sides (px), distances (m) and the simulated flight's length (s).
constexpr double kMaxNoise = 1e3;
constexpr double kMaxRateHz = 1e5;
constexpr double kMaxDrag = 100.0;
constexpr double kMaxGravity = 100.0;
constexpr double kMaxFocalPx = 1e6;
constexpr int kMaxImageSidePx = 100000;
constexpr double kMaxDistanceM = 1e6;
constexpr double kMaxAngleDeg = 180.0;
constexpr double kMaxSimDurationS = 7200.0;
/// A bridged gap may take at most this many nominal IMU periods.
constexpr double kMaxBridgedSteps = 1e7;

/// Normalises q unless it is already unit to within rounding, so that a written
/// and re-read quaternion keeps every bit.
Eigen::Quaterniond Normalised(const Eigen::Quaterniond& q) {
  if (std::abs(q.squaredNorm() - 1.0) <= 8 * std::numeric_limits<double>::epsilon()) return q;
  return q.normalized();
}

int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

/// Walks the YAML tree, fills a Config and collects every problem it meets.
class Reader {
 public:
  Reader(std::string file, fs::path base_dir, std::optional<fs::path> log_dir)
      : file_(std::move(file)), base_dir_(std::move(base_dir)), log_dir_(std::move(log_dir)) {}

  std::vector<ConfigIssue>& issues() { return issues_; }
  const std::map<std::string, int>& lines() const { return lines_; }

  void Issue(const std::string& key, int line, const std::string& why) {
    issues_.push_back({file_, key, line > 0 ? why + " (line " + std::to_string(line) + ")" : why});
  }

  /// Checks that `node` is a map whose keys are all in `allowed` and unique.
  /// Returns false (after reporting) when it is present but not a map.
  bool Map(const YAML::Node& node, const std::string& path, const std::vector<std::string>& allowed) {
    if (!node.IsDefined() || node.IsNull()) return false;
    if (!node.IsMap()) {
      Issue(path.empty() ? "<top level>" : path, LineOf(node), "expected a map");
      return false;
    }
    std::map<std::string, int> seen;
    for (const auto& kv : node) {
      const int line = LineOf(kv.first);
      if (!kv.first.IsScalar()) {
        Issue(path.empty() ? "<top level>" : path, line, "keys must be plain names");
        continue;
      }
      const std::string key = kv.first.Scalar();
      const std::string full = path.empty() ? key : path + "." + key;
      if (seen.count(key)) {
        Issue(full, line, "duplicate key (first given on line " + std::to_string(seen[key]) + ")");
      }
      seen[key] = line;
      bool known = false;
      for (const auto& a : allowed) known = known || a == key;
      if (!known) Issue(full, line, "unknown key (valid here: " + Join(allowed) + ")");
    }
    return true;
  }

  /// The value node of `key` in `map`, or an undefined node; records its line.
  YAML::Node Value(const YAML::Node& map, const std::string& path, const std::string& key) {
    if (!map.IsDefined() || !map.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node n = map[key];
    if (n.IsDefined()) lines_[Full(path, key)] = LineOf(n);
    return n;
  }

  std::optional<double> ScalarNumber(const YAML::Node& n, const std::string& full) {
    if (n.IsNull()) {
      Issue(full, LineOf(n), "missing value, expected a number");
      return std::nullopt;
    }
    if (!n.IsScalar()) {
      Issue(full, LineOf(n), "expected a number, got a " + std::string(n.IsMap() ? "map" : "list"));
      return std::nullopt;
    }
    const auto x = io::ParseDouble(n.Scalar());
    if (!x) {
      Issue(full, LineOf(n), "expected a number, got " + io::QuoteExcerpt(n.Scalar()));
      return std::nullopt;
    }
    if (!std::isfinite(*x)) {
      Issue(full, LineOf(n), "not a finite number: '" + n.Scalar() + "'");
      return std::nullopt;
    }
    return x;
  }

  void Double(const YAML::Node& map, const std::string& path, const std::string& key, double* out) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return;
    if (const auto x = ScalarNumber(n, Full(path, key))) *out = *x;
  }

  std::optional<int64_t> Integer(const YAML::Node& map, const std::string& path, const std::string& key) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return std::nullopt;
    const std::string full = Full(path, key);
    if (!n.IsScalar()) {
      Issue(full, LineOf(n), n.IsNull() ? "missing value, expected an integer" : "expected an integer");
      return std::nullopt;
    }
    const auto x = io::ParseInt64(n.Scalar());
    if (!x) Issue(full, LineOf(n), "expected an integer, got '" + n.Scalar() + "'");
    return x;
  }

  void Int(const YAML::Node& map, const std::string& path, const std::string& key, int* out) {
    if (const auto x = Integer(map, path, key)) {
      if (*x < std::numeric_limits<int>::min() || *x > std::numeric_limits<int>::max()) {
        Issue(Full(path, key), lines_[Full(path, key)], "integer out of range");
      } else {
        *out = static_cast<int>(*x);
      }
    }
  }

  void Uint64(const YAML::Node& map, const std::string& path, const std::string& key, uint64_t* out) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return;
    const std::string full = Full(path, key);
    const std::string s = n.IsScalar() ? std::string(io::Trim(n.Scalar())) : std::string();
    uint64_t x = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
      Issue(full, LineOf(n), "expected a non-negative integer, got '" + s + "'");
      return;
    }
    *out = x;
  }

  void Bool(const YAML::Node& map, const std::string& path, const std::string& key, bool* out) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return;
    const std::string s = n.IsScalar() ? n.Scalar() : std::string();
    if (s == "true" || s == "True" || s == "TRUE") {
      *out = true;
    } else if (s == "false" || s == "False" || s == "FALSE") {
      *out = false;
    } else {
      Issue(Full(path, key), LineOf(n), "expected true or false, got '" + s + "'");
    }
  }

  void String(const YAML::Node& map, const std::string& path, const std::string& key, std::string* out) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return;
    if (!n.IsScalar()) {
      Issue(Full(path, key), LineOf(n), "expected a string");
      return;
    }
    *out = n.Scalar();
  }

  /// A path value: `$LOG` expands to the log folder (made absolute against the working
  /// directory); other relative paths are relative to the config file's folder.
  std::optional<fs::path> Path(const YAML::Node& map, const std::string& path, const std::string& key) {
    std::string s;
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return std::nullopt;
    String(map, path, key, &s);
    if (s.empty()) {
      Issue(Full(path, key), LineOf(n), "empty path");
      return std::nullopt;
    }
    for (const std::string token : {"${LOG}", "$LOG"}) {
      for (size_t pos = s.find(token); pos != std::string::npos; pos = s.find(token)) {
        if (!log_dir_) {
          Issue(Full(path, key), LineOf(n),
                "'" + s + "' uses $LOG but no log folder was given to the config loader");
          return std::nullopt;
        }
        // A relative log folder is relative to the working directory, as given on the
        // command line, not to the config file's folder.
        s.replace(pos, token.size(), fs::absolute(*log_dir_).lexically_normal().string());
      }
    }
    fs::path p(s);
    if (p.is_relative()) p = fs::absolute(base_dir_ / p);
    return p.lexically_normal();
  }

  /// Fixed-size list of numbers (a flat list; for 9 numbers also a 3x3 nested list).
  std::optional<std::vector<double>> Numbers(const YAML::Node& n, const std::string& full, size_t count) {
    std::vector<const YAML::Node*> items;
    std::vector<YAML::Node> flat;
    if (n.IsSequence()) {
      const bool nested = count == 9 && n.size() == 3 && n[0].IsSequence();
      for (size_t i = 0; i < n.size(); ++i) {
        if (nested) {
          if (!n[i].IsSequence() || n[i].size() != 3) {
            flat.clear();
            break;
          }
          for (size_t j = 0; j < 3; ++j) flat.push_back(n[i][j]);
        } else {
          flat.push_back(n[i]);
        }
      }
    }
    if (!n.IsSequence() || flat.size() != count) {
      Issue(full, LineOf(n), "expected a list of " + std::to_string(count) + " numbers");
      return std::nullopt;
    }
    std::vector<double> out;
    for (const auto& item : flat) {
      const auto x = ScalarNumber(item, full);
      if (!x) return std::nullopt;
      out.push_back(*x);
    }
    return out;
  }

  void Vec3(const YAML::Node& map, const std::string& path, const std::string& key, Eigen::Vector3d* out) {
    const YAML::Node n = Value(map, path, key);
    if (!n.IsDefined()) return;
    if (const auto v = Numbers(n, Full(path, key), 3)) *out << (*v)[0], (*v)[1], (*v)[2];
  }

  /// A rotation given as `R_<frames>` (3x3 row-major) or `q_<frames>` (w, x, y, z).
  void Rotation(const YAML::Node& map, const std::string& path, const std::string& frames,
                Eigen::Quaterniond* out) {
    const std::string r_key = "R_" + frames, q_key = "q_" + frames;
    const YAML::Node r = Value(map, path, r_key), q = Value(map, path, q_key);
    if (r.IsDefined() && q.IsDefined()) {
      Issue(Full(path, q_key), LineOf(q), "give either " + r_key + " or " + q_key + ", not both");
      return;
    }
    if (r.IsDefined()) {
      const std::string full = Full(path, r_key);
      const auto v = Numbers(r, full, 9);
      if (!v) return;
      Eigen::Matrix3d R;
      for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = (*v)[i];
      const double err = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      const double det = R.determinant();
      if (err > kRotationTolerance || std::abs(det - 1.0) > kRotationTolerance) {
        Issue(full, LineOf(r),
              "not a rotation matrix (max |R^T R - I| = " + io::FormatDouble(err) +
                  ", det = " + io::FormatDouble(det) + "; tolerance " + io::FormatDouble(kRotationTolerance) + ")");
        return;
      }
      *out = Eigen::Quaterniond(R).normalized();
    } else if (q.IsDefined()) {
      const std::string full = Full(path, q_key);
      const auto v = Numbers(q, full, 4);
      if (!v) return;
      const Eigen::Quaterniond qq((*v)[0], (*v)[1], (*v)[2], (*v)[3]);
      if (std::abs(qq.norm() - 1.0) > kQuaternionNormTolerance) {
        Issue(full, LineOf(q), "not a unit quaternion (|q| = " + io::FormatDouble(qq.norm()) + ")");
        return;
      }
      *out = Normalised(qq);
    }
  }

  static std::string Full(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

 private:
  std::string file_;
  fs::path base_dir_;
  std::optional<fs::path> log_dir_;
  std::vector<ConfigIssue> issues_;
  std::map<std::string, int> lines_;
};

void ReadImu(Reader& r, const YAML::Node& root, ImuConfig* imu, Eigen::Isometry3d* T_Beuroc_I) {
  const YAML::Node m = r.Value(root, "", "imu");
  if (!r.Map(m, "imu",
             {"sensor_yaml", "rate_hz", "gyro_noise_density", "gyro_random_walk", "accel_noise_density",
              "accel_random_walk", "R_B_I", "q_B_I", "max_gap_s", "max_bridged_gap_s"})) {
    return;
  }
  if (const auto file = r.Path(m, "imu", "sensor_yaml")) {
    try {
      const ImuSensorInfo info = ReadImuSensorYaml(*file);
      imu->rate_hz = info.rate_hz;
      imu->gyro_noise_density = info.gyro_noise_density;
      imu->gyro_random_walk = info.gyro_random_walk;
      imu->accel_noise_density = info.accel_noise_density;
      imu->accel_random_walk = info.accel_random_walk;
      *T_Beuroc_I = info.T_B_S;
    } catch (const InputError& e) {
      r.Issue("imu.sensor_yaml", r.lines().at("imu.sensor_yaml"), e.what());
    }
  }
  r.Double(m, "imu", "rate_hz", &imu->rate_hz);
  r.Double(m, "imu", "gyro_noise_density", &imu->gyro_noise_density);
  r.Double(m, "imu", "gyro_random_walk", &imu->gyro_random_walk);
  r.Double(m, "imu", "accel_noise_density", &imu->accel_noise_density);
  r.Double(m, "imu", "accel_random_walk", &imu->accel_random_walk);
  r.Rotation(m, "imu", "B_I", &imu->q_B_I);
  r.Double(m, "imu", "max_gap_s", &imu->max_gap_s);
  r.Double(m, "imu", "max_bridged_gap_s", &imu->max_bridged_gap_s);
}

void ReadIntrinsics(Reader& r, const YAML::Node& camera, CameraIntrinsics* c) {
  const std::string path = "camera.intrinsics";
  const YAML::Node m = r.Value(camera, "camera", "intrinsics");
  if (!r.Map(m, path, {"width", "height", "fx", "fy", "cx", "cy", "distortion", "coefficients"})) return;
  r.Int(m, path, "width", &c->width);
  r.Int(m, path, "height", &c->height);
  r.Double(m, path, "fx", &c->fx);
  r.Double(m, path, "fy", &c->fy);
  r.Double(m, path, "cx", &c->cx);
  r.Double(m, path, "cy", &c->cy);
  std::string distortion;
  r.String(m, path, "distortion", &distortion);
  if (!distortion.empty()) {
    if (distortion == ToString(Distortion::kNone)) {
      c->distortion = Distortion::kNone;
    } else if (distortion == ToString(Distortion::kRadTan)) {
      c->distortion = Distortion::kRadTan;
    } else if (distortion == ToString(Distortion::kEquidistant)) {
      c->distortion = Distortion::kEquidistant;
    } else {
      r.Issue(path + ".distortion", r.lines().at(path + ".distortion"),
              "unknown distortion '" + distortion + "' (valid: none, radtan, equidistant)");
    }
  }
  const YAML::Node k = r.Value(m, path, "coefficients");
  if (k.IsDefined()) {
    if (const auto v = r.Numbers(k, path + ".coefficients", 4)) {
      for (int i = 0; i < 4; ++i) c->k[i] = (*v)[i];
    }
  }
}

void ReadCamera(Reader& r, const YAML::Node& root, const Eigen::Quaterniond& q_B_I,
                const Eigen::Isometry3d& T_Beuroc_I, CameraConfig* cam) {
  const YAML::Node m = r.Value(root, "", "camera");
  if (!r.Map(m, "camera", {"sensor_yaml", "intrinsics", "rate_hz", "R_B_C", "q_B_C", "p_B_C", "pixel_sigma"})) {
    return;
  }
  if (const auto file = r.Path(m, "camera", "sensor_yaml")) {
    try {
      const CameraSensorInfo info = ReadCameraSensorYaml(*file);
      cam->intrinsics = info.intrinsics;
      cam->rate_hz = info.rate_hz;
      // EuRoC's body is its IMU: T_I_C = T_Beuroc_I^-1 T_Beuroc_C; then into the thrust body B.
      const Eigen::Isometry3d T_I_C = T_Beuroc_I.inverse() * info.T_B_S;
      cam->q_B_C = (q_B_I * Eigen::Quaterniond(T_I_C.linear())).normalized();
      cam->p_B_C = q_B_I * T_I_C.translation();
    } catch (const InputError& e) {
      r.Issue("camera.sensor_yaml", r.lines().at("camera.sensor_yaml"), e.what());
    }
  }
  ReadIntrinsics(r, m, &cam->intrinsics);
  r.Double(m, "camera", "rate_hz", &cam->rate_hz);
  r.Rotation(m, "camera", "B_C", &cam->q_B_C);
  r.Vec3(m, "camera", "p_B_C", &cam->p_B_C);
  r.Double(m, "camera", "pixel_sigma", &cam->pixel_sigma);
}

void ReadModel(Reader& r, const YAML::Node& root, ModelConfig* model) {
  const std::string p = "model";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"kind", "k1", "gravity", "drag_accel_density", "angular_accel_density",
              "position_integration_density", "attitude_integration_density", "accel_xy_sigma",
              "constvel_accel_density"})) {
    return;
  }
  std::string kind;
  r.String(m, p, "kind", &kind);
  if (r.Value(m, p, "kind").IsDefined() && r.Value(m, p, "kind").IsScalar()) {
    try {
      model->kind = ParseProcessModelKind(kind);
    } catch (const InputError& e) {
      r.Issue("model.kind", r.lines().at("model.kind"), e.what());
    }
  }
  r.Double(m, p, "k1", &model->k1);
  r.Double(m, p, "gravity", &model->gravity);
  r.Double(m, p, "drag_accel_density", &model->drag_accel_density);
  r.Double(m, p, "angular_accel_density", &model->angular_accel_density);
  r.Double(m, p, "position_integration_density", &model->position_integration_density);
  r.Double(m, p, "attitude_integration_density", &model->attitude_integration_density);
  r.Double(m, p, "accel_xy_sigma", &model->accel_xy_sigma);
  r.Double(m, p, "constvel_accel_density", &model->constvel_accel_density);
}

void ReadFeatures(Reader& r, const YAML::Node& root, FeatureConfig* f) {
  const std::string p = "features";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"min_tracked", "max_in_state", "max_failed_associations", "mean_depth_m", "min_depth_m",
              "linearity_threshold", "convert_to_euclidean"})) {
    return;
  }
  r.Int(m, p, "min_tracked", &f->min_tracked);
  r.Int(m, p, "max_in_state", &f->max_in_state);
  r.Int(m, p, "max_failed_associations", &f->max_failed_associations);
  r.Double(m, p, "mean_depth_m", &f->mean_depth_m);
  r.Double(m, p, "min_depth_m", &f->min_depth_m);
  r.Double(m, p, "linearity_threshold", &f->linearity_threshold);
  r.Bool(m, p, "convert_to_euclidean", &f->convert_to_euclidean);
}

void ReadInit(Reader& r, const YAML::Node& root, InitConfig* in) {
  const std::string p = "init";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"from_ground_truth", "static_window_s", "static_max_gyro_std", "static_max_accel_std",
              "standstill_zero_velocity", "standstill_window_s", "standstill_max_accel_change",
              "standstill_max_gyro_change", "standstill_sigma_v", "sigma_p",
              "sigma_v", "sigma_roll_pitch_deg", "sigma_yaw_deg", "sigma_w", "sigma_bg", "sigma_ba"})) {
    return;
  }
  r.Bool(m, p, "from_ground_truth", &in->from_ground_truth);
  r.Double(m, p, "static_window_s", &in->static_window_s);
  r.Double(m, p, "static_max_gyro_std", &in->static_max_gyro_std);
  r.Double(m, p, "static_max_accel_std", &in->static_max_accel_std);
  r.Bool(m, p, "standstill_zero_velocity", &in->standstill_zero_velocity);
  r.Double(m, p, "standstill_window_s", &in->standstill_window_s);
  r.Double(m, p, "standstill_max_accel_change", &in->standstill_max_accel_change);
  r.Double(m, p, "standstill_max_gyro_change", &in->standstill_max_gyro_change);
  r.Double(m, p, "standstill_sigma_v", &in->standstill_sigma_v);
  r.Double(m, p, "sigma_p", &in->sigma_p);
  r.Double(m, p, "sigma_v", &in->sigma_v);
  r.Double(m, p, "sigma_roll_pitch_deg", &in->sigma_roll_pitch_deg);
  r.Double(m, p, "sigma_yaw_deg", &in->sigma_yaw_deg);
  r.Double(m, p, "sigma_w", &in->sigma_w);
  r.Double(m, p, "sigma_bg", &in->sigma_bg);
  r.Double(m, p, "sigma_ba", &in->sigma_ba);
}

void ReadEkf(Reader& r, const YAML::Node& root, EkfConfig* e) {
  const std::string p = "ekf";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"chi2_probability", "ransac", "ransac_iterations", "ransac_threshold_px", "seed", "output_imu_rate"})) {
    return;
  }
  r.Double(m, p, "chi2_probability", &e->chi2_probability);
  r.Bool(m, p, "ransac", &e->ransac);
  r.Int(m, p, "ransac_iterations", &e->ransac_iterations);
  r.Double(m, p, "ransac_threshold_px", &e->ransac_threshold_px);
  r.Uint64(m, p, "seed", &e->seed);
  r.Bool(m, p, "output_imu_rate", &e->output_imu_rate);
}

void ReadSmoother(Reader& r, const YAML::Node& root, SmootherConfig* s) {
  const std::string p = "smoother";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"window_frames", "startup_frames", "state_stride", "linear_solver", "batch_linear_solver", "max_iterations", "function_tolerance",
              "batch_max_iterations", "batch_function_tolerance", "startup_max_iterations",
              "startup_function_tolerance",
              "loss", "loss_scale_px", "imu_gate_probability", "vision_gate_probability",
              "keep_lost_features", "min_tracked", "batch_join_tracks"})) {
    return;
  }
  r.Int(m, p, "window_frames", &s->window_frames);
  r.Int(m, p, "startup_frames", &s->startup_frames);
  r.Int(m, p, "state_stride", &s->state_stride);
  r.String(m, p, "linear_solver", &s->linear_solver);
  r.String(m, p, "batch_linear_solver", &s->batch_linear_solver);
  r.Int(m, p, "max_iterations", &s->max_iterations);
  r.Double(m, p, "function_tolerance", &s->function_tolerance);
  r.Int(m, p, "batch_max_iterations", &s->batch_max_iterations);
  r.Double(m, p, "batch_function_tolerance", &s->batch_function_tolerance);
  r.Int(m, p, "startup_max_iterations", &s->startup_max_iterations);
  r.Double(m, p, "startup_function_tolerance", &s->startup_function_tolerance);
  r.String(m, p, "loss", &s->loss);
  r.Double(m, p, "loss_scale_px", &s->loss_scale_px);
  r.Double(m, p, "imu_gate_probability", &s->imu_gate_probability);
  r.Double(m, p, "vision_gate_probability", &s->vision_gate_probability);
  r.Bool(m, p, "keep_lost_features", &s->keep_lost_features);
  r.Int(m, p, "min_tracked", &s->min_tracked);
  r.Bool(m, p, "batch_join_tracks", &s->batch_join_tracks);
}

void ReadFrontend(Reader& r, const YAML::Node& root, FrontendConfig* f) {
  const std::string p = "frontend";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"matcher", "patch_size", "fast_threshold", "grid_cols", "grid_rows", "search_sigma",
              "max_search_radius_px", "min_ncc", "warp_patch", "orb_features"})) {
    return;
  }
  r.String(m, p, "matcher", &f->matcher);
  r.Int(m, p, "patch_size", &f->patch_size);
  r.Int(m, p, "fast_threshold", &f->fast_threshold);
  r.Int(m, p, "grid_cols", &f->grid_cols);
  r.Int(m, p, "grid_rows", &f->grid_rows);
  r.Double(m, p, "search_sigma", &f->search_sigma);
  r.Double(m, p, "max_search_radius_px", &f->max_search_radius_px);
  r.Double(m, p, "min_ncc", &f->min_ncc);
  r.Bool(m, p, "warp_patch", &f->warp_patch);
  r.Int(m, p, "orb_features", &f->orb_features);
}

void ReadSim(Reader& r, const YAML::Node& root, SimConfig* s) {
  const std::string p = "sim";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"duration_s", "seed", "trajectory", "replay_file", "integration_rate_hz", "k1", "room_size_m",
              "landmark_density_per_m2", "pixel_noise_px", "outlier_fraction", "vibration_accel_std",
              "vibration_gyro_std", "initial_gyro_bias", "initial_accel_bias", "max_landmark_range_m"})) {
    return;
  }
  r.Double(m, p, "duration_s", &s->duration_s);
  r.Uint64(m, p, "seed", &s->seed);
  r.String(m, p, "trajectory", &s->trajectory);
  if (const auto f = r.Path(m, p, "replay_file")) s->replay_file = *f;
  r.Double(m, p, "integration_rate_hz", &s->integration_rate_hz);
  r.Double(m, p, "k1", &s->k1);
  r.Vec3(m, p, "room_size_m", &s->room_size_m);
  r.Double(m, p, "landmark_density_per_m2", &s->landmark_density_per_m2);
  r.Double(m, p, "pixel_noise_px", &s->pixel_noise_px);
  r.Double(m, p, "outlier_fraction", &s->outlier_fraction);
  r.Double(m, p, "vibration_accel_std", &s->vibration_accel_std);
  r.Double(m, p, "vibration_gyro_std", &s->vibration_gyro_std);
  r.Vec3(m, p, "initial_gyro_bias", &s->initial_gyro_bias);
  r.Vec3(m, p, "initial_accel_bias", &s->initial_accel_bias);
  r.Double(m, p, "max_landmark_range_m", &s->max_landmark_range_m);
}

void ReadLimits(Reader& r, const YAML::Node& root, InputLimits* l) {
  const std::string p = "limits";
  const YAML::Node m = r.Value(root, "", p);
  if (!r.Map(m, p,
             {"max_accel_m_s2", "max_gyro_rad_s", "max_position_m", "max_speed_m_s", "pixel_margin_px",
              "max_time_jump_s"})) {
    return;
  }
  r.Double(m, p, "max_accel_m_s2", &l->max_accel_m_s2);
  r.Double(m, p, "max_gyro_rad_s", &l->max_gyro_rad_s);
  r.Double(m, p, "max_position_m", &l->max_position_m);
  r.Double(m, p, "max_speed_m_s", &l->max_speed_m_s);
  r.Double(m, p, "pixel_margin_px", &l->pixel_margin_px);
  r.Double(m, p, "max_time_jump_s", &l->max_time_jump_s);
}

Config Load(const std::string& yaml, const std::string& name, const fs::path& base_dir,
            const std::optional<fs::path>& log_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw InputError(name, e.mark.line >= 0 ? e.mark.line + 1 : 0, "YAML syntax error: " + e.msg);
  }
  Reader r(name, base_dir, log_dir);
  Config c;
  if (r.Map(root, "", {"imu", "camera", "model", "features", "init", "ekf", "smoother", "frontend", "sim", "limits"})) {
    Eigen::Isometry3d T_Beuroc_I = Eigen::Isometry3d::Identity();
    ReadImu(r, root, &c.imu, &T_Beuroc_I);
    ReadCamera(r, root, c.imu.q_B_I, T_Beuroc_I, &c.camera);
    ReadModel(r, root, &c.model);
    ReadFeatures(r, root, &c.features);
    ReadInit(r, root, &c.init);
    ReadEkf(r, root, &c.ekf);
    ReadSmoother(r, root, &c.smoother);
    ReadFrontend(r, root, &c.frontend);
    ReadSim(r, root, &c.sim);
    ReadLimits(r, root, &c.limits);
  }
  for (ConfigIssue issue : ValidateConfig(c, name)) {
    const auto line = r.lines().find(issue.key);
    if (line != r.lines().end() && line->second > 0) issue.why += " (line " + std::to_string(line->second) + ")";
    r.issues().push_back(issue);
  }
  if (!r.issues().empty()) throw ConfigError(r.issues());
  return c;
}

/// Collects value problems of a parsed or hand-built config.
class Validator {
 public:
  explicit Validator(std::string file) : file_(std::move(file)) {}
  std::vector<ConfigIssue> issues;

  void Check(bool ok, const std::string& key, const std::string& why) {
    if (!ok) issues.push_back({file_, key, why});
  }
  void Positive(double x, const std::string& key) {
    Check(std::isfinite(x) && x > 0, key, "must be a finite number > 0 (got " + io::FormatDouble(x) + ")");
  }
  /// A finite number in (0, hi]: `hi` bounds what a sensor, rig or model can plausibly have.
  void Bounded(double x, double hi, const std::string& key) {
    Check(std::isfinite(x) && x > 0 && x <= hi, key,
          "must be a finite number in (0, " + io::FormatDouble(hi) + "] (got " + io::FormatDouble(x) + ")");
  }
  void NonNegative(double x, const std::string& key) {
    Check(std::isfinite(x) && x >= 0, key, "must be a finite number >= 0 (got " + io::FormatDouble(x) + ")");
  }
  void AtLeast(int64_t x, int64_t lo, const std::string& key) {
    Check(x >= lo, key, "must be >= " + std::to_string(lo) + " (got " + std::to_string(x) + ")");
  }
  void Finite(const Eigen::Vector3d& v, const std::string& key) { Check(v.allFinite(), key, "must be finite"); }
  void Unit(const Eigen::Quaterniond& q, const std::string& key) {
    Check(std::abs(q.norm() - 1.0) <= kQuaternionNormTolerance, key,
          "must be a unit quaternion (|q| = " + io::FormatDouble(q.norm()) + ")");
  }
  void OneOf(const std::string& s, const std::vector<std::string>& valid, const std::string& key) {
    bool ok = false;
    for (const auto& v : valid) ok = ok || v == s;
    Check(ok, key, "unknown value '" + s + "' (valid: " + Join(valid) + ")");
  }

 private:
  std::string file_;
};

void Line(std::ostringstream& os, int indent, const std::string& key, const std::string& value) {
  os << std::string(indent, ' ') << key << ": " << value << "\n";
}

std::string Num(double x) { return io::FormatDouble(x); }

template <typename Vec>
std::string List(const Vec& v) {
  std::string s = "[";
  for (int i = 0; i < static_cast<int>(v.size()); ++i) s += (i ? ", " : "") + Num(v[i]);
  return s + "]";
}

std::string Quat(const Eigen::Quaterniond& q) { return List(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z())); }

std::string Quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string Bool(bool b) { return b ? "true" : "false"; }

/// Why the lens model `k` cannot be inverted over its image, or "" when it can. Along
/// the ray to each image corner, the distortion of normalised coordinates must keep a
/// positive Jacobian determinant and grow along the ray, from the optical axis until
/// both the undistorted and the distorted radius reach the corner's; otherwise pixels
/// fold onto each other, or the corner has no bearing.
std::string DistortionProblem(const CameraIntrinsics& k) {
  if (k.distortion == Distortion::kNone) return "";
  constexpr double kRelativeStep = 1e-3;
  constexpr double kMaxRadius = 60.0;  // tan(89 deg): beyond it a pinhole bearing is meaningless
  const double w = k.width - 1.0, h = k.height - 1.0;
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(0, h),
                                    Eigen::Vector2d(w, h)}) {
    const Eigen::Vector2d corner((uv.x() - k.cx) / k.fx, (uv.y() - k.cy) / k.fy);
    const double r_corner = corner.norm();
    if (!(r_corner > 0)) continue;
    const Eigen::Vector2d dir = corner / r_corner;
    const std::string where = "on the way to the image corner (" + Num(uv.x()) + ", " + Num(uv.y()) + ") px";
    double previous = 0;
    for (double r = kRelativeStep * r_corner;; r += kRelativeStep * std::max(r, r_corner)) {
      if (r > kMaxRadius) {
        return "the " + ToString(k.distortion) + " distortion never reaches the image corner (" + Num(uv.x()) +
               ", " + Num(uv.y()) + ") px: its pixels have no bearing";
      }
      Eigen::Matrix2d J;
      const Eigen::Vector2d d = Distort<double>(k, r * dir, &J);
      const double along = dir.dot(d);
      if (!(J.determinant() > 0) || !(along > previous)) {
        return "the " + ToString(k.distortion) + " distortion is not invertible over the image: it folds back at " +
               "normalised radius " + Num(r) + " " + where;
      }
      previous = along;
      if (r >= r_corner && along >= r_corner) break;
    }
  }
  return "";
}

}  // namespace

std::string ToString(ProcessModelKind kind) {
  switch (kind) {
    case ProcessModelKind::kDrag: return "drag";
    case ProcessModelKind::kStrapdown: return "strapdown";
    case ProcessModelKind::kConstVel: return "constvel";
  }
  return "drag";
}

ProcessModelKind ParseProcessModelKind(const std::string& name) {
  for (const auto k : {ProcessModelKind::kDrag, ProcessModelKind::kStrapdown, ProcessModelKind::kConstVel}) {
    if (name == ToString(k)) return k;
  }
  throw InputError("", 0, "unknown process model '" + name + "' (valid: drag, strapdown, constvel)");
}

std::vector<ConfigIssue> ValidateConfig(const Config& c, const std::string& file) {
  Validator v(file);
  const ImuConfig& imu = c.imu;
  v.Bounded(imu.rate_hz, kMaxRateHz, "imu.rate_hz");
  v.Bounded(imu.gyro_noise_density, kMaxNoise, "imu.gyro_noise_density");
  v.Bounded(imu.gyro_random_walk, kMaxNoise, "imu.gyro_random_walk");
  v.Bounded(imu.accel_noise_density, kMaxNoise, "imu.accel_noise_density");
  v.Bounded(imu.accel_random_walk, kMaxNoise, "imu.accel_random_walk");
  v.Unit(imu.q_B_I, "imu.q_B_I");
  v.Positive(imu.max_gap_s, "imu.max_gap_s");
  if (imu.rate_hz > 0 && imu.max_gap_s > 0) {
    v.Check(imu.max_gap_s > 1.0 / imu.rate_hz, "imu.max_gap_s",
            "must be larger than the sample period 1/rate_hz = " + Num(1.0 / imu.rate_hz) + " s (got " +
                Num(imu.max_gap_s) + ")");
  }
  v.Positive(imu.max_bridged_gap_s, "imu.max_bridged_gap_s");
  v.Check(!(imu.max_bridged_gap_s < imu.max_gap_s), "imu.max_bridged_gap_s",
          "must be >= imu.max_gap_s = " + Num(imu.max_gap_s) + " (got " + Num(imu.max_bridged_gap_s) + ")");
  if (imu.rate_hz > 0) {
    v.Check(!(imu.max_bridged_gap_s * imu.rate_hz > kMaxBridgedSteps), "imu.max_bridged_gap_s",
            "bridging it would take more than " + Num(kMaxBridgedSteps) + " IMU periods (got " +
                Num(imu.max_bridged_gap_s) + " s at " + Num(imu.rate_hz) + " Hz)");
  }

  const CameraConfig& cam = c.camera;
  const CameraIntrinsics& k = cam.intrinsics;
  v.Check(k.width >= 1 && k.width <= kMaxImageSidePx, "camera.intrinsics.width",
          "must lie in [1, " + std::to_string(kMaxImageSidePx) + "] (got " + std::to_string(k.width) + ")");
  v.Check(k.height >= 1 && k.height <= kMaxImageSidePx, "camera.intrinsics.height",
          "must lie in [1, " + std::to_string(kMaxImageSidePx) + "] (got " + std::to_string(k.height) + ")");
  v.Bounded(k.fx, kMaxFocalPx, "camera.intrinsics.fx");
  v.Bounded(k.fy, kMaxFocalPx, "camera.intrinsics.fy");
  v.Check(std::isfinite(k.cx) && k.cx >= 0 && k.cx <= k.width, "camera.intrinsics.cx",
          "principal point must lie in the image [0, width = " + std::to_string(k.width) + "] (got " + Num(k.cx) +
              ")");
  v.Check(std::isfinite(k.cy) && k.cy >= 0 && k.cy <= k.height, "camera.intrinsics.cy",
          "principal point must lie in the image [0, height = " + std::to_string(k.height) + "] (got " +
              Num(k.cy) + ")");
  bool finite_k = true;
  for (double x : k.k) finite_k = finite_k && std::isfinite(x);
  v.Check(finite_k, "camera.intrinsics.coefficients", "must be finite");
  if (finite_k && k.width >= 1 && k.height >= 1 && k.fx > 0 && k.fy > 0 && std::isfinite(k.fx) &&
      std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy)) {
    const std::string why = DistortionProblem(k);
    v.Check(why.empty(), "camera.intrinsics.coefficients", why);
  }
  v.Bounded(cam.rate_hz, kMaxRateHz, "camera.rate_hz");
  v.Unit(cam.q_B_C, "camera.q_B_C");
  v.Finite(cam.p_B_C, "camera.p_B_C");
  v.Bounded(cam.pixel_sigma, kMaxNoise, "camera.pixel_sigma");

  const ModelConfig& m = c.model;
  v.Bounded(m.k1, kMaxDrag, "model.k1");
  v.Bounded(m.gravity, kMaxGravity, "model.gravity");
  v.Bounded(m.drag_accel_density, kMaxNoise, "model.drag_accel_density");
  v.Bounded(m.angular_accel_density, kMaxNoise, "model.angular_accel_density");
  v.Bounded(m.position_integration_density, kMaxNoise, "model.position_integration_density");
  v.Bounded(m.attitude_integration_density, kMaxNoise, "model.attitude_integration_density");
  v.Bounded(m.accel_xy_sigma, kMaxNoise, "model.accel_xy_sigma");
  v.Bounded(m.constvel_accel_density, kMaxNoise, "model.constvel_accel_density");

  const FeatureConfig& f = c.features;
  v.AtLeast(f.min_tracked, 1, "features.min_tracked");
  v.AtLeast(f.max_in_state, 1, "features.max_in_state");
  v.Check(f.max_in_state >= f.min_tracked, "features.max_in_state",
          "must be >= features.min_tracked = " + std::to_string(f.min_tracked) + " (got " +
              std::to_string(f.max_in_state) + ")");
  v.AtLeast(f.max_failed_associations, 1, "features.max_failed_associations");
  v.Bounded(f.mean_depth_m, kMaxDistanceM, "features.mean_depth_m");
  v.Bounded(f.min_depth_m, kMaxDistanceM, "features.min_depth_m");
  v.Check(!(f.min_depth_m >= f.mean_depth_m), "features.min_depth_m",
          "must be smaller than features.mean_depth_m = " + Num(f.mean_depth_m) + " (got " + Num(f.min_depth_m) +
              ")");
  v.Positive(f.linearity_threshold, "features.linearity_threshold");

  const InitConfig& in = c.init;
  v.Positive(in.static_window_s, "init.static_window_s");
  v.Positive(in.static_max_gyro_std, "init.static_max_gyro_std");
  v.Positive(in.static_max_accel_std, "init.static_max_accel_std");
  v.Positive(in.standstill_window_s, "init.standstill_window_s");
  v.Positive(in.standstill_max_accel_change, "init.standstill_max_accel_change");
  v.Positive(in.standstill_max_gyro_change, "init.standstill_max_gyro_change");
  v.Bounded(in.standstill_sigma_v, kMaxNoise, "init.standstill_sigma_v");
  v.Bounded(in.sigma_p, kMaxNoise, "init.sigma_p");
  v.Bounded(in.sigma_v, kMaxNoise, "init.sigma_v");
  v.Bounded(in.sigma_roll_pitch_deg, kMaxAngleDeg, "init.sigma_roll_pitch_deg");
  v.Bounded(in.sigma_yaw_deg, kMaxAngleDeg, "init.sigma_yaw_deg");
  v.Bounded(in.sigma_w, kMaxNoise, "init.sigma_w");
  v.Bounded(in.sigma_bg, kMaxNoise, "init.sigma_bg");
  v.Bounded(in.sigma_ba, kMaxNoise, "init.sigma_ba");

  const EkfConfig& e = c.ekf;
  v.Check(std::isfinite(e.chi2_probability) && e.chi2_probability > 0 && e.chi2_probability < 1,
          "ekf.chi2_probability", "must lie in (0, 1) (got " + Num(e.chi2_probability) + ")");
  v.AtLeast(e.ransac_iterations, 1, "ekf.ransac_iterations");
  v.Positive(e.ransac_threshold_px, "ekf.ransac_threshold_px");

  const SmootherConfig& s = c.smoother;
  v.AtLeast(s.window_frames, 1, "smoother.window_frames");
  v.AtLeast(s.min_tracked, 0, "smoother.min_tracked");
  v.AtLeast(s.startup_frames, 0, "smoother.startup_frames");
  v.AtLeast(s.state_stride, 0, "smoother.state_stride");
  v.OneOf(s.linear_solver, {"SPARSE_NORMAL_CHOLESKY", "SPARSE_SCHUR", "DENSE_SCHUR"}, "smoother.linear_solver");
  v.OneOf(s.batch_linear_solver, {"SPARSE_NORMAL_CHOLESKY", "SPARSE_SCHUR", "DENSE_SCHUR"},
          "smoother.batch_linear_solver");
  v.AtLeast(s.max_iterations, 1, "smoother.max_iterations");
  v.Positive(s.function_tolerance, "smoother.function_tolerance");
  v.AtLeast(s.batch_max_iterations, 1, "smoother.batch_max_iterations");
  v.Positive(s.batch_function_tolerance, "smoother.batch_function_tolerance");
  v.AtLeast(s.startup_max_iterations, 1, "smoother.startup_max_iterations");
  v.Positive(s.startup_function_tolerance, "smoother.startup_function_tolerance");
  v.OneOf(s.loss, {"huber", "cauchy", "none"}, "smoother.loss");
  v.Positive(s.loss_scale_px, "smoother.loss_scale_px");
  v.Check(std::isfinite(s.imu_gate_probability) && s.imu_gate_probability > 0 && s.imu_gate_probability <= 1,
          "smoother.imu_gate_probability", "must lie in (0, 1] (got " + Num(s.imu_gate_probability) + ")");
  v.Check(std::isfinite(s.vision_gate_probability) && s.vision_gate_probability > 0 &&
              s.vision_gate_probability <= 1,
          "smoother.vision_gate_probability", "must lie in (0, 1] (got " + Num(s.vision_gate_probability) + ")");

  const FrontendConfig& fe = c.frontend;
  v.OneOf(fe.matcher, {"patch", "orb"}, "frontend.matcher");
  v.Check(fe.patch_size >= 5 && fe.patch_size % 2 == 1, "frontend.patch_size",
          "must be an odd number >= 5 (got " + std::to_string(fe.patch_size) + ")");
  v.AtLeast(fe.fast_threshold, 1, "frontend.fast_threshold");
  v.AtLeast(fe.grid_cols, 1, "frontend.grid_cols");
  v.AtLeast(fe.grid_rows, 1, "frontend.grid_rows");
  v.Positive(fe.search_sigma, "frontend.search_sigma");
  v.Check(std::isfinite(fe.max_search_radius_px) && fe.max_search_radius_px >= 1, "frontend.max_search_radius_px",
          "must be a finite number >= 1 (got " + Num(fe.max_search_radius_px) + ")");
  v.Check(std::isfinite(fe.min_ncc) && fe.min_ncc > 0 && fe.min_ncc < 1, "frontend.min_ncc",
          "must lie in (0, 1) (got " + Num(fe.min_ncc) + ")");
  v.AtLeast(fe.orb_features, 1, "frontend.orb_features");

  const SimConfig& sim = c.sim;
  // The estimators' static initialisation needs init.static_window_s of log; the upper
  // bound keeps the simulated log in memory.
  v.Check(std::isfinite(sim.duration_s) && !(sim.duration_s < in.static_window_s) &&
              sim.duration_s <= kMaxSimDurationS,
          "sim.duration_s",
          "must lie in [init.static_window_s = " + Num(in.static_window_s) + ", " + Num(kMaxSimDurationS) +
              "] s (got " + Num(sim.duration_s) + ")");
  v.OneOf(sim.trajectory, {"aggressive", "replay"}, "sim.trajectory");
  v.Check(sim.trajectory != "replay" || !sim.replay_file.empty(), "sim.replay_file",
          "sim.trajectory is 'replay' but no replay_file is given");
  v.Bounded(sim.integration_rate_hz, kMaxRateHz, "sim.integration_rate_hz");
  v.Check(!(sim.integration_rate_hz < imu.rate_hz), "sim.integration_rate_hz",
          "must be >= imu.rate_hz = " + Num(imu.rate_hz) + " (got " + Num(sim.integration_rate_hz) + ")");
  v.Bounded(sim.k1, kMaxDrag, "sim.k1");
  v.Check(sim.room_size_m.allFinite() && (sim.room_size_m.array() > 0).all(), "sim.room_size_m",
          "every side must be > 0");
  v.Positive(sim.landmark_density_per_m2, "sim.landmark_density_per_m2");
  v.NonNegative(sim.pixel_noise_px, "sim.pixel_noise_px");
  v.Check(std::isfinite(sim.outlier_fraction) && sim.outlier_fraction >= 0 && sim.outlier_fraction < 1,
          "sim.outlier_fraction", "must lie in [0, 1) (got " + Num(sim.outlier_fraction) + ")");
  v.NonNegative(sim.vibration_accel_std, "sim.vibration_accel_std");
  v.NonNegative(sim.vibration_gyro_std, "sim.vibration_gyro_std");
  v.Finite(sim.initial_gyro_bias, "sim.initial_gyro_bias");
  v.Finite(sim.initial_accel_bias, "sim.initial_accel_bias");
  v.Positive(sim.max_landmark_range_m, "sim.max_landmark_range_m");

  const InputLimits& l = c.limits;
  v.Positive(l.max_accel_m_s2, "limits.max_accel_m_s2");
  v.Positive(l.max_gyro_rad_s, "limits.max_gyro_rad_s");
  v.Positive(l.max_position_m, "limits.max_position_m");
  v.Positive(l.max_speed_m_s, "limits.max_speed_m_s");
  v.NonNegative(l.pixel_margin_px, "limits.pixel_margin_px");
  v.Positive(l.max_time_jump_s, "limits.max_time_jump_s");
  v.Check(!(l.max_time_jump_s > 0 && l.max_time_jump_s < imu.max_bridged_gap_s), "limits.max_time_jump_s",
          "must be >= imu.max_bridged_gap_s = " + Num(imu.max_bridged_gap_s) + " (got " + Num(l.max_time_jump_s) +
              ")");
  return v.issues;
}

Config LoadConfig(const fs::path& file, const std::optional<fs::path>& log_dir) {
  const std::string text = io::ReadTextFile(file);
  Config c = Load(text, file.string(), file.parent_path(), log_dir);
  c.source_file = file;
  return c;
}

Config LoadConfigFromString(const std::string& yaml, const std::string& name_for_errors,
                            const std::optional<fs::path>& log_dir) {
  return Load(yaml, name_for_errors, fs::path(), log_dir);
}

std::string ConfigToYaml(const Config& c) {
  std::ostringstream os;
  os << kConfigHeaderLine << "\n";
  os << "imu:\n";
  Line(os, 2, "rate_hz", Num(c.imu.rate_hz));
  Line(os, 2, "gyro_noise_density", Num(c.imu.gyro_noise_density));
  Line(os, 2, "gyro_random_walk", Num(c.imu.gyro_random_walk));
  Line(os, 2, "accel_noise_density", Num(c.imu.accel_noise_density));
  Line(os, 2, "accel_random_walk", Num(c.imu.accel_random_walk));
  Line(os, 2, "q_B_I", Quat(c.imu.q_B_I));
  Line(os, 2, "max_gap_s", Num(c.imu.max_gap_s));
  Line(os, 2, "max_bridged_gap_s", Num(c.imu.max_bridged_gap_s));
  const CameraIntrinsics& k = c.camera.intrinsics;
  os << "camera:\n  intrinsics:\n";
  Line(os, 4, "width", std::to_string(k.width));
  Line(os, 4, "height", std::to_string(k.height));
  Line(os, 4, "fx", Num(k.fx));
  Line(os, 4, "fy", Num(k.fy));
  Line(os, 4, "cx", Num(k.cx));
  Line(os, 4, "cy", Num(k.cy));
  Line(os, 4, "distortion", ToString(k.distortion));
  Line(os, 4, "coefficients", List(k.k));
  Line(os, 2, "rate_hz", Num(c.camera.rate_hz));
  Line(os, 2, "q_B_C", Quat(c.camera.q_B_C));
  Line(os, 2, "p_B_C", List(c.camera.p_B_C));
  Line(os, 2, "pixel_sigma", Num(c.camera.pixel_sigma));
  const ModelConfig& m = c.model;
  os << "model:\n";
  Line(os, 2, "kind", ToString(m.kind));
  Line(os, 2, "k1", Num(m.k1));
  Line(os, 2, "gravity", Num(m.gravity));
  Line(os, 2, "drag_accel_density", Num(m.drag_accel_density));
  Line(os, 2, "angular_accel_density", Num(m.angular_accel_density));
  Line(os, 2, "position_integration_density", Num(m.position_integration_density));
  Line(os, 2, "attitude_integration_density", Num(m.attitude_integration_density));
  Line(os, 2, "accel_xy_sigma", Num(m.accel_xy_sigma));
  Line(os, 2, "constvel_accel_density", Num(m.constvel_accel_density));
  const FeatureConfig& f = c.features;
  os << "features:\n";
  Line(os, 2, "min_tracked", std::to_string(f.min_tracked));
  Line(os, 2, "max_in_state", std::to_string(f.max_in_state));
  Line(os, 2, "max_failed_associations", std::to_string(f.max_failed_associations));
  Line(os, 2, "mean_depth_m", Num(f.mean_depth_m));
  Line(os, 2, "min_depth_m", Num(f.min_depth_m));
  Line(os, 2, "linearity_threshold", Num(f.linearity_threshold));
  Line(os, 2, "convert_to_euclidean", Bool(f.convert_to_euclidean));
  const InitConfig& in = c.init;
  os << "init:\n";
  Line(os, 2, "from_ground_truth", Bool(in.from_ground_truth));
  Line(os, 2, "static_window_s", Num(in.static_window_s));
  Line(os, 2, "static_max_gyro_std", Num(in.static_max_gyro_std));
  Line(os, 2, "static_max_accel_std", Num(in.static_max_accel_std));
  Line(os, 2, "standstill_zero_velocity", Bool(in.standstill_zero_velocity));
  Line(os, 2, "standstill_window_s", Num(in.standstill_window_s));
  Line(os, 2, "standstill_max_accel_change", Num(in.standstill_max_accel_change));
  Line(os, 2, "standstill_max_gyro_change", Num(in.standstill_max_gyro_change));
  Line(os, 2, "standstill_sigma_v", Num(in.standstill_sigma_v));
  Line(os, 2, "sigma_p", Num(in.sigma_p));
  Line(os, 2, "sigma_v", Num(in.sigma_v));
  Line(os, 2, "sigma_roll_pitch_deg", Num(in.sigma_roll_pitch_deg));
  Line(os, 2, "sigma_yaw_deg", Num(in.sigma_yaw_deg));
  Line(os, 2, "sigma_w", Num(in.sigma_w));
  Line(os, 2, "sigma_bg", Num(in.sigma_bg));
  Line(os, 2, "sigma_ba", Num(in.sigma_ba));
  const EkfConfig& e = c.ekf;
  os << "ekf:\n";
  Line(os, 2, "chi2_probability", Num(e.chi2_probability));
  Line(os, 2, "ransac", Bool(e.ransac));
  Line(os, 2, "ransac_iterations", std::to_string(e.ransac_iterations));
  Line(os, 2, "ransac_threshold_px", Num(e.ransac_threshold_px));
  Line(os, 2, "seed", std::to_string(e.seed));
  Line(os, 2, "output_imu_rate", Bool(e.output_imu_rate));
  const SmootherConfig& s = c.smoother;
  os << "smoother:\n";
  Line(os, 2, "window_frames", std::to_string(s.window_frames));
  Line(os, 2, "startup_frames", std::to_string(s.startup_frames));
  Line(os, 2, "state_stride", std::to_string(s.state_stride));
  Line(os, 2, "linear_solver", Quoted(s.linear_solver));
  Line(os, 2, "batch_linear_solver", Quoted(s.batch_linear_solver));
  Line(os, 2, "max_iterations", std::to_string(s.max_iterations));
  Line(os, 2, "function_tolerance", Num(s.function_tolerance));
  Line(os, 2, "batch_max_iterations", std::to_string(s.batch_max_iterations));
  Line(os, 2, "batch_function_tolerance", Num(s.batch_function_tolerance));
  Line(os, 2, "startup_max_iterations", std::to_string(s.startup_max_iterations));
  Line(os, 2, "startup_function_tolerance", Num(s.startup_function_tolerance));
  Line(os, 2, "loss", Quoted(s.loss));
  Line(os, 2, "loss_scale_px", Num(s.loss_scale_px));
  Line(os, 2, "imu_gate_probability", Num(s.imu_gate_probability));
  Line(os, 2, "vision_gate_probability", Num(s.vision_gate_probability));
  Line(os, 2, "keep_lost_features", Bool(s.keep_lost_features));
  Line(os, 2, "min_tracked", std::to_string(s.min_tracked));
  Line(os, 2, "batch_join_tracks", Bool(s.batch_join_tracks));
  const FrontendConfig& fe = c.frontend;
  os << "frontend:\n";
  Line(os, 2, "matcher", Quoted(fe.matcher));
  Line(os, 2, "patch_size", std::to_string(fe.patch_size));
  Line(os, 2, "fast_threshold", std::to_string(fe.fast_threshold));
  Line(os, 2, "grid_cols", std::to_string(fe.grid_cols));
  Line(os, 2, "grid_rows", std::to_string(fe.grid_rows));
  Line(os, 2, "search_sigma", Num(fe.search_sigma));
  Line(os, 2, "max_search_radius_px", Num(fe.max_search_radius_px));
  Line(os, 2, "min_ncc", Num(fe.min_ncc));
  Line(os, 2, "warp_patch", Bool(fe.warp_patch));
  Line(os, 2, "orb_features", std::to_string(fe.orb_features));
  const SimConfig& sim = c.sim;
  os << "sim:\n";
  Line(os, 2, "duration_s", Num(sim.duration_s));
  Line(os, 2, "seed", std::to_string(sim.seed));
  Line(os, 2, "trajectory", Quoted(sim.trajectory));
  if (!sim.replay_file.empty()) Line(os, 2, "replay_file", Quoted(sim.replay_file.string()));
  Line(os, 2, "integration_rate_hz", Num(sim.integration_rate_hz));
  Line(os, 2, "k1", Num(sim.k1));
  Line(os, 2, "room_size_m", List(sim.room_size_m));
  Line(os, 2, "landmark_density_per_m2", Num(sim.landmark_density_per_m2));
  Line(os, 2, "pixel_noise_px", Num(sim.pixel_noise_px));
  Line(os, 2, "outlier_fraction", Num(sim.outlier_fraction));
  Line(os, 2, "vibration_accel_std", Num(sim.vibration_accel_std));
  Line(os, 2, "vibration_gyro_std", Num(sim.vibration_gyro_std));
  Line(os, 2, "initial_gyro_bias", List(sim.initial_gyro_bias));
  Line(os, 2, "initial_accel_bias", List(sim.initial_accel_bias));
  Line(os, 2, "max_landmark_range_m", Num(sim.max_landmark_range_m));
  const InputLimits& l = c.limits;
  os << "limits:\n";
  Line(os, 2, "max_accel_m_s2", Num(l.max_accel_m_s2));
  Line(os, 2, "max_gyro_rad_s", Num(l.max_gyro_rad_s));
  Line(os, 2, "max_position_m", Num(l.max_position_m));
  Line(os, 2, "max_speed_m_s", Num(l.max_speed_m_s));
  Line(os, 2, "pixel_margin_px", Num(l.pixel_margin_px));
  Line(os, 2, "max_time_jump_s", Num(l.max_time_jump_s));
  return os.str();
}

void WriteConfig(const Config& config, const fs::path& file) { io::WriteFileAtomic(file, ConfigToYaml(config)); }

}  // namespace vif
