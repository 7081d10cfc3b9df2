#include "support/test_support.h"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

namespace vif::test {
namespace fs = std::filesystem;

fs::path DataDir() {
  if (const char* d = std::getenv("VIF_DATA_DIR"); d && *d) return d;
  if (const char* d = std::getenv("VIF_DATA_DIR_DEFAULT"); d && *d) return d;
  return SourceDir() / ".." / "shared" / "data";
}

bool DataRequired() {
  const char* r = std::getenv("VIF_REQUIRE_DATA");
  return r && *r && std::string(r) != "0";
}

std::string MissingDataReason(const std::string& relative) {
  const fs::path p = DataDir() / relative;
  if (fs::exists(p)) return "";
  return "real data not found at " + p.string() + " (set VIF_DATA_DIR to the folder holding euroc/ and eval/)";
}

fs::path SourceDir() {
  if (const char* d = std::getenv("VIF_SOURCE_DIR"); d && *d) return d;
  return fs::current_path();
}

TempDir::TempDir() {
  std::random_device rd;
  const fs::path base = fs::temp_directory_path();
  for (int i = 0; i < 100; ++i) {
    fs::path p = base / ("vif_test_" + std::to_string(rd()));
    if (fs::create_directory(p)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

CommandResult RunVif(const std::string& args) { return RunVifIn({}, args); }

CommandResult RunVifIn(const fs::path& cwd, const std::string& args) {
  const char* bin = std::getenv("VIF_BINARY");
  CommandResult r;
  if (!bin) {
    r.output = "VIF_BINARY is not set";
    return r;
  }
  const std::string cd = cwd.empty() ? "" : "cd '" + cwd.string() + "' && ";
  const std::string cmd = cd + "'" + bin + "' " + args + " </dev/null 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void WriteFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream f(p, std::ios::binary);
  f << text;
}

}  // namespace vif::test
