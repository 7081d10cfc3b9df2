#include "vif/io/output_folder.h"

#include <fcntl.h>
#include <stdio.h>  // renameat2, RENAME_EXCHANGE

#include <fstream>
#include <optional>
#include <random>
#include <sstream>
#include <system_error>

#include "vif/core/error.h"
#include "vif/io/csv.h"
#include "vif/io/json.h"

namespace vif::io {
namespace {

namespace fs = std::filesystem;

/// A JSON file larger than this is not one vif wrote (the largest, a bench or evaluate
/// result, is a few kilobytes).
constexpr std::uintmax_t kMaxOwnJsonBytes = 16u << 20;

const char* const kRefusal = "; refusing to replace it: remove it yourself or choose another output path";

/// `p` made absolute and resolved through symbolic links as far as it exists.
fs::path Canonical(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) c = fs::absolute(p).lexically_normal();
  if (c.filename().empty() && c.has_parent_path() && c != c.root_path()) c = c.parent_path();
  return c;
}

/// Whether `ancestor` is `p` or one of its parent folders (both resolved).
bool Contains(const fs::path& ancestor, const fs::path& p) {
  auto a = ancestor.begin(), b = p.begin();
  for (; a != ancestor.end(); ++a, ++b)
    if (b == p.end() || *a != *b) return false;
  return true;
}

/// Throws unless `target` (resolved) neither holds nor lies inside one of `inputs` and
/// does not hold the working folder.
void CheckAgainstInputs(const fs::path& target, const std::vector<fs::path>& inputs) {
  std::error_code ec;
  for (const fs::path& input : inputs) {
    if (input.empty()) continue;
    const fs::path in = Canonical(input);
    const bool same = in == target || (fs::exists(in, ec) && fs::exists(target, ec) && fs::equivalent(in, target, ec));
    if (same || Contains(target, in))
      throw InputError(target.string(), 0,
                       (same ? "is " : "holds ") + input.string() + ", an input of this command" + kRefusal);
    if (Contains(in, target))
      throw InputError(target.string(), 0, "lies inside " + input.string() + ", an input of this command" + kRefusal);
  }
  const fs::path cwd = Canonical(fs::current_path(ec));
  if (!ec && Contains(target, cwd))
    throw InputError(target.string(), 0, "holds the working folder" + std::string(kRefusal));
}

/// The kind named by the marker in `dir`, or "" when it has none (or it is not a file).
std::string MarkerKind(const fs::path& dir) {
  const fs::path marker = dir / kOutputMarkerName;
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(marker, ec)) || fs::file_size(marker, ec) > 64) return "";
  std::ifstream f(marker, std::ios::binary);
  std::string kind;
  std::getline(f, kind);
  return kind;
}

/// Throws unless `target` (resolved) may hold a `kind` output folder; inputs aside.
void CheckReplaceable(const fs::path& target, const std::string& kind) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(target, ec);
  if (!fs::exists(st)) return;
  if (fs::is_symlink(st)) throw InputError(target.string(), 0, "is a symbolic link" + std::string(kRefusal));
  if (!fs::is_directory(st)) throw InputError(target.string(), 0, "exists and is not a folder" + std::string(kRefusal));
  if (fs::is_empty(target, ec) && !ec) return;
  const std::string found = MarkerKind(target);
  if (found == kind) return;
  if (!found.empty())
    throw InputError(target.string(), 0, "is a vif " + found + " output, not a " + kind + " one" + kRefusal);
  throw InputError(target.string(), 0,
                   "is a folder vif did not write as a " + kind + " output (it has no " + kOutputMarkerName +
                       " marker naming '" + kind + "'; folders from vif versions before the marker have none)" +
                       kRefusal);
}

/// A fresh hidden sibling of `target`: `.<name>.<tag>-<n>`, not existing yet.
fs::path SiblingName(const fs::path& target, const std::string& tag) {
  static thread_local std::mt19937_64 rng{std::random_device{}()};
  std::error_code ec;
  for (;;) {
    const fs::path p =
        target.parent_path() / ("." + target.filename().string() + "." + tag + "-" + std::to_string(rng() % 1000000));
    if (!fs::exists(fs::symlink_status(p, ec))) return p;
  }
}

}  // namespace

fs::path ResolveOutputPath(const fs::path& out) {
  if (out.empty()) throw InputError("", 0, "the output path is empty");
  std::error_code ec;
  fs::path p = fs::absolute(out, ec).lexically_normal();
  if (ec) throw InputError(out.string(), 0, "cannot resolve the output path: " + ec.message());
  if (p.filename().empty() && p != p.root_path()) p = p.parent_path();
  if (p == p.root_path() || p.filename().empty())
    throw InputError(out.string(), 0, "is the root folder" + std::string(kRefusal));
  return Canonical(p.parent_path()) / p.filename();
}

void CheckOutputFolder(const fs::path& out, const std::string& kind, const std::vector<fs::path>& inputs) {
  const fs::path target = ResolveOutputPath(out);
  CheckAgainstInputs(target, inputs);
  CheckReplaceable(target, kind);
}

OutputFolder::OutputFolder(const fs::path& out, std::string kind, std::vector<fs::path> inputs)
    : path_(ResolveOutputPath(out)), kind_(std::move(kind)), inputs_(std::move(inputs)) {
  CheckAgainstInputs(path_, inputs_);
  CheckReplaceable(path_, kind_);
  std::error_code ec;
  fs::create_directories(path_.parent_path(), ec);
  if (!fs::is_directory(path_.parent_path()))
    throw InputError(path_.parent_path().string(), 0,
                     "cannot create the folder for the output" + (ec ? ": " + ec.message() : std::string()));
  staging_ = SiblingName(path_, "tmp");
  if (!fs::create_directory(staging_, ec) || ec)
    throw InputError(staging_.string(), 0, "cannot create a folder: " + ec.message());
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void OutputFolder::Commit() {
  {
    std::ofstream marker(staging_ / kOutputMarkerName, std::ios::binary | std::ios::trunc);
    marker << kind_ << "\n";
    marker.flush();
    if (!marker) throw InputError((staging_ / kOutputMarkerName).string(), 0, "cannot write the output marker");
  }
  // The target may have changed while the output was being computed.
  CheckAgainstInputs(path_, inputs_);
  CheckReplaceable(path_, kind_);
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(path_, ec))) {
    fs::rename(staging_, path_, ec);
    if (ec) throw InputError(path_.string(), 0, "cannot move the output into place: " + ec.message());
  } else if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, path_.c_str(), RENAME_EXCHANGE) == 0) {
    // One atomic step: path_ holds the new output, staging_ the previous one.
  } else {
    // File systems without RENAME_EXCHANGE: move the previous output aside first, and
    // back if the new one cannot take its place.
    const fs::path old = SiblingName(path_, "old");
    fs::rename(path_, old, ec);
    if (ec) throw InputError(path_.string(), 0, "cannot move the previous output aside: " + ec.message());
    fs::rename(staging_, path_, ec);
    if (ec) {
      std::error_code ignored;
      fs::rename(old, path_, ignored);
      throw InputError(path_.string(), 0, "cannot move the output into place: " + ec.message());
    }
    fs::remove_all(old, ec);
  }
  committed_ = true;
  fs::remove_all(staging_, ec);
}

namespace {

/// The resolved target of an output file, when it already exists as a regular file;
/// nothing when it does not exist. Refuses a folder name, an input, a missing folder, a
/// symbolic link and anything that is not a regular file.
std::optional<fs::path> ExistingOutputFile(const fs::path& out, const std::vector<fs::path>& inputs) {
  if (!out.empty() && (out.filename().empty() || out.filename() == "." || out.filename() == ".."))
    throw InputError(out.string(), 0, "names a folder, not a file");
  const fs::path target = ResolveOutputPath(out);
  CheckAgainstInputs(target, inputs);
  std::error_code ec;
  if (!fs::is_directory(target.parent_path(), ec))
    throw InputError(out.string(), 0, "cannot write: the folder " + target.parent_path().string() + " does not exist");
  const fs::file_status st = fs::symlink_status(target, ec);
  if (!fs::exists(st)) return std::nullopt;
  if (fs::is_symlink(st)) throw InputError(target.string(), 0, "is a symbolic link" + std::string(kRefusal));
  if (!fs::is_regular_file(st))
    throw InputError(target.string(), 0, "exists and is not a regular file" + std::string(kRefusal));
  return target;
}

/// The first kMaxOwnJsonBytes bytes of `file`.
std::string ReadHead(const fs::path& file) {
  std::ifstream f(file, std::ios::binary);
  std::string text(kMaxOwnJsonBytes, '\0');
  f.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<size_t>(f.gcount()));
  return text;
}

}  // namespace

void CheckJsonOutput(const fs::path& out, const std::string& kind, const std::vector<fs::path>& inputs) {
  const std::optional<fs::path> existing = ExistingOutputFile(out, inputs);
  if (!existing) return;
  const fs::path& target = *existing;
  std::error_code ec;
  const std::string not_own = "is a file vif did not write as a " + kind + " output (not a JSON object with \"" +
                              kJsonOutputKey + "\": \"" + kind + "\")" + kRefusal;
  if (fs::file_size(target, ec) > kMaxOwnJsonBytes) throw InputError(target.string(), 0, not_own);
  json::Value old;
  try {
    old = json::Parse(ReadHead(target), target.string());
  } catch (const InputError&) {
    throw InputError(target.string(), 0, not_own);
  }
  const auto k = old.is_object() ? old.find(kJsonOutputKey) : old.end();
  if (k == old.end() || !k->is_string()) throw InputError(target.string(), 0, not_own);
  const std::string& found = k->get_ref<const std::string&>();
  if (found != kind)
    throw InputError(target.string(), 0, "is a vif " + found + " output, not a " + kind + " one" + kRefusal);
}

void CheckConfigOutput(const fs::path& out, const std::string& header_line, const std::vector<fs::path>& inputs) {
  const std::optional<fs::path> existing = ExistingOutputFile(out, inputs);
  if (!existing) return;
  if (ReadHead(*existing).rfind(header_line + "\n", 0) != 0)
    throw InputError(existing->string(), 0,
                     "is a file vif did not write as a config (its first line is not '" + header_line + "')" +
                         std::string(kRefusal));
}

void WriteJsonOutput(json::Value value, const fs::path& out, const std::string& kind,
                     const std::vector<fs::path>& inputs) {
  CheckJsonOutput(out, kind, inputs);
  const fs::path target = ResolveOutputPath(out);
  value[kJsonOutputKey] = kind;
  WriteFileAtomic(target, json::Dump(value));
}

}  // namespace vif::io
