#pragma once
/// \file
/// Reading and writing pose trajectories (ground truth and estimates).
///
/// Two layouts are read, told apart by the first data line (commas => ASL):
/// - TUM: `t x y z qx qy qz qw` per line, whitespace separated, time in
///   seconds, quaternion Hamilton `x y z w` (q rotates the tracked frame into W);
///   lines starting with '#' are comments.
/// - ASL CSV (EuRoC): `timestamp [ns], p x y z, q w x y z` (8 columns, pose
///   only) or the 17-column state ground truth (`..., v xyz, b_g xyz, b_a xyz`);
///   the header line (any text, '#'-prefixed or not) is skipped; the extra
///   columns are checked to be numbers and then ignored. Time is integer ns.
///
/// Every data line is validated; the first problem throws
/// vif::InputError(file, line, what): wrong column count, a field that is not a
/// number or not finite, a quaternion whose norm is off by kQuaternionNormTolerance
/// or more, a timestamp before the previous one, or a file without poses.
/// Quaternions closer to unit norm than that are normalised silently (left
/// bit-exact when already unit to 1e-15, so a write/read round trip is exact).
/// A line repeating the previous timestamp exactly is dropped with a warning,
/// keeping the first pose (the TUM fr2/desk ground truth has one such line; evo
/// also uses the first pose of equal stamps), so a Trajectory's stamps are
/// always strictly increasing. Readers leave Trajectory::covariances empty.

#include <filesystem>
#include <string>
#include <vector>

#include "vif/io/log_types.h"

namespace vif {

/// File layouts understood by ReadTrajectory.
enum class TrajectoryFormat {
  kTum,       ///< `t[s] x y z qx qy qz qw`
  kAslPose,   ///< `t[ns],px,py,pz,qw,qx,qy,qz`
  kAslState,  ///< ASL state ground truth, 17 columns
};

/// "tum", "asl-pose" or "asl-state".
std::string ToString(TrajectoryFormat format);

/// A quaternion is accepted (and normalised) when \f$ |\,\|q\| - 1\,| < \f$ this.
inline constexpr double kQuaternionNormTolerance = 1e-3;

/// Reads a TUM or ASL trajectory file (format auto-detected, see the file
/// comment). `format`, if given, receives the detected layout; `warnings`, if
/// given, receives one "file:line: ..." text per line accepted with a change
/// (dropped duplicate stamps). Times become seconds (ASL: ns * 1e-9).
/// Throws vif::InputError naming file and line.
Trajectory ReadTrajectory(const std::filesystem::path& path, TrajectoryFormat* format = nullptr,
                          std::vector<std::string>* warnings = nullptr);

/// ReadTrajectory on text already in memory; `source_name` is used in messages.
Trajectory ParseTrajectory(const std::string& text, const std::string& source_name, TrajectoryFormat* format = nullptr,
                           std::vector<std::string>* warnings = nullptr);

/// The TUM text of `traj`: a '#' header line, then one line per pose with every
/// number in its shortest exactly-round-tripping form. Throws
/// InputError on a non-finite value or non-increasing time.
std::string FormatTrajectoryTum(const Trajectory& traj);

/// Writes FormatTrajectoryTum(traj) to `path` atomically (temp file + rename),
/// so an existing file is never left half-written. Covariances are not written.
/// Throws vif::InputError(path, 0, why) when the file cannot be written.
void WriteTrajectoryTum(const Trajectory& traj, const std::filesystem::path& path);

}  // namespace vif
