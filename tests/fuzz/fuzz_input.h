#pragma once
/// \file
/// What the fuzz harnesses share: the input as text, and a scratch file for the readers
/// that take a path. Each harness defines LLVMFuzzerTestOneInput; it returns normally when
/// the reader accepts the input or refuses it with the typed input error, and lets every
/// other exception escape, so that libFuzzer (or replay_main.cc) reports it as a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

namespace vif::fuzz {

/// The fuzz input as a string (it may hold NUL bytes and any other byte).
inline std::string AsText(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// A folder of this process under the system temporary folder, removed at exit.
class ScratchDir {
 public:
  ScratchDir()
      : dir_(std::filesystem::temp_directory_path() / ("vif-fuzz-" + std::to_string(static_cast<long>(::getpid())))) {
    std::filesystem::create_directories(dir_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return dir_; }

  /// Writes `bytes` to `relative` (parent folders created) and returns its full path.
  std::filesystem::path Write(const std::filesystem::path& relative, const std::string& bytes) const {
    const std::filesystem::path file = dir_ / relative;
    std::filesystem::create_directories(file.parent_path());
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return file;
  }

 private:
  std::filesystem::path dir_;
};

/// The one scratch folder of this process.
inline const ScratchDir& Scratch() {
  static const ScratchDir scratch;
  return scratch;
}

}  // namespace vif::fuzz
