// EuRoC (ASL) sensor.yaml parsing: imu0 and cam0.
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "vif/core/error.h"
#include "vif/io/csv.h"
#include "vif/io/euroc.h"

namespace vif {
namespace {

/// A parsed sensor.yaml and the name used in messages.
struct SensorYaml {
  std::string file;
  YAML::Node root;

  int Line(const YAML::Node& n) const { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

  [[noreturn]] void Fail(const YAML::Node& where, const std::string& key, const std::string& why) const {
    throw InputError(file, Line(where), "key '" + key + "': " + why);
  }

  YAML::Node Required(const std::string& key) const {
    const YAML::Node n = root[key];
    if (!n.IsDefined() || n.IsNull()) throw InputError(file, 0, "missing key '" + key + "'");
    return n;
  }

  double Number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) Fail(n, key, "expected a number");
    const auto x = io::ParseDouble(n.Scalar());
    if (!x) Fail(n, key, "expected a number, got '" + n.Scalar() + "'");
    if (!std::isfinite(*x)) Fail(n, key, "not a finite number: '" + n.Scalar() + "'");
    return *x;
  }

  double Number(const std::string& key) const { return Number(Required(key), key); }

  std::vector<double> Numbers(const std::string& key, size_t count) const {
    const YAML::Node n = Required(key);
    if (!n.IsSequence() || n.size() != count) {
      Fail(n, key, "expected a list of " + std::to_string(count) + " numbers");
    }
    std::vector<double> out;
    for (size_t i = 0; i < count; ++i) out.push_back(Number(n[i], key));
    return out;
  }

  std::string String(const std::string& key) const {
    const YAML::Node n = Required(key);
    if (!n.IsScalar()) Fail(n, key, "expected a string");
    return n.Scalar();
  }

  /// `T_BS: {cols: 4, rows: 4, data: [16 numbers, row-major]}`; rigid within 1e-6.
  Eigen::Isometry3d Transform(const std::string& key) const {
    const YAML::Node n = Required(key);
    if (!n.IsMap()) Fail(n, key, "expected a map {cols, rows, data}");
    const YAML::Node rows = n["rows"], cols = n["cols"], data = n["data"];
    if (!rows.IsDefined() || !cols.IsDefined() || !data.IsDefined()) {
      Fail(n, key, "expected the keys cols, rows and data");
    }
    if (Number(rows, key + ".rows") != 4 || Number(cols, key + ".cols") != 4) {
      Fail(n, key, "expected a 4x4 matrix");
    }
    if (!data.IsSequence() || data.size() != 16) Fail(data, key + ".data", "expected 16 numbers");
    Eigen::Matrix4d T;
    for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = Number(data[i], key + ".data");
    if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
      Fail(data, key, "last row must be [0, 0, 0, 1]");
    }
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const double orthonormality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orthonormality > 1e-6 || R.determinant() < 0) {
      Fail(data, key,
           "rotation part is not a rotation (max |R^T R - I| = " + io::FormatDouble(orthonormality) +
               ", det = " + io::FormatDouble(R.determinant()) + ")");
    }
    Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
    out.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
    out.translation() = T.topRightCorner<3, 1>();
    return out;
  }
};

SensorYaml LoadSensorYaml(const std::filesystem::path& file) {
  std::string text = io::ReadTextFile(file);
  // OpenCV-style files open with "%YAML:1.0", which is not a valid YAML directive.
  // Blank that line (keeping the line numbers) before handing the text to yaml-cpp.
  if (text.rfind("%YAML:", 0) == 0) {
    const size_t eol = text.find('\n');
    text.erase(0, eol == std::string::npos ? text.size() : eol);
  }
  SensorYaml out{file.string(), {}};
  try {
    out.root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    throw InputError(out.file, e.mark.line >= 0 ? e.mark.line + 1 : 0, "YAML syntax error: " + e.msg);
  }
  if (!out.root.IsMap()) throw InputError(out.file, 0, "expected a YAML map at the top level");
  return out;
}

}  // namespace

ImuSensorInfo ReadImuSensorYaml(const std::filesystem::path& file) {
  const SensorYaml y = LoadSensorYaml(file);
  ImuSensorInfo info;
  info.T_B_S = y.Transform("T_BS");
  info.rate_hz = y.Number("rate_hz");
  info.gyro_noise_density = y.Number("gyroscope_noise_density");
  info.gyro_random_walk = y.Number("gyroscope_random_walk");
  info.accel_noise_density = y.Number("accelerometer_noise_density");
  info.accel_random_walk = y.Number("accelerometer_random_walk");
  return info;
}

CameraSensorInfo ReadCameraSensorYaml(const std::filesystem::path& file) {
  const SensorYaml y = LoadSensorYaml(file);
  CameraSensorInfo info;
  info.T_B_S = y.Transform("T_BS");
  info.rate_hz = y.Number("rate_hz");
  const std::string model = y.String("camera_model");
  if (model != "pinhole") {
    y.Fail(y.root["camera_model"], "camera_model", "unsupported camera model '" + model + "' (only pinhole)");
  }
  const std::vector<double> resolution = y.Numbers("resolution", 2);
  const std::vector<double> k = y.Numbers("intrinsics", 4);
  CameraIntrinsics& c = info.intrinsics;
  c.width = static_cast<int>(resolution[0]);
  c.height = static_cast<int>(resolution[1]);
  if (c.width != resolution[0] || c.height != resolution[1] || c.width <= 0 || c.height <= 0) {
    y.Fail(y.root["resolution"], "resolution", "expected two positive integers [width, height]");
  }
  c.fx = k[0];
  c.fy = k[1];
  c.cx = k[2];
  c.cy = k[3];
  const std::string distortion = y.String("distortion_model");
  if (distortion == "radial-tangential" || distortion == "radtan") {
    c.distortion = Distortion::kRadTan;
  } else if (distortion == "equidistant") {
    c.distortion = Distortion::kEquidistant;
  } else if (distortion == "none") {
    c.distortion = Distortion::kNone;
  } else {
    y.Fail(y.root["distortion_model"], "distortion_model",
           "unknown distortion model '" + distortion + "' (radial-tangential, equidistant or none)");
  }
  if (c.distortion != Distortion::kNone) {
    const std::vector<double> d = y.Numbers("distortion_coefficients", 4);
    for (int i = 0; i < 4; ++i) c.k[i] = d[i];
  }
  return info;
}

}  // namespace vif
