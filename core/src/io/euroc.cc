// ASL/EuRoC csv readers and writers.
#include "vif/io/euroc.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "vif/core/error.h"
#include "vif/io/csv.h"

namespace vif {
namespace {

namespace fs = std::filesystem;

/// The kind of one csv column.
enum class Column { kStamp, kInt, kDouble, kString };

/// The columns of one csv file: kinds and short names for messages.
struct TableSpec {
  std::vector<Column> kinds;
  std::vector<std::string> names;
};

/// One parsed data row.
struct Record {
  int line = 0;
  io::ParsedStamp stamp;
  std::string stamp_text;
  std::vector<int64_t> ints;
  std::vector<double> numbers;
  std::string text;
};

/// Why a row did not parse. `junk` rows (wrong column count, unparsable fields) may form
/// an ignorable trailer; the others (well-formed but invalid values) are always errors.
struct RowProblem {
  bool junk = true;
  std::string why;
};

std::string Quote(std::string_view s) { return io::QuoteExcerpt(s); }

std::optional<RowProblem> ParseRow(const TableSpec& spec, std::string_view line, Record* r) {
  const std::vector<std::string_view> f = io::Split(line);
  if (f.size() != spec.kinds.size()) {
    return RowProblem{true,
                      "has " + std::to_string(f.size()) + " columns, expected " + std::to_string(spec.kinds.size())};
  }
  for (size_t i = 0; i < f.size(); ++i) {
    const std::string col = "column " + std::to_string(i + 1) + " (" + spec.names[i] + ")";
    switch (spec.kinds[i]) {
      case Column::kStamp: {
        std::string why;
        const auto s = io::ParseStampNs(f[i], &why);
        if (!s) return RowProblem{true, col + ": " + why};
        r->stamp = *s;
        r->stamp_text = std::string(f[i]);
        break;
      }
      case Column::kInt: {
        const auto x = io::ParseInt64(f[i]);
        if (!x) return RowProblem{true, col + ": expected an integer, got " + Quote(f[i])};
        r->ints.push_back(*x);
        break;
      }
      case Column::kDouble: {
        const auto x = io::ParseDouble(f[i]);
        if (!x) return RowProblem{true, col + ": expected a number, got " + Quote(f[i])};
        if (!std::isfinite(*x)) return RowProblem{false, col + ": value is not finite (" + Quote(f[i]) + ")"};
        r->numbers.push_back(*x);
        break;
      }
      case Column::kString:
        if (f[i].empty()) return RowProblem{true, col + ": empty"};
        r->text = std::string(f[i]);
        break;
    }
  }
  return std::nullopt;
}

bool IsBlankLine(std::string_view s) { return io::Trim(s).empty(); }

/// Reads a csv with a '#' header and rows of `spec`. A run of unparsable lines that
/// reaches the end of the file is a trailer: ignored with a warning. Any other bad line
/// is an InputError naming its line.
std::vector<Record> ReadTable(const fs::path& file, const TableSpec& spec, std::vector<std::string>* warnings) {
  const std::string name = file.string();
  const std::string text = io::ReadTextFile(file);
  std::vector<std::string_view> lines;
  const size_t bom = text.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;  // a UTF-8 byte order mark
  for (size_t start = bom; start < text.size();) {
    size_t eol = text.find('\n', start);
    if (eol == std::string::npos) eol = text.size();
    lines.push_back(std::string_view(text).substr(start, eol - start));
    start = eol + 1;
  }
  if (lines.empty() || IsBlankLine(lines[0])) {
    throw InputError(name, 1,
                     "missing header: expected a first line starting with '#' and " +
                         std::to_string(spec.kinds.size()) + " columns");
  }
  const std::string_view header = io::Trim(lines[0]);
  if (header.front() != '#') {
    throw InputError(name, 1, "missing header: expected a first line starting with '#', got " + Quote(header));
  }
  const size_t header_columns = io::Split(header.substr(1)).size();
  if (header_columns != spec.kinds.size()) {
    throw InputError(
        name, 1,
        "header has " + std::to_string(header_columns) + " columns, expected " + std::to_string(spec.kinds.size()));
  }
  std::vector<Record> rows;
  for (size_t i = 1; i < lines.size(); ++i) {
    if (IsBlankLine(lines[i])) continue;
    Record r;
    r.line = static_cast<int>(i + 1);
    const auto problem = ParseRow(spec, lines[i], &r);
    if (!problem) {
      rows.push_back(std::move(r));
      continue;
    }
    const std::string first_why = Quote(io::Trim(lines[i])) + ": " + problem->why;
    if (!problem->junk) throw InputError(name, r.line, first_why);
    // A trailer follows data: a file whose first data line already fails has no data.
    if (rows.empty()) throw InputError(name, r.line, first_why + " (the first data row)");
    // Is this the start of a junk trailer, or a bad row among good ones?
    size_t junk_lines = 0;
    for (size_t j = i; j < lines.size(); ++j) {
      if (IsBlankLine(lines[j])) continue;
      Record probe;
      const auto later = ParseRow(spec, lines[j], &probe);
      if (!later) {
        throw InputError(name, r.line, first_why + " (and a valid row follows on line " + std::to_string(j + 1) + ")");
      }
      ++junk_lines;
    }
    if (warnings) {
      warnings->push_back(InputError::Format(name, r.line,
                                             "the file ends with " + std::to_string(junk_lines) +
                                                 " line(s) that are not data rows, from here to the "
                                                 "end (first: " +
                                                 first_why + "); they were ignored, the " +
                                                 std::to_string(rows.size()) + " rows before line " +
                                                 std::to_string(r.line) + " were read"));
    }
    break;
  }
  return rows;
}

/// Checks stamp order. `strict`: stamps must increase; otherwise they may repeat. A
/// forward step longer than `max_jump_s` is an error. Warns once about floating-point
/// stamps that lost precision.
void CheckStamps(const std::string& name, const std::vector<Record>& rows, bool strict, double max_jump_s,
                 std::vector<std::string>* warnings) {
  const Record* first_lossy = nullptr;
  size_t lossy = 0;
  int64_t worst_resolution = 1;
  for (size_t i = 0; i < rows.size(); ++i) {
    const Record& r = rows[i];
    if (r.stamp.resolution_ns > 1) {
      if (!first_lossy) first_lossy = &r;
      ++lossy;
      worst_resolution = std::max(worst_resolution, r.stamp.resolution_ns);
    }
    if (i == 0) continue;
    const Record& prev = rows[i - 1];
    // Unsigned: the difference of two int64 stamps may not fit an int64.
    const double step_s =
        r.stamp.t_ns > prev.stamp.t_ns
            ? static_cast<double>(static_cast<uint64_t>(r.stamp.t_ns) - static_cast<uint64_t>(prev.stamp.t_ns)) / 1e9
            : 0.0;
    if (step_s > max_jump_s) {
      throw InputError(name, r.line,
                       "timestamp jumps " + io::FormatDouble(step_s) + " s forward from line " +
                           std::to_string(prev.line) + " (limits.max_time_jump_s " + io::FormatDouble(max_jump_s) +
                           "): not a plausible recording");
    }
    const bool bad = strict ? r.stamp.t_ns <= prev.stamp.t_ns : r.stamp.t_ns < prev.stamp.t_ns;
    if (!bad) continue;
    std::string why = r.stamp.t_ns == prev.stamp.t_ns
                          ? "duplicate timestamp " + std::to_string(r.stamp.t_ns) + " ns (same as line " +
                                std::to_string(prev.line) + ")"
                          : "timestamp " + std::to_string(r.stamp.t_ns) + " ns is earlier than " +
                                std::to_string(prev.stamp.t_ns) + " ns on line " + std::to_string(prev.line);
    why += strict ? "; timestamps must strictly increase" : "; timestamps must not decrease";
    if (r.stamp.resolution_ns > 1 || prev.stamp.resolution_ns > 1) {
      why += " (they are written in floating-point notation, " + Quote(prev.stamp_text) + " and " +
             Quote(r.stamp_text) + ", which keeps only " +
             std::to_string(std::max(r.stamp.resolution_ns, prev.stamp.resolution_ns)) +
             " ns resolution: the original stamps were lost)";
    }
    throw InputError(name, r.line, why);
  }
  if (first_lossy && warnings) {
    warnings->push_back(
        InputError::Format(name, first_lossy->line,
                           "timestamps written in floating-point notation (first: " + Quote(first_lossy->stamp_text) +
                               "), " + std::to_string(lossy) + " of " + std::to_string(rows.size()) +
                               " rows; they are only accurate to " + std::to_string(worst_resolution) + " ns"));
  }
}

/// Refuses a vector whose norm exceeds `limit` (a plausibility limit of `key`).
void CheckMagnitude(const std::string& name, int line, const std::string& what, const Eigen::Vector3d& v, double limit,
                    const std::string& key) {
  if (!(v.norm() > limit)) return;
  throw InputError(name, line,
                   what + " [" + io::FormatDouble(v.x()) + ", " + io::FormatDouble(v.y()) + ", " +
                       io::FormatDouble(v.z()) + "] has norm " + io::FormatDouble(v.norm()) + ", beyond " + key +
                       " = " + io::FormatDouble(limit) + ": not a plausible value");
}

/// Feature frames with the line of each frame's first row.
struct FeatureRows {
  std::vector<FeatureFrame> frames;
  std::vector<int> first_lines;
};

constexpr size_t kMaxGapWarnings = 10;

void WarnImuGaps(const std::string& name, const std::vector<Record>& rows, double max_gap_s,
                 std::vector<std::string>* warnings) {
  if (!warnings) return;
  size_t gaps = 0;
  double largest_s = 0;
  int largest_line = 0;
  for (size_t i = 1; i < rows.size(); ++i) {
    const double dt_s = 1e-9 * static_cast<double>(rows[i].stamp.t_ns - rows[i - 1].stamp.t_ns);
    if (!(dt_s > max_gap_s)) continue;
    ++gaps;
    if (dt_s > largest_s) {
      largest_s = dt_s;
      largest_line = rows[i].line;
    }
    if (gaps <= kMaxGapWarnings) {
      warnings->push_back(InputError::Format(name, rows[i].line,
                                             "IMU gap of " + io::FormatDouble(dt_s) + " s since line " +
                                                 std::to_string(rows[i - 1].line) + " (max_gap_s " +
                                                 io::FormatDouble(max_gap_s) + ")"));
    }
  }
  if (gaps > kMaxGapWarnings) {
    warnings->push_back(InputError::Format(name, 0,
                                           std::to_string(gaps) + " IMU gaps in total (only the first " +
                                               std::to_string(kMaxGapWarnings) + " listed); the largest, " +
                                               io::FormatDouble(largest_s) + " s, ends on line " +
                                               std::to_string(largest_line)));
  }
}

TableSpec Spec(std::vector<Column> kinds, std::vector<std::string> names) {
  return {std::move(kinds), std::move(names)};
}

const TableSpec& ImuSpec() {
  static const TableSpec s = Spec({Column::kStamp, Column::kDouble, Column::kDouble, Column::kDouble, Column::kDouble,
                                   Column::kDouble, Column::kDouble},
                                  {"timestamp", "w_x", "w_y", "w_z", "a_x", "a_y", "a_z"});
  return s;
}

const TableSpec& ImageSpec() {
  static const TableSpec s = Spec({Column::kStamp, Column::kString}, {"timestamp", "filename"});
  return s;
}

const TableSpec& FeatureSpec() {
  static const TableSpec s =
      Spec({Column::kStamp, Column::kInt, Column::kDouble, Column::kDouble}, {"timestamp", "feature_id", "u", "v"});
  return s;
}

const TableSpec& GroundTruthSpec() {
  static const TableSpec s = [] {
    TableSpec t;
    t.kinds.assign(17, Column::kDouble);
    t.kinds[0] = Column::kStamp;
    t.names = {"timestamp", "p_x", "p_y",  "p_z",  "q_w",  "q_x",  "q_y",  "q_z", "v_x",
               "v_y",       "v_z", "bg_x", "bg_y", "bg_z", "ba_x", "ba_y", "ba_z"};
    return t;
  }();
  return s;
}

const TableSpec& LandmarkSpec() {
  static const TableSpec s =
      Spec({Column::kInt, Column::kDouble, Column::kDouble, Column::kDouble}, {"id", "x", "y", "z"});
  return s;
}

// Header lines written by WriteFlightLog (ASL naming).
constexpr const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
constexpr const char* kImageHeader = "#timestamp [ns],filename\n";
constexpr const char* kFeatureHeader = "#timestamp [ns],feature_id,u [px],v [px]\n";
constexpr const char* kGroundTruthHeader =
    "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z [],"
    "v_RS_R_x [m s^-1],v_RS_R_y [m s^-1],v_RS_R_z [m s^-1],b_w_RS_S_x [rad s^-1],b_w_RS_S_y [rad s^-1],"
    "b_w_RS_S_z [rad s^-1],b_a_RS_S_x [m s^-2],b_a_RS_S_y [m s^-2],b_a_RS_S_z [m s^-2]\n";
constexpr const char* kLandmarkHeader = "#id,x [m],y [m],z [m]\n";

void Append(std::string* s, double x) {
  s->push_back(',');
  *s += io::FormatDouble(x);
}

void Append(std::string* s, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) Append(s, v[i]);
}

/// Unit quaternions are kept bit-exact; others (within 1e-3 of unit) are normalised.
Eigen::Quaterniond NormalisedIfNeeded(const Eigen::Quaterniond& q) {
  if (std::abs(q.squaredNorm() - 1.0) <= 8 * std::numeric_limits<double>::epsilon()) return q;
  return q.normalized();
}

}  // namespace

std::vector<ImuSample> ReadImuCsv(const fs::path& file, double max_gap_s, std::vector<std::string>* warnings,
                                  const InputLimits& limits) {
  const std::vector<Record> rows = ReadTable(file, ImuSpec(), warnings);
  if (rows.empty()) throw InputError(file.string(), 0, "no IMU samples");
  CheckStamps(file.string(), rows, true, limits.max_time_jump_s, warnings);
  std::vector<ImuSample> out(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& n = rows[i].numbers;
    out[i].t_ns = rows[i].stamp.t_ns;
    out[i].w_I << n[0], n[1], n[2];
    out[i].a_I << n[3], n[4], n[5];
    CheckMagnitude(file.string(), rows[i].line, "angular rate (w_x, w_y, w_z)", out[i].w_I, limits.max_gyro_rad_s,
                   "limits.max_gyro_rad_s");
    CheckMagnitude(file.string(), rows[i].line, "specific force (a_x, a_y, a_z)", out[i].a_I, limits.max_accel_m_s2,
                   "limits.max_accel_m_s2");
  }
  WarnImuGaps(file.string(), rows, max_gap_s, warnings);
  return out;
}

std::vector<ImageStamp> ReadImageCsv(const fs::path& file, std::vector<std::string>* warnings,
                                     const InputLimits& limits) {
  const std::vector<Record> rows = ReadTable(file, ImageSpec(), warnings);
  CheckStamps(file.string(), rows, true, limits.max_time_jump_s, warnings);
  std::vector<ImageStamp> out(rows.size());
  const fs::path data_dir = file.parent_path() / "data";
  size_t missing = 0;
  int first_missing_line = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    out[i].t_ns = rows[i].stamp.t_ns;
    out[i].file = rows[i].text;
    std::error_code ec;
    if (!fs::exists(data_dir / out[i].file, ec)) {
      if (missing++ == 0) first_missing_line = rows[i].line;
    }
  }
  // Without a data/ folder at all the list is stamps only (what `vif simulate` writes
  // without --images): nothing to warn about until someone wants the pixels.
  std::error_code dir_ec;
  if (missing > 0 && warnings && fs::is_directory(data_dir, dir_ec)) {
    warnings->push_back(InputError::Format(file.string(), first_missing_line,
                                           std::to_string(missing) + " of " + std::to_string(rows.size()) +
                                               " image files are missing under " + data_dir.string() +
                                               " (first listed here)"));
  }
  return out;
}

namespace {

FeatureRows ReadFeatureRows(const fs::path& file, std::vector<std::string>* warnings, const InputLimits& limits,
                            int width, int height) {
  const std::vector<Record> rows = ReadTable(file, FeatureSpec(), warnings);
  CheckStamps(file.string(), rows, false, limits.max_time_jump_s, warnings);
  FeatureRows result;
  std::vector<FeatureFrame>& out = result.frames;
  std::map<int64_t, int> ids_in_frame;  // feature id -> line, within the current frame
  const double m = limits.pixel_margin_px;
  for (const Record& r : rows) {
    if (out.empty() || out.back().t_ns != r.stamp.t_ns) {
      out.push_back({r.stamp.t_ns, {}});
      result.first_lines.push_back(r.line);
      ids_in_frame.clear();
    }
    const double u = r.numbers[0], v = r.numbers[1];
    if (width > 0 && height > 0 && !(u >= -m && u <= width + m && v >= -m && v <= height + m)) {
      throw InputError(file.string(), r.line,
                       "pixel (" + io::FormatDouble(u) + ", " + io::FormatDouble(v) + ") lies more than " +
                           "limits.pixel_margin_px = " + io::FormatDouble(m) + " px outside the " +
                           std::to_string(width) + " x " + std::to_string(height) +
                           " image of the config's camera.intrinsics");
    }
    const int64_t id = r.ints[0];
    const auto seen = ids_in_frame.find(id);
    if (seen != ids_in_frame.end()) {
      throw InputError(file.string(), r.line,
                       "feature id " + std::to_string(id) + " appears twice at timestamp " +
                           std::to_string(r.stamp.t_ns) + " (also on line " + std::to_string(seen->second) + ")");
    }
    ids_in_frame[id] = r.line;
    out.back().observations.push_back({id, Eigen::Vector2d(u, v)});
  }
  return result;
}

}  // namespace

std::vector<FeatureFrame> ReadFeatureCsv(const fs::path& file, std::vector<std::string>* warnings,
                                         const InputLimits& limits, int width, int height) {
  return ReadFeatureRows(file, warnings, limits, width, height).frames;
}

std::vector<GroundTruthState> ReadGroundTruthCsv(const fs::path& file, std::vector<std::string>* warnings,
                                                 const InputLimits& limits) {
  const std::vector<Record> rows = ReadTable(file, GroundTruthSpec(), warnings);
  CheckStamps(file.string(), rows, true, limits.max_time_jump_s, warnings);
  std::vector<GroundTruthState> out(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& n = rows[i].numbers;
    GroundTruthState& s = out[i];
    s.t_ns = rows[i].stamp.t_ns;
    s.p_W_I << n[0], n[1], n[2];
    CheckMagnitude(file.string(), rows[i].line, "position (p_x, p_y, p_z)", s.p_W_I, limits.max_position_m,
                   "limits.max_position_m");
    const Eigen::Quaterniond q(n[3], n[4], n[5], n[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw InputError(file.string(), rows[i].line,
                       "quaternion (w, x, y, z) is not unit: |q| = " + io::FormatDouble(q.norm()));
    }
    s.q_W_I = NormalisedIfNeeded(q);
    s.v_W << n[7], n[8], n[9];
    CheckMagnitude(file.string(), rows[i].line, "velocity (v_x, v_y, v_z)", s.v_W, limits.max_speed_m_s,
                   "limits.max_speed_m_s");
    s.b_g << n[10], n[11], n[12];
    s.b_a << n[13], n[14], n[15];
  }
  return out;
}

std::vector<Landmark> ReadLandmarkCsv(const fs::path& file, std::vector<std::string>* warnings) {
  const std::vector<Record> rows = ReadTable(file, LandmarkSpec(), warnings);
  std::vector<Landmark> out(rows.size());
  std::map<int64_t, int> lines_by_id;
  for (size_t i = 0; i < rows.size(); ++i) {
    const int64_t id = rows[i].ints[0];
    const auto seen = lines_by_id.find(id);
    if (seen != lines_by_id.end()) {
      throw InputError(
          file.string(), rows[i].line,
          "duplicate landmark id " + std::to_string(id) + " (also on line " + std::to_string(seen->second) + ")");
    }
    lines_by_id[id] = rows[i].line;
    out[i].id = id;
    out[i].p_W << rows[i].numbers[0], rows[i].numbers[1], rows[i].numbers[2];
  }
  return out;
}

FlightLog ReadFlightLog(const fs::path& root, const LogReadOptions& options) {
  std::error_code ec;
  const fs::path mav0 = root / "mav0";
  if (!fs::is_directory(mav0, ec)) throw InputError(root.string(), 0, "not a flight log: no mav0/ folder");
  FlightLog log;
  log.root = root;
  const fs::path imu = mav0 / "imu0" / "data.csv";
  const InputLimits& limits = options.limits;
  if (fs::exists(imu, ec)) {
    log.imu = ReadImuCsv(imu, options.max_imu_gap_s, &log.warnings, limits);
  } else if (options.require_imu) {
    throw InputError(imu.string(), 0, "file not found (the IMU log is required)");
  }
  const fs::path cam = mav0 / "cam0" / "data.csv";
  if (fs::exists(cam, ec)) log.images = ReadImageCsv(cam, &log.warnings, limits);
  const fs::path features = mav0 / "features0" / "data.csv";
  if (fs::exists(features, ec)) {
    const FeatureRows rows =
        ReadFeatureRows(features, &log.warnings, limits, options.image_width, options.image_height);
    log.features = rows.frames;
    // With cam0 present the runner takes its frames from cam0: features at other stamps
    // are never used.
    if (!log.images.empty()) {
      size_t unmatched = 0;
      int first_line = 0;
      size_t k = 0;
      for (size_t f = 0; f < log.features.size(); ++f) {
        const int64_t t = log.features[f].t_ns;
        while (k < log.images.size() && log.images[k].t_ns < t) ++k;
        if (k < log.images.size() && log.images[k].t_ns == t) continue;
        if (unmatched++ == 0) first_line = rows.first_lines[f];
      }
      if (unmatched > 0) {
        log.warnings.push_back(InputError::Format(
            features.string(), first_line,
            std::to_string(unmatched) + " of " + std::to_string(log.features.size()) +
                " feature stamps have no image in " + cam.string() + " (first here); their features are not used"));
      }
    }
  }
  const fs::path gt = mav0 / "state_groundtruth_estimate0" / "data.csv";
  if (fs::exists(gt, ec)) log.ground_truth = ReadGroundTruthCsv(gt, &log.warnings, limits);
  const fs::path landmarks = mav0 / "landmarks0" / "data.csv";
  if (fs::exists(landmarks, ec)) log.landmarks = ReadLandmarkCsv(landmarks, &log.warnings);
  return log;
}

LogReadOptions LogReadOptionsFor(const Config& config) {
  LogReadOptions o;
  o.max_imu_gap_s = config.imu.max_gap_s;
  o.limits = config.limits;
  o.image_width = config.camera.intrinsics.width;
  o.image_height = config.camera.intrinsics.height;
  return o;
}

void WriteFlightLog(const FlightLog& log, const fs::path& root) {
  const fs::path mav0 = root / "mav0";
  // Each stream's folder is made when its file is written (`root` may be new).
  const auto write = [](const fs::path& file, const std::string& text) {
    std::error_code ec;
    fs::create_directories(file.parent_path(), ec);
    if (ec) throw InputError(file.string(), 0, "cannot create folder: " + ec.message());
    io::WriteFileAtomic(file, text);
  };
  std::string s = kImuHeader;
  for (const ImuSample& m : log.imu) {
    s += std::to_string(m.t_ns);
    Append(&s, m.w_I);
    Append(&s, m.a_I);
    s += '\n';
  }
  write(mav0 / "imu0" / "data.csv", s);

  // Streams that are empty in `log` have their files removed, so that the folder
  // reads back as `log` even when it held an older log.
  const auto write_or_remove = [&](const fs::path& file, bool present, const std::string& text) {
    if (present) {
      write(file, text);
    } else {
      std::error_code ec;
      fs::remove(file, ec);
    }
  };

  s = kImageHeader;
  for (const ImageStamp& im : log.images) {
    if (im.file.empty() || im.file.find_first_of(",\n\r") != std::string::npos) {
      throw InputError((mav0 / "cam0" / "data.csv").string(), 0,
                       "cannot write image file name " + Quote(im.file) + " (empty, or has a comma or newline)");
    }
    s += std::to_string(im.t_ns) + "," + im.file + "\n";
  }
  write_or_remove(mav0 / "cam0" / "data.csv", !log.images.empty(), s);

  s = kFeatureHeader;
  for (const FeatureFrame& f : log.features) {
    for (const FeatureObservation& o : f.observations) {
      s += std::to_string(f.t_ns) + "," + std::to_string(o.id);
      Append(&s, o.uv.x());
      Append(&s, o.uv.y());
      s += '\n';
    }
  }
  write_or_remove(mav0 / "features0" / "data.csv", !log.features.empty(), s);

  s = kGroundTruthHeader;
  for (const GroundTruthState& g : log.ground_truth) {
    s += std::to_string(g.t_ns);
    Append(&s, g.p_W_I);
    Append(&s, g.q_W_I.w());
    Append(&s, g.q_W_I.x());
    Append(&s, g.q_W_I.y());
    Append(&s, g.q_W_I.z());
    Append(&s, g.v_W);
    Append(&s, g.b_g);
    Append(&s, g.b_a);
    s += '\n';
  }
  write_or_remove(mav0 / "state_groundtruth_estimate0" / "data.csv", !log.ground_truth.empty(), s);

  s = kLandmarkHeader;
  for (const Landmark& l : log.landmarks) {
    s += std::to_string(l.id);
    Append(&s, l.p_W);
    s += '\n';
  }
  write_or_remove(mav0 / "landmarks0" / "data.csv", !log.landmarks.empty(), s);
}

}  // namespace vif
