#include "vif/io/trajectory_io.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <string_view>
#include <vector>

#include "vif/core/error.h"
#include "vif/io/csv.h"

namespace vif {
namespace {

/// A quaternion this close to unit norm is kept bit-exact (not re-normalised).
constexpr double kUnitNormSlack = 1e-15;

constexpr const char* kTumColumns[8] = {"t", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
constexpr const char* kAslColumns[17] = {"timestamp", "px", "py",  "pz",  "qw",  "qx",  "qy",  "qz", "vx",
                                         "vy",        "vz", "bgx", "bgy", "bgz", "bax", "bay", "baz"};

std::string_view Trim(std::string_view s) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitWhitespace(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) out.push_back(s.substr(start, i - start));
  }
  return out;
}

std::vector<std::string_view> SplitCommas(std::string_view s) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t c = s.find(',', start);
    out.push_back(Trim(s.substr(start, c == std::string_view::npos ? s.npos : c - start)));
    if (c == std::string_view::npos) return out;
    start = c + 1;
  }
}

/// Parses a whole field as a double (locale independent; a leading '+' is allowed).
bool ParseDouble(std::string_view field, double* out) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), *out);
  return r.ec == std::errc() && r.ptr == field.data() + field.size();
}

bool ParseInt64(std::string_view field, int64_t* out) {
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return false;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), *out);
  return r.ec == std::errc() && r.ptr == field.data() + field.size();
}

/// Reads the trajectory line by line; throws on the first bad line.
class TrajectoryParser {
 public:
  TrajectoryParser(const std::string& source, std::vector<std::string>* warnings)
      : source_(source), warnings_(warnings) {}

  Trajectory Parse(const std::string& text, TrajectoryFormat* format_out) {
    std::istringstream in(text);
    std::string raw;
    bool format_known = false;
    bool asl = false;
    size_t asl_columns = 0;
    while (std::getline(in, raw)) {
      ++line_;
      const std::string_view line = Trim(raw);
      if (line.empty() || line.front() == '#') continue;
      if (!format_known) {
        format_known = true;
        asl = line.find(',') != std::string_view::npos;
        if (asl) {
          const auto fields = SplitCommas(line);
          double unused;
          if (!ParseDouble(fields.front(), &unused)) continue;  // an un-prefixed header line
        }
      }
      if (asl) {
        ParseAslLine(line, &asl_columns);
      } else {
        ParseTumLine(line);
      }
    }
    if (traj_.poses.empty())
      throw InputError(source_, 0,
                       "no poses found (expected TUM 't x y z qx qy qz qw' lines "
                       "or ASL CSV 'timestamp[ns],px,py,pz,qw,qx,qy,qz[,...]')");
    if (format_out) {
      *format_out =
          !asl ? TrajectoryFormat::kTum : (asl_columns == 8 ? TrajectoryFormat::kAslPose : TrajectoryFormat::kAslState);
    }
    return std::move(traj_);
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const { throw InputError(source_, line_, what); }

  double Number(std::string_view field, size_t column, const char* name) const {
    double v = 0;
    if (!ParseDouble(field, &v))
      Fail("column " + std::to_string(column + 1) + " (" + name + ") is not a number: " + io::QuoteExcerpt(field));
    if (!std::isfinite(v))
      Fail("column " + std::to_string(column + 1) + " (" + name + ") is not finite: " + io::QuoteExcerpt(field));
    return v;
  }

  void ParseTumLine(std::string_view line) {
    const auto f = SplitWhitespace(line);
    if (f.size() != 8)
      Fail("expected 8 whitespace-separated columns (t x y z qx qy qz qw), found " + std::to_string(f.size()));
    double v[8];
    for (size_t k = 0; k < 8; ++k) v[k] = Number(f[k], k, kTumColumns[k]);
    Add(v[0], f[0], Eigen::Vector3d(v[1], v[2], v[3]), Eigen::Quaterniond(v[7], v[4], v[5], v[6]));
  }

  void ParseAslLine(std::string_view line, size_t* columns) {
    const auto f = SplitCommas(line);
    if (*columns == 0) {
      if (f.size() != 8 && f.size() != 17)
        Fail(
            "expected 8 (timestamp[ns],px,py,pz,qw,qx,qy,qz) or 17 (ASL state ground truth) "
            "comma-separated columns, found " +
            std::to_string(f.size()));
      *columns = f.size();
    } else if (f.size() != *columns) {
      Fail("expected " + std::to_string(*columns) +
           " comma-separated columns like the lines "
           "before, found " +
           std::to_string(f.size()));
    }
    int64_t t_ns = 0;
    if (!ParseInt64(f[0], &t_ns)) {
      double unused;
      if (ParseDouble(f[0], &unused))
        Fail("column 1 (timestamp) is not an integer number of nanoseconds: " + io::QuoteExcerpt(f[0]));
      Fail("column 1 (timestamp) is not a number: " + io::QuoteExcerpt(f[0]));
    }
    double v[17];
    for (size_t k = 1; k < f.size(); ++k) v[k] = Number(f[k], k, kAslColumns[k]);
    Add(static_cast<double>(t_ns) * 1e-9, f[0], Eigen::Vector3d(v[1], v[2], v[3]),
        Eigen::Quaterniond(v[4], v[5], v[6], v[7]));
  }

  void Add(double t_s, std::string_view t_text, const Eigen::Vector3d& p, Eigen::Quaterniond q) {
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) < kQuaternionNormTolerance)) {
      std::ostringstream os;
      os << "quaternion norm " << norm << " is not 1 (tolerance " << kQuaternionNormTolerance << ")";
      Fail(os.str());
    }
    if (std::abs(norm - 1.0) > kUnitNormSlack) q.coeffs() /= norm;
    if (!traj_.poses.empty() && t_s == traj_.poses.back().t_s) {
      if (warnings_)
        warnings_->push_back(InputError::Format(source_, line_,
                                                "timestamp " + std::string(t_text) + " repeats line " +
                                                    std::to_string(last_line_) +
                                                    "; this pose is ignored, the first one is kept"));
      return;
    }
    if (!traj_.poses.empty() && !(t_s > traj_.poses.back().t_s))
      Fail("timestamp " + std::string(t_text) + " is before the previous one (" + last_t_text_ + " on line " +
           std::to_string(last_line_) + ")");
    last_t_text_ = std::string(t_text);
    last_line_ = line_;
    TrajectoryPose pose;
    pose.t_s = t_s;
    pose.p = p;
    pose.q = q;
    traj_.poses.push_back(pose);
  }

  const std::string& source_;
  std::vector<std::string>* warnings_;
  int line_ = 0;
  Trajectory traj_;
  std::string last_t_text_;
  int last_line_ = 0;
};

}  // namespace

std::string ToString(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "tum";
    case TrajectoryFormat::kAslPose:
      return "asl-pose";
    case TrajectoryFormat::kAslState:
      return "asl-state";
  }
  return "unknown";
}

Trajectory ParseTrajectory(const std::string& text, const std::string& source_name, TrajectoryFormat* format,
                           std::vector<std::string>* warnings) {
  return TrajectoryParser(source_name, warnings).Parse(text, format);
}

Trajectory ReadTrajectory(const std::filesystem::path& path, TrajectoryFormat* format,
                          std::vector<std::string>* warnings) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path.string(), 0, "is a folder, expected a trajectory file");
  return ParseTrajectory(io::ReadTextFile(path), path.string(), format, warnings);
}

std::string FormatTrajectoryTum(const Trajectory& traj) {
  std::string out = "# timestamp tx ty tz qx qy qz qw\n";
  for (size_t i = 0; i < traj.poses.size(); ++i) {
    const TrajectoryPose& pose = traj.poses[i];
    const double v[8] = {pose.t_s, pose.p.x(), pose.p.y(), pose.p.z(), pose.q.x(), pose.q.y(), pose.q.z(), pose.q.w()};
    for (double x : v)
      if (!std::isfinite(x)) throw InputError("trajectory pose " + std::to_string(i) + " has a non-finite value");
    if (i > 0 && !(pose.t_s > traj.poses[i - 1].t_s))
      throw InputError("trajectory pose " + std::to_string(i) + " is not after the previous one");
    for (int k = 0; k < 8; ++k) {
      if (k > 0) out.push_back(' ');
      out += io::FormatDouble(v[k]);
    }
    out.push_back('\n');
  }
  return out;
}

void WriteTrajectoryTum(const Trajectory& traj, const std::filesystem::path& path) {
  io::WriteFileAtomic(path, FormatTrajectoryTum(traj));
}

}  // namespace vif
