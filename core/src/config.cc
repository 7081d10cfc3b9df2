#include "vif/core/config.h"

#include <yaml-cpp/yaml.h>

#include <array>
#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include "vif/io/csv.h"
#include "vif/io/euroc.h"

// Every key is declared once, in the key tables below (ImuKeys() ... ConfigKeys()): its
// YAML name, the field it fills (whose initialiser is the default) and the rule on its
// value. The reader, the validator and the emitter all walk the same tables.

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

/// The import key of a section that can be filled from an EuRoC sensor.yaml first.
constexpr const char* kSensorYaml = "sensor_yaml";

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

std::string Num(double x) { return io::FormatDouble(x); }

/// `path.key`, or `key` at the top level.
std::string Full(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

/// Ceres' own name of a linear solver type (`DENSE_SCHUR`, ...).
std::string ToString(ceres::LinearSolverType type) { return ceres::LinearSolverTypeToString(type); }

/// Walks the YAML tree, fills a Config and collects every problem it meets; remembers
/// the line of every key given, for the validator's problems.
class Reader {
 public:
  Reader(std::string file, fs::path base_dir, std::optional<fs::path> log_dir)
      : file_(std::move(file)), base_dir_(std::move(base_dir)), log_dir_(std::move(log_dir)) {}

  std::vector<ConfigIssue>& issues() { return issues_; }

  /// The line `full` was given on, 0 when it was not.
  int LineOfKey(const std::string& full) const {
    const auto it = lines_.find(full);
    return it == lines_.end() ? 0 : it->second;
  }

  void Issue(const std::string& key, int line, const std::string& why) {
    issues_.push_back({file_, key, line > 0 ? why + " (line " + std::to_string(line) + ")" : why});
  }

  /// imu0's pose in EuRoC's body frame from an imported imu sensor.yaml (identity
  /// without one): the camera import composes cam0's pose with it.
  Eigen::Isometry3d T_Beuroc_I = Eigen::Isometry3d::Identity();

  /// Checks that `node` is a map whose keys are all in `allowed` and unique.
  /// Returns false (after reporting) when it is present but not a map, and when absent.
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
      const std::string full = Full(path, key);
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

  /// Reads the value node `n` of the key `full` into *out (left alone on a problem).
  void Read(const YAML::Node& n, const std::string& full, double* out) {
    if (const auto x = Number(n, full)) *out = *x;
  }

  void Read(const YAML::Node& n, const std::string& full, int* out) {
    if (!n.IsScalar()) {
      Issue(full, LineOf(n), n.IsNull() ? "missing value, expected an integer" : "expected an integer");
      return;
    }
    const auto x = io::ParseInt64(n.Scalar());
    if (!x) {
      Issue(full, LineOf(n), "expected an integer, got '" + n.Scalar() + "'");
    } else if (*x < std::numeric_limits<int>::min() || *x > std::numeric_limits<int>::max()) {
      Issue(full, LineOf(n), "integer out of range");
    } else {
      *out = static_cast<int>(*x);
    }
  }

  void Read(const YAML::Node& n, const std::string& full, uint64_t* out) {
    const std::string s = n.IsScalar() ? std::string(io::Trim(n.Scalar())) : std::string();
    uint64_t x = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
      Issue(full, LineOf(n), "expected a non-negative integer, got '" + s + "'");
      return;
    }
    *out = x;
  }

  void Read(const YAML::Node& n, const std::string& full, bool* out) {
    const std::string s = n.IsScalar() ? n.Scalar() : std::string();
    if (s == "true" || s == "True" || s == "TRUE") {
      *out = true;
    } else if (s == "false" || s == "False" || s == "FALSE") {
      *out = false;
    } else {
      Issue(full, LineOf(n), "expected true or false, got '" + s + "'");
    }
  }

  void Read(const YAML::Node& n, const std::string& full, std::string* out) {
    if (!n.IsScalar()) {
      Issue(full, LineOf(n), "expected a string");
      return;
    }
    *out = n.Scalar();
  }

  /// A path: `$LOG` expands to the log folder (made absolute against the working
  /// directory); other relative paths are relative to the config file's folder.
  void Read(const YAML::Node& n, const std::string& full, fs::path* out) {
    std::string s;
    Read(n, full, &s);
    if (s.empty()) {
      if (n.IsScalar()) Issue(full, LineOf(n), "empty path");
      return;
    }
    for (const std::string token : {"${LOG}", "$LOG"}) {
      for (size_t pos = s.find(token); pos != std::string::npos; pos = s.find(token)) {
        if (!log_dir_) {
          Issue(full, LineOf(n), "'" + s + "' uses $LOG but no log folder was given to the config loader");
          return;
        }
        // A relative log folder is relative to the working directory, as given on the
        // command line, not to the config file's folder.
        s.replace(pos, token.size(), fs::absolute(*log_dir_).lexically_normal().string());
      }
    }
    fs::path p(s);
    if (p.is_relative()) p = fs::absolute(base_dir_ / p);
    *out = p.lexically_normal();
  }

  void Read(const YAML::Node& n, const std::string& full, Eigen::Vector3d* out) {
    if (const auto v = Numbers(n, full, 3)) *out << (*v)[0], (*v)[1], (*v)[2];
  }

  void Read(const YAML::Node& n, const std::string& full, std::array<double, 4>* out) {
    if (const auto v = Numbers(n, full, 4)) std::copy(v->begin(), v->end(), out->begin());
  }

  /// A rotation given as `R_<frames>` (3x3 row-major) or `q_<frames>` (w, x, y, z), never both.
  void Rotation(const YAML::Node& map, const std::string& path, const std::string& r_key, const std::string& q_key,
                Eigen::Quaterniond* out) {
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
              "not a rotation matrix (max |R^T R - I| = " + Num(err) + ", det = " + Num(det) + "; tolerance " +
                  Num(kRotationTolerance) + ")");
        return;
      }
      *out = Eigen::Quaterniond(R).normalized();
    } else if (q.IsDefined()) {
      const std::string full = Full(path, q_key);
      const auto v = Numbers(q, full, 4);
      if (!v) return;
      const Eigen::Quaterniond qq((*v)[0], (*v)[1], (*v)[2], (*v)[3]);
      if (std::abs(qq.norm() - 1.0) > kQuaternionNormTolerance) {
        Issue(full, LineOf(q), "not a unit quaternion (|q| = " + Num(qq.norm()) + ")");
        return;
      }
      *out = Normalised(qq);
    }
  }

 private:
  std::optional<double> Number(const YAML::Node& n, const std::string& full) {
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

  /// Fixed-size list of numbers (a flat list; for 9 numbers also a 3x3 nested list).
  std::optional<std::vector<double>> Numbers(const YAML::Node& n, const std::string& full, size_t count) {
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
      const auto x = Number(item, full);
      if (!x) return std::nullopt;
      out.push_back(*x);
    }
    return out;
  }

  std::string file_;
  fs::path base_dir_;
  std::optional<fs::path> log_dir_;
  std::vector<ConfigIssue> issues_;
  std::map<std::string, int> lines_;
};

/// A rule on one number: a value `ok` refuses is reported as "must <what> (got x)".
/// An empty `ok` accepts every value.
struct Rule {
  std::function<bool(double)> ok;
  std::string what;
};

Rule Positive() {
  return {[](double x) { return std::isfinite(x) && x > 0; }, "be a finite number > 0"};
}

Rule NonNegative() {
  return {[](double x) { return std::isfinite(x) && x >= 0; }, "be a finite number >= 0"};
}

/// A finite number in (0, hi]: `hi` bounds what a sensor, rig or model can plausibly have.
Rule Bounded(double hi) {
  return {[hi](double x) { return std::isfinite(x) && x > 0 && x <= hi; },
          "be a finite number in (0, " + Num(hi) + "]"};
}

Rule AtLeast(double lo) {
  return {[lo](double x) { return std::isfinite(x) && x >= lo; }, "be >= " + Num(lo)};
}

/// A finite number between lo and hi; `ends` is the interval's brackets: "()", "(]", "[)" or "[]".
Rule InRange(double lo, double hi, const std::string& ends) {
  const bool open_lo = ends[0] == '(', open_hi = ends[1] == ')';
  return {[=](double x) { return std::isfinite(x) && (open_lo ? x > lo : x >= lo) && (open_hi ? x < hi : x <= hi); },
          "lie in " + ends.substr(0, 1) + Num(lo) + ", " + Num(hi) + ends.substr(1, 1)};
}

Rule OddAtLeast(int lo) {
  return {[lo](double x) { return x >= lo && std::fmod(x, 2.0) == 1.0; }, "be an odd number >= " + std::to_string(lo)};
}

/// Collects the problems of a config's values: file, key path and why.
class Validator {
 public:
  explicit Validator(std::string file) : file_(std::move(file)) {}
  std::vector<ConfigIssue> issues;

  void Check(bool ok, const std::string& key, const std::string& why) {
    if (!ok) issues.push_back({file_, key, why});
  }

  /// Applies the rule of the key `full` to its value.
  void Apply(const Rule& rule, double x, const std::string& full) {
    Check(!rule.ok || rule.ok(x), full, "must " + rule.what + " (got " + Num(x) + ")");
  }
  void Apply(const Rule& rule, int x, const std::string& full) {
    Check(!rule.ok || rule.ok(x), full, "must " + rule.what + " (got " + std::to_string(x) + ")");
  }
  void Apply(const Rule&, uint64_t, const std::string&) {}
  void Apply(const Rule&, bool, const std::string&) {}
  /// A vector is finite, and every entry passes the rule.
  void Apply(const Rule& rule, const Eigen::Vector3d& v, const std::string& full) {
    if (!v.allFinite()) {
      Check(false, full, "must be finite");
      return;
    }
    bool ok = true;
    for (int i = 0; i < 3; ++i) ok = ok && (!rule.ok || rule.ok(v[i]));
    Check(ok, full,
          "every entry must " + rule.what + " (got [" + Num(v[0]) + ", " + Num(v[1]) + ", " + Num(v[2]) + "])");
  }
  void Apply(const Rule&, const Eigen::Quaterniond& q, const std::string& full) {
    Check(std::abs(q.norm() - 1.0) <= kQuaternionNormTolerance, full,
          "must be a unit quaternion (|q| = " + Num(q.norm()) + ")");
  }
  void Apply(const Rule&, const std::array<double, 4>& v, const std::string& full) {
    bool finite = true;
    for (double x : v) finite = finite && std::isfinite(x);
    Check(finite, full, "must be finite");
  }

 private:
  std::string file_;
};

/// The emitted form of each kind of value: numbers in their shortest round-trip text
/// (which reads back bit-exactly), lists in flow style.
void Put(YAML::Emitter& out, double x) { out << Num(x); }
void Put(YAML::Emitter& out, int x) { out << x; }
void Put(YAML::Emitter& out, uint64_t x) { out << x; }
void Put(YAML::Emitter& out, bool x) { out << x; }
template <typename List>
void PutList(YAML::Emitter& out, const List& v) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < static_cast<int>(v.size()); ++i) out << Num(v[i]);
  out << YAML::EndSeq;
}
void Put(YAML::Emitter& out, const Eigen::Vector3d& v) { PutList(out, v); }
void Put(YAML::Emitter& out, const std::array<double, 4>& v) { PutList(out, v); }
void Put(YAML::Emitter& out, const Eigen::Quaterniond& q) { PutList(out, Eigen::Vector4d(q.w(), q.x(), q.y(), q.z())); }

/// The values an enum key takes (named by ToString), and what they are called in errors.
template <typename E>
struct Choices {
  std::vector<E> values;
  std::string noun = "value";
};

/// The words a string key takes.
struct OneOf {
  std::vector<std::string> words;
};

/// One key of the section struct S: its YAML name, the field of S it fills and the rule
/// its value must keep. The field's initialiser is the key's default. A key is read
/// from, checked and written to the section's map; a map-valued key holds a section of
/// its own (a struct field of S with its key table).
template <typename S>
class Key {
 public:
  /// Reads the key from `map`, the section at `path`, into *s; reports problems to `r`.
  using ReadFn = std::function<void(Reader& r, const YAML::Node& map, const std::string& path, S* s)>;
  /// Writes `name: value` (nothing for a key that is only read).
  using EmitFn = std::function<void(const S& s, YAML::Emitter& out)>;
  /// Reports a value of s that breaks the key's rule; `path` is the section's path.
  using CheckFn = std::function<void(const S& s, const std::string& path, Validator& v)>;
  /// Fills the section from the sensor.yaml `file` before its keys are read; `parent`
  /// is the struct holding the section. \throws InputError for a bad file.
  using ImportFn = std::function<void(Reader& r, const fs::path& file, S* parent)>;

  /// A number, integer, seed, flag, 3-vector or the 4 lens coefficients.
  Key(const std::string& name, double S::*field, Rule rule = {}) { Value(name, field, std::move(rule)); }
  Key(const std::string& name, int S::*field, Rule rule = {}) { Value(name, field, std::move(rule)); }
  Key(const std::string& name, uint64_t S::*field) { Value(name, field, {}); }
  Key(const std::string& name, bool S::*field) { Value(name, field, {}); }
  Key(const std::string& name, Eigen::Vector3d S::*field, Rule each = {}) { Value(name, field, std::move(each)); }
  Key(const std::string& name, std::array<double, 4> S::*field) { Value(name, field, {}); }

  /// A rotation, written as `q_<frames>` (`name`, w x y z); read as that or as the
  /// row-major matrix `R_<frames>`. Always a unit quaternion.
  Key(const std::string& name, Eigen::Quaterniond S::*field) {
    const std::string r_name = "R_" + name.substr(2);
    Name({name, r_name});
    read = [=](Reader& r, const YAML::Node& map, const std::string& path, S* s) {
      r.Rotation(map, path, r_name, name, &(s->*field));
    };
    WriteAndCheck(name, field, {});
  }

  /// A file; written only when set.
  Key(const std::string& name, fs::path S::*field) {
    Name({name});
    read = Reading(name, field);
    emit = [=](const S& s, YAML::Emitter& out) {
      if (!(s.*field).empty()) out << YAML::Key << name << YAML::Value << YAML::DoubleQuoted << (s.*field).string();
    };
  }

  /// A string that is one of `allowed`.
  Key(const std::string& name, std::string S::*field, OneOf allowed) {
    Name({name});
    read = Reading(name, field);
    emit = [=](const S& s, YAML::Emitter& out) {
      out << YAML::Key << name << YAML::Value << YAML::DoubleQuoted << s.*field;
    };
    check = [=](const S& s, const std::string& path, Validator& v) {
      bool ok = false;
      for (const auto& w : allowed.words) ok = ok || w == s.*field;
      v.Check(ok, Full(path, name), "unknown value '" + s.*field + "' (valid: " + Join(allowed.words) + ")");
    };
  }

  /// An enum, spelled as ToString names it.
  template <typename E>
  Key(const std::string& name, E S::*field, Choices<E> choices) {
    std::vector<std::string> valid;
    for (const E e : choices.values) valid.push_back(ToString(e));
    Name({name});
    read = [=](Reader& r, const YAML::Node& map, const std::string& path, S* s) {
      const YAML::Node n = r.Value(map, path, name);
      if (!n.IsDefined()) return;
      std::string word;
      r.Read(n, Full(path, name), &word);
      if (!n.IsScalar()) return;
      for (const E e : choices.values) {
        if (ToString(e) == word) {
          s->*field = e;
          return;
        }
      }
      r.Issue(Full(path, name), LineOf(n), "unknown " + choices.noun + " '" + word + "' (valid: " + Join(valid) + ")");
    };
    emit = [=](const S& s, YAML::Emitter& out) { out << YAML::Key << name << YAML::Value << ToString(s.*field); };
    check = [=](const S& s, const std::string& path, Validator& v) {
      bool ok = false;
      for (const E e : choices.values) ok = ok || e == s.*field;
      v.Check(ok, Full(path, name), "not a valid " + choices.noun + " (valid: " + Join(valid) + ")");
    };
  }

  /// A section: the struct `field` of S, read from the map `name` by `keys`; with an
  /// `import`, the map may also name a sensor.yaml to fill it from first.
  template <typename Sub>
  Key(const std::string& name, Sub S::*field, std::vector<Key<Sub>> keys, ImportFn import = nullptr) {
    names = {name};
    read = [=](Reader& r, const YAML::Node& map, const std::string& path, S* s) {
      const std::string full = Full(path, name);
      const YAML::Node m = r.Value(map, path, name);
      std::vector<std::string> allowed;
      if (import) allowed.push_back(kSensorYaml);
      for (const auto& k : keys) allowed.insert(allowed.end(), k.names.begin(), k.names.end());
      if (!r.Map(m, full, allowed)) return;
      const YAML::Node file_node = import ? r.Value(m, full, kSensorYaml) : YAML::Node(YAML::NodeType::Undefined);
      if (file_node.IsDefined()) {
        fs::path file;
        r.Read(file_node, Full(full, kSensorYaml), &file);
        try {
          if (!file.empty()) import(r, file, s);
        } catch (const InputError& e) {
          r.Issue(Full(full, kSensorYaml), LineOf(file_node), e.what());
        }
      }
      for (const auto& k : keys) k.read(r, m, full, &(s->*field));
    };
    emit = [=](const S& s, YAML::Emitter& out) {
      out << YAML::Key << name << YAML::Value << YAML::BeginMap;
      for (const auto& k : keys) k.emit(s.*field, out);
      out << YAML::EndMap;
    };
    check = [=](const S& s, const std::string& path, Validator& v) {
      for (const auto& k : keys) k.check(s.*field, Full(path, name), v);
    };
    if (import) paths.push_back(Full(name, kSensorYaml));
    for (const auto& k : keys) {
      for (const auto& p : k.paths) paths.push_back(Full(name, p));
    }
  }

  std::vector<std::string> names;  ///< the spellings a file may use; the first is written
  /// The keys a file may give for this one, relative to its section: its spellings, or
  /// for a section every key inside it.
  std::vector<std::string> paths;
  ReadFn read;
  EmitFn emit;
  CheckFn check = [](const S&, const std::string&, Validator&) {};  ///< no rule unless a constructor sets one

 private:
  void Name(std::vector<std::string> spellings) {
    names = spellings;
    paths = std::move(spellings);
  }

  template <typename T>
  static ReadFn Reading(const std::string& name, T S::*field) {
    return [=](Reader& r, const YAML::Node& map, const std::string& path, S* s) {
      const YAML::Node n = r.Value(map, path, name);
      if (n.IsDefined()) r.Read(n, Full(path, name), &(s->*field));
    };
  }

  template <typename T>
  void Value(const std::string& name, T S::*field, Rule rule) {
    Name({name});
    read = Reading(name, field);
    WriteAndCheck(name, field, std::move(rule));
  }

  template <typename T>
  void WriteAndCheck(const std::string& name, T S::*field, Rule rule) {
    emit = [=](const S& s, YAML::Emitter& out) {
      out << YAML::Key << name << YAML::Value;
      Put(out, s.*field);
    };
    check = [=](const S& s, const std::string& path, Validator& v) { v.Apply(rule, s.*field, Full(path, name)); };
  }
};

/// imu.sensor_yaml: rate and noise densities; imu0's pose for the camera import.
void ImportImu(Reader& r, const fs::path& file, Config* c) {
  const ImuSensorInfo info = ReadImuSensorYaml(file);
  c->imu.rate_hz = info.rate_hz;
  c->imu.gyro_noise_density = info.gyro_noise_density;
  c->imu.gyro_random_walk = info.gyro_random_walk;
  c->imu.accel_noise_density = info.accel_noise_density;
  c->imu.accel_random_walk = info.accel_random_walk;
  r.T_Beuroc_I = info.T_B_S;
}

/// camera.sensor_yaml: intrinsics, rate and the pose, moved into the thrust body B
/// with the imu section as read before it.
void ImportCamera(Reader& r, const fs::path& file, Config* c) {
  const CameraSensorInfo info = ReadCameraSensorYaml(file);
  c->camera.intrinsics = info.intrinsics;
  c->camera.rate_hz = info.rate_hz;
  // EuRoC's body is its IMU: T_I_C = T_Beuroc_I^-1 T_Beuroc_C; then into the thrust body B.
  const Eigen::Isometry3d T_I_C = r.T_Beuroc_I.inverse() * info.T_B_S;
  c->camera.q_B_C = (c->imu.q_B_I * Eigen::Quaterniond(T_I_C.linear())).normalized();
  c->camera.p_B_C = c->imu.q_B_I * T_I_C.translation();
}

// The key tables, one per section, in the order ConfigToYaml writes them. A rule that
// relates keys to each other is in CheckRelations.

std::vector<Key<ImuConfig>> ImuKeys() {
  using C = ImuConfig;
  return {
      {"rate_hz", &C::rate_hz, Bounded(kMaxRateHz)},
      {"gyro_noise_density", &C::gyro_noise_density, Bounded(kMaxNoise)},
      {"gyro_random_walk", &C::gyro_random_walk, Bounded(kMaxNoise)},
      {"accel_noise_density", &C::accel_noise_density, Bounded(kMaxNoise)},
      {"accel_random_walk", &C::accel_random_walk, Bounded(kMaxNoise)},
      {"q_B_I", &C::q_B_I},
      {"max_gap_s", &C::max_gap_s, Positive()},
      {"max_bridged_gap_s", &C::max_bridged_gap_s, Positive()},
  };
}

std::vector<Key<CameraIntrinsics>> IntrinsicsKeys() {
  using C = CameraIntrinsics;
  return {
      {"width", &C::width, InRange(1, kMaxImageSidePx, "[]")},
      {"height", &C::height, InRange(1, kMaxImageSidePx, "[]")},
      {"fx", &C::fx, Bounded(kMaxFocalPx)},
      {"fy", &C::fy, Bounded(kMaxFocalPx)},
      {"cx", &C::cx},
      {"cy", &C::cy},
      {"distortion", &C::distortion,
       Choices<Distortion>{{Distortion::kNone, Distortion::kRadTan, Distortion::kEquidistant}, "distortion"}},
      {"coefficients", &C::k},
  };
}

std::vector<Key<CameraConfig>> CameraKeys() {
  using C = CameraConfig;
  return {
      {"intrinsics", &C::intrinsics, IntrinsicsKeys()},
      {"rate_hz", &C::rate_hz, Bounded(kMaxRateHz)},
      {"q_B_C", &C::q_B_C},
      {"p_B_C", &C::p_B_C},
      {"pixel_sigma", &C::pixel_sigma, Bounded(kMaxNoise)},
  };
}

std::vector<Key<ModelConfig>> ModelKeys() {
  using C = ModelConfig;
  return {
      {"kind", &C::kind,
       Choices<ProcessModelKind>{{std::begin(kProcessModelKinds), std::end(kProcessModelKinds)}, "process model"}},
      {"k1", &C::k1, Bounded(kMaxDrag)},
      {"gravity", &C::gravity, Bounded(kMaxGravity)},
      {"drag_accel_density", &C::drag_accel_density, Bounded(kMaxNoise)},
      {"angular_accel_density", &C::angular_accel_density, Bounded(kMaxNoise)},
      {"position_integration_density", &C::position_integration_density, Bounded(kMaxNoise)},
      {"attitude_integration_density", &C::attitude_integration_density, Bounded(kMaxNoise)},
      {"accel_xy_sigma", &C::accel_xy_sigma, Bounded(kMaxNoise)},
      {"constvel_accel_density", &C::constvel_accel_density, Bounded(kMaxNoise)},
  };
}

std::vector<Key<FeatureConfig>> FeatureKeys() {
  using C = FeatureConfig;
  return {
      {"min_tracked", &C::min_tracked, AtLeast(1)},
      {"max_in_state", &C::max_in_state, AtLeast(1)},
      {"max_failed_associations", &C::max_failed_associations, AtLeast(1)},
      {"mean_depth_m", &C::mean_depth_m, Bounded(kMaxDistanceM)},
      {"min_depth_m", &C::min_depth_m, Bounded(kMaxDistanceM)},
      {"linearity_threshold", &C::linearity_threshold, Positive()},
      {"convert_to_euclidean", &C::convert_to_euclidean},
  };
}

std::vector<Key<InitConfig>> InitKeys() {
  using C = InitConfig;
  return {
      {"from_ground_truth", &C::from_ground_truth},
      {"static_window_s", &C::static_window_s, Positive()},
      {"static_max_gyro_std", &C::static_max_gyro_std, Positive()},
      {"static_max_accel_std", &C::static_max_accel_std, Positive()},
      {"standstill_zero_velocity", &C::standstill_zero_velocity},
      {"standstill_window_s", &C::standstill_window_s, Positive()},
      {"standstill_max_accel_change", &C::standstill_max_accel_change, Positive()},
      {"standstill_max_gyro_change", &C::standstill_max_gyro_change, Positive()},
      {"standstill_sigma_v", &C::standstill_sigma_v, Bounded(kMaxNoise)},
      {"sigma_p", &C::sigma_p, Bounded(kMaxNoise)},
      {"sigma_v", &C::sigma_v, Bounded(kMaxNoise)},
      {"sigma_roll_pitch_deg", &C::sigma_roll_pitch_deg, Bounded(kMaxAngleDeg)},
      {"sigma_yaw_deg", &C::sigma_yaw_deg, Bounded(kMaxAngleDeg)},
      {"sigma_w", &C::sigma_w, Bounded(kMaxNoise)},
      {"sigma_bg", &C::sigma_bg, Bounded(kMaxNoise)},
      {"sigma_ba", &C::sigma_ba, Bounded(kMaxNoise)},
  };
}

std::vector<Key<EkfConfig>> EkfKeys() {
  using C = EkfConfig;
  return {
      {"chi2_probability", &C::chi2_probability, InRange(0, 1, "()")},
      {"ransac", &C::ransac},
      {"ransac_iterations", &C::ransac_iterations, AtLeast(1)},
      {"ransac_threshold_px", &C::ransac_threshold_px, Positive()},
      {"seed", &C::seed},
      {"output_imu_rate", &C::output_imu_rate},
  };
}

std::vector<Key<SmootherConfig>> SmootherKeys() {
  using C = SmootherConfig;
  const Choices<ceres::LinearSolverType> solvers{
      {ceres::DENSE_SCHUR, ceres::SPARSE_NORMAL_CHOLESKY, ceres::SPARSE_SCHUR}, "linear solver"};
  return {
      {"window_frames", &C::window_frames, AtLeast(1)},
      {"keyframes", &C::keyframes},
      {"recent_frames", &C::recent_frames, AtLeast(1)},
      {"keyframe_parallax_px", &C::keyframe_parallax_px, Positive()},
      {"keyframe_max_interval_s", &C::keyframe_max_interval_s, Positive()},
      {"startup_frames", &C::startup_frames, AtLeast(0)},
      {"state_stride", &C::state_stride, AtLeast(0)},
      {"linear_solver", &C::linear_solver, solvers},
      {"batch_linear_solver", &C::batch_linear_solver, solvers},
      {"max_iterations", &C::max_iterations, AtLeast(1)},
      {"function_tolerance", &C::function_tolerance, Positive()},
      {"batch_max_iterations", &C::batch_max_iterations, AtLeast(1)},
      {"batch_function_tolerance", &C::batch_function_tolerance, Positive()},
      {"startup_max_iterations", &C::startup_max_iterations, AtLeast(1)},
      {"startup_function_tolerance", &C::startup_function_tolerance, Positive()},
      {"loss", &C::loss, Choices<RobustLoss>{{RobustLoss::kHuber, RobustLoss::kCauchy, RobustLoss::kNone}}},
      {"loss_scale_px", &C::loss_scale_px, Positive()},
      {"imu_gate_probability", &C::imu_gate_probability, InRange(0, 1, "(]")},
      {"vision_gate_probability", &C::vision_gate_probability, InRange(0, 1, "(]")},
      {"keep_lost_features", &C::keep_lost_features},
      {"min_tracked", &C::min_tracked, AtLeast(0)},
      {"max_features", &C::max_features, AtLeast(0)},
      {"batch_join_tracks", &C::batch_join_tracks},
  };
}

std::vector<Key<FrontendConfig>> FrontendKeys() {
  using C = FrontendConfig;
  return {
      {"matcher", &C::matcher, Choices<FrontendMatcher>{{std::begin(kFrontendMatchers), std::end(kFrontendMatchers)}}},
      {"patch_size", &C::patch_size, OddAtLeast(5)},
      {"fast_threshold", &C::fast_threshold, AtLeast(1)},
      {"grid_cols", &C::grid_cols, AtLeast(1)},
      {"grid_rows", &C::grid_rows, AtLeast(1)},
      {"search_sigma", &C::search_sigma, Positive()},
      {"max_search_radius_px", &C::max_search_radius_px, AtLeast(1)},
      {"min_ncc", &C::min_ncc, InRange(0, 1, "()")},
      {"warp_patch", &C::warp_patch},
      {"orb_features", &C::orb_features, AtLeast(1)},
  };
}

std::vector<Key<SimConfig>> SimKeys() {
  using C = SimConfig;
  return {
      {"duration_s", &C::duration_s},
      {"seed", &C::seed},
      {"trajectory", &C::trajectory, OneOf{{"aggressive", "replay"}}},
      {"replay_file", &C::replay_file},
      {"integration_rate_hz", &C::integration_rate_hz, Bounded(kMaxRateHz)},
      {"k1", &C::k1, Bounded(kMaxDrag)},
      {"room_size_m", &C::room_size_m, Positive()},
      {"landmark_density_per_m2", &C::landmark_density_per_m2, Positive()},
      {"pixel_noise_px", &C::pixel_noise_px, NonNegative()},
      {"outlier_fraction", &C::outlier_fraction, InRange(0, 1, "[)")},
      {"vibration_accel_std", &C::vibration_accel_std, NonNegative()},
      {"vibration_gyro_std", &C::vibration_gyro_std, NonNegative()},
      {"initial_gyro_bias", &C::initial_gyro_bias},
      {"initial_accel_bias", &C::initial_accel_bias},
      {"max_landmark_range_m", &C::max_landmark_range_m, Positive()},
  };
}

std::vector<Key<InputLimits>> LimitsKeys() {
  using C = InputLimits;
  return {
      {"max_accel_m_s2", &C::max_accel_m_s2, Positive()},      {"max_gyro_rad_s", &C::max_gyro_rad_s, Positive()},
      {"max_position_m", &C::max_position_m, Positive()},      {"max_speed_m_s", &C::max_speed_m_s, Positive()},
      {"pixel_margin_px", &C::pixel_margin_px, NonNegative()}, {"max_time_jump_s", &C::max_time_jump_s, Positive()},
  };
}

/// The top level: one section per struct of Config. The imu section is read before
/// the camera's, whose sensor.yaml import needs it.
const std::vector<Key<Config>>& ConfigKeys() {
  using C = Config;
  static const std::vector<Key<C>> keys = {
      {"imu", &C::imu, ImuKeys(), ImportImu},
      {"camera", &C::camera, CameraKeys(), ImportCamera},
      {"model", &C::model, ModelKeys()},
      {"features", &C::features, FeatureKeys()},
      {"init", &C::init, InitKeys()},
      {"ekf", &C::ekf, EkfKeys()},
      {"smoother", &C::smoother, SmootherKeys()},
      {"frontend", &C::frontend, FrontendKeys()},
      {"sim", &C::sim, SimKeys()},
      {"limits", &C::limits, LimitsKeys()},
  };
  return keys;
}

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
  for (const Eigen::Vector2d& uv :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(w, 0), Eigen::Vector2d(0, h), Eigen::Vector2d(w, h)}) {
    const Eigen::Vector2d corner((uv.x() - k.cx) / k.fx, (uv.y() - k.cy) / k.fy);
    const double r_corner = corner.norm();
    if (!(r_corner > 0)) continue;
    const Eigen::Vector2d dir = corner / r_corner;
    const std::string where = "on the way to the image corner (" + Num(uv.x()) + ", " + Num(uv.y()) + ") px";
    double previous = 0;
    for (double r = kRelativeStep * r_corner;; r += kRelativeStep * std::max(r, r_corner)) {
      if (r > kMaxRadius) {
        return "the " + ToString(k.distortion) + " distortion never reaches the image corner (" + Num(uv.x()) + ", " +
               Num(uv.y()) + ") px: its pixels have no bearing";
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

/// The rules that relate keys to each other, after every key's own rule.
void CheckRelations(const Config& c, Validator& v) {
  const ImuConfig& imu = c.imu;
  if (imu.rate_hz > 0 && imu.max_gap_s > 0) {
    v.Check(imu.max_gap_s > 1.0 / imu.rate_hz, "imu.max_gap_s",
            "must be larger than the sample period 1/rate_hz = " + Num(1.0 / imu.rate_hz) + " s (got " +
                Num(imu.max_gap_s) + ")");
  }
  v.Check(!(imu.max_bridged_gap_s < imu.max_gap_s), "imu.max_bridged_gap_s",
          "must be >= imu.max_gap_s = " + Num(imu.max_gap_s) + " (got " + Num(imu.max_bridged_gap_s) + ")");
  if (imu.rate_hz > 0) {
    v.Check(!(imu.max_bridged_gap_s * imu.rate_hz > kMaxBridgedSteps), "imu.max_bridged_gap_s",
            "bridging it would take more than " + Num(kMaxBridgedSteps) + " IMU periods (got " +
                Num(imu.max_bridged_gap_s) + " s at " + Num(imu.rate_hz) + " Hz)");
  }

  const CameraIntrinsics& k = c.camera.intrinsics;
  v.Check(std::isfinite(k.cx) && k.cx >= 0 && k.cx <= k.width, "camera.intrinsics.cx",
          "principal point must lie in the image [0, width = " + std::to_string(k.width) + "] (got " + Num(k.cx) + ")");
  v.Check(
      std::isfinite(k.cy) && k.cy >= 0 && k.cy <= k.height, "camera.intrinsics.cy",
      "principal point must lie in the image [0, height = " + std::to_string(k.height) + "] (got " + Num(k.cy) + ")");
  bool finite_k = true;
  for (double x : k.k) finite_k = finite_k && std::isfinite(x);
  if (finite_k && k.width >= 1 && k.height >= 1 && k.fx > 0 && k.fy > 0 && std::isfinite(k.fx) && std::isfinite(k.fy) &&
      std::isfinite(k.cx) && std::isfinite(k.cy)) {
    const std::string why = DistortionProblem(k);
    v.Check(why.empty(), "camera.intrinsics.coefficients", why);
  }

  const FeatureConfig& f = c.features;
  v.Check(f.max_in_state >= f.min_tracked, "features.max_in_state",
          "must be >= features.min_tracked = " + std::to_string(f.min_tracked) + " (got " +
              std::to_string(f.max_in_state) + ")");
  const int max_features = c.smoother.max_features;
  v.Check(max_features <= 0 || max_features >= WindowMinTracked(c), "smoother.max_features",
          "must be 0 (features.max_in_state) or >= the window's min_tracked = " + std::to_string(WindowMinTracked(c)) +
              " (got " + std::to_string(max_features) + ")");
  v.Check(!(f.min_depth_m >= f.mean_depth_m), "features.min_depth_m",
          "must be smaller than features.mean_depth_m = " + Num(f.mean_depth_m) + " (got " + Num(f.min_depth_m) + ")");

  const SimConfig& sim = c.sim;
  // The estimators' static initialisation needs init.static_window_s of log; the upper
  // bound keeps the simulated log in memory.
  v.Check(
      std::isfinite(sim.duration_s) && !(sim.duration_s < c.init.static_window_s) && sim.duration_s <= kMaxSimDurationS,
      "sim.duration_s",
      "must lie in [init.static_window_s = " + Num(c.init.static_window_s) + ", " + Num(kMaxSimDurationS) +
          "] s (got " + Num(sim.duration_s) + ")");
  v.Check(sim.trajectory != "replay" || !sim.replay_file.empty(), "sim.replay_file",
          "sim.trajectory is 'replay' but no replay_file is given");
  v.Check(!(sim.integration_rate_hz < imu.rate_hz), "sim.integration_rate_hz",
          "must be >= imu.rate_hz = " + Num(imu.rate_hz) + " (got " + Num(sim.integration_rate_hz) + ")");

  const InputLimits& l = c.limits;
  v.Check(!(l.max_time_jump_s > 0 && l.max_time_jump_s < imu.max_bridged_gap_s), "limits.max_time_jump_s",
          "must be >= imu.max_bridged_gap_s = " + Num(imu.max_bridged_gap_s) + " (got " + Num(l.max_time_jump_s) + ")");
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
  std::vector<std::string> sections;
  for (const auto& k : ConfigKeys()) sections.push_back(k.names[0]);
  if (r.Map(root, "", sections)) {
    for (const auto& k : ConfigKeys()) k.read(r, root, "", &c);
  }
  for (ConfigIssue issue : ValidateConfig(c, name)) {
    const int line = r.LineOfKey(issue.key);
    if (line > 0) issue.why += " (line " + std::to_string(line) + ")";
    r.issues().push_back(issue);
  }
  if (!r.issues().empty()) throw ConfigError(r.issues());
  return c;
}

}  // namespace

std::string ToString(ProcessModelKind kind) {
  switch (kind) {
    case ProcessModelKind::kDrag:
      return "drag";
    case ProcessModelKind::kStrapdown:
      return "strapdown";
    case ProcessModelKind::kConstVel:
      return "constvel";
  }
  return "drag";
}

ProcessModelKind ParseProcessModelKind(const std::string& name) {
  std::vector<std::string> valid;
  for (const auto k : kProcessModelKinds) {
    if (name == ToString(k)) return k;
    valid.push_back(ToString(k));
  }
  throw InputError("", 0, "unknown process model '" + name + "' (valid: " + Join(valid) + ")");
}

std::string ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
    case RobustLoss::kNone:
      return "none";
  }
  return "huber";
}

std::string ToString(FrontendMatcher matcher) { return matcher == FrontendMatcher::kOrb ? "orb" : "patch"; }

FrontendMatcher ParseFrontendMatcher(const std::string& name) {
  std::vector<std::string> valid;
  for (const auto m : kFrontendMatchers) {
    if (name == ToString(m)) return m;
    valid.push_back(ToString(m));
  }
  throw InputError("", 0, "unknown front-end matcher '" + name + "' (valid: " + Join(valid) + ")");
}

std::vector<std::string> ConfigKeyPaths() {
  std::vector<std::string> paths;
  for (const auto& k : ConfigKeys()) paths.insert(paths.end(), k.paths.begin(), k.paths.end());
  return paths;
}

std::vector<ConfigIssue> ValidateConfig(const Config& c, const std::string& file) {
  Validator v(file);
  for (const auto& k : ConfigKeys()) k.check(c, "", v);
  CheckRelations(c, v);
  return v.issues;
}

int WindowMinTracked(const Config& c) {
  return c.smoother.min_tracked > 0 ? c.smoother.min_tracked : c.features.min_tracked;
}

int WindowMaxFeatures(const Config& c) {
  return c.smoother.max_features > 0 ? c.smoother.max_features : c.features.max_in_state;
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
  YAML::Emitter out;
  out << YAML::BeginMap;
  for (const auto& k : ConfigKeys()) k.emit(c, out);
  out << YAML::EndMap;
  return std::string(kConfigHeaderLine) + "\n" + out.c_str() + "\n";
}

void WriteConfig(const Config& config, const fs::path& file) { io::WriteFileAtomic(file, ConfigToYaml(config)); }

}  // namespace vif
