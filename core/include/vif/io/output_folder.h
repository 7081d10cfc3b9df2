#pragma once
/// \file
/// The one rule by which every vif command replaces what it writes (`--out`, `--json`).
///
/// An output folder of kind K ("run", "simulate", "compare", "demo", "render") may be
/// written at a path only when that path
/// - does not exist, or is an empty folder, or is a folder holding the marker file
///   `.vif-output` whose content is K (so a K command wrote it), and
/// - neither holds nor lies inside one of the command's inputs (log folder, config
///   file, trajectory files), nor holds the working folder.
/// Anything else (a regular file, a symbolic link, a folder without the marker, a
/// folder of another kind) is refused with an InputError naming the path and why.
/// Folders written before the marker existed have none and are refused too.
///
/// Paths are compared after resolving: absolute, lexically normal, a trailing `/` or
/// `/.` dropped, symbolic links in the parent resolved; inputs through
/// weakly_canonical, and by file identity when both exist.
///
/// The folder is filled in a hidden sibling `.<name>.tmp-<n>` and swapped in only when
/// complete; a failure (or an abandoned OutputFolder) removes the sibling and leaves the
/// previous output as it was.
///
/// Output files (JSON) follow the same rule: a file is replaced only when it is a JSON
/// object whose key `vif_output` names the same kind (every JSON output written through
/// WriteJsonOutput carries it), and never when it is one of the inputs.

#include <filesystem>
#include <string>
#include <vector>

#include "vif/io/json_fwd.h"

namespace vif::io {

/// Name of the marker file in every output folder; it holds the kind and a newline.
inline constexpr const char* kOutputMarkerName = ".vif-output";

/// Key naming the writer's kind in every JSON output file.
inline constexpr const char* kJsonOutputKey = "vif_output";

/// The path `out` stands for: absolute, lexically normal, without a trailing `/` or `/.`,
/// its parent folder resolved through symbolic links.
/// \throws InputError for an empty path or the file-system root.
std::filesystem::path ResolveOutputPath(const std::filesystem::path& out);

/// Whether a `kind` output folder may be written at `out` (see the file comment).
/// Empty entries of `inputs` are ignored.
/// \throws InputError naming `out` and why when it may not.
void CheckOutputFolder(const std::filesystem::path& out, const std::string& kind,
                       const std::vector<std::filesystem::path>& inputs);

/// An output folder being written. The constructor checks the rule (CheckOutputFolder)
/// and creates an empty staging folder beside the target; the writer fills staging()
/// and calls Commit(), which writes the marker, checks the rule again and swaps the
/// staging folder into place. Destroyed without Commit() (a failure, an exception, or a
/// result the writer chose not to publish), it removes the staging folder and leaves
/// the target untouched.
class OutputFolder {
 public:
  /// \throws InputError when the rule refuses `out` or the staging folder cannot be made.
  OutputFolder(const std::filesystem::path& out, std::string kind, std::vector<std::filesystem::path> inputs);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// The resolved target (ResolveOutputPath).
  const std::filesystem::path& path() const { return path_; }
  /// The folder to fill; it becomes path() on Commit().
  const std::filesystem::path& staging() const { return staging_; }

  /// Writes the marker into staging() and moves it to path(), replacing the previous
  /// output (removed only once the new one is in place).
  /// \throws InputError when the target changed meanwhile so that the rule refuses it,
  /// or when the move fails; the previous output is then left as it was.
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path staging_;
  std::string kind_;
  std::vector<std::filesystem::path> inputs_;
  bool committed_ = false;
};

/// Whether a `kind` JSON output file may be written at `out`: its folder exists, and it
/// does not exist or is a regular file holding a JSON object whose `vif_output` is `kind`;
/// and it is none of `inputs` (nor lies inside one).
/// \throws InputError naming `out` and why when it may not.
void CheckJsonOutput(const std::filesystem::path& out, const std::string& kind,
                     const std::vector<std::filesystem::path>& inputs);

/// Whether a config file may be written at `out`: its folder exists, and it does not
/// exist or is a regular file whose first line is `header_line` (the line every config
/// vif writes starts with); and it is none of `inputs` (nor lies inside one).
/// \throws InputError naming `out` and why when it may not.
void CheckConfigOutput(const std::filesystem::path& out, const std::string& header_line,
                       const std::vector<std::filesystem::path>& inputs);

/// Writes `value` (an object) with `vif_output: kind` set (last, after its own keys), as
/// JSON at `out` under the rule of CheckJsonOutput, atomically: a hidden sibling file,
/// then a rename.
/// \throws InputError when the rule refuses `out` or writing fails.
void WriteJsonOutput(json::Value value, const std::filesystem::path& out, const std::string& kind,
                     const std::vector<std::filesystem::path>& inputs);

}  // namespace vif::io
