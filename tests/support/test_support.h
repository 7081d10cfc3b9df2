#pragma once
// Shared test helpers: real-data discovery, temporary folders and running the vif
// binary (the installed kit, vif::testing, holds the Jacobian and flight helpers).

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace vif::test {

/// The real-data folder: $VIF_DATA_DIR, else ../shared/data beside the source tree.
std::filesystem::path DataDir();

/// Skips the test (or fails it when $VIF_REQUIRE_DATA is set, as in CI) if
/// `relative` is missing under DataDir(). Use: VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy");
#define VIF_REQUIRE_DATA_PATH(relative)                                                    \
  do {                                                                                     \
    const std::string vif_why_ = ::vif::test::MissingDataReason(relative);                 \
    if (!vif_why_.empty()) {                                                               \
      if (::vif::test::DataRequired()) FAIL() << vif_why_ << " (VIF_REQUIRE_DATA is set)"; \
      GTEST_SKIP() << vif_why_;                                                            \
    }                                                                                      \
  } while (0)

std::string MissingDataReason(const std::string& relative);
bool DataRequired();

/// A fresh, empty folder under the system temp dir, removed on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& s) const { return path_ / s; }

 private:
  std::filesystem::path path_;
};

/// Result of running the built `vif` binary.
struct CommandResult {
  int exit_status = -1;
  std::string output;  ///< stdout and stderr together
};
/// Runs `vif <args>` (path from $VIF_BINARY) with stdin closed.
CommandResult RunVif(const std::string& args);
/// RunVif with `cwd` as the working folder (none: the test's own).
CommandResult RunVifIn(const std::filesystem::path& cwd, const std::string& args);

std::string ReadFile(const std::filesystem::path& p);
void WriteFile(const std::filesystem::path& p, const std::string& text);
std::filesystem::path SourceDir();

}  // namespace vif::test
