#pragma once
/// \file
/// Typed errors. The library never exits or aborts on user input: every bad input
/// (a file, a config, an option out of range) throws an InputError, and the tool
/// reports it with exit status 1; a broken invariant inside vif throws an
/// InternalError (exit status 3).

#include <stdexcept>
#include <string>
#include <vector>

namespace vif {

/// Bad user input: a file, the line in it (0 when not line-specific) and what is wrong.
/// The file is empty for a value passed through the API (an option out of range).
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, const std::string& what)
      : std::runtime_error(Format(file, line, what)), file_(std::move(file)), line_(line) {}
  /// A bad option or argument passed through the API: no file, no line.
  explicit InputError(const std::string& what) : InputError(std::string(), 0, what) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }

  static std::string Format(const std::string& file, int line, const std::string& what) {
    std::string s = file;
    if (line > 0) s += ":" + std::to_string(line);
    return s.empty() ? what : s + ": " + what;
  }

 protected:
  /// For a subclass that formats its own message.
  struct Preformatted {};
  InputError(std::string file, std::string message, Preformatted)
      : std::runtime_error(message), file_(std::move(file)), line_(0) {}

 private:
  std::string file_;
  int line_;
};

/// One problem found while validating a config: file, key path and why.
struct ConfigIssue {
  std::string file;
  std::string key;
  std::string why;
};

/// A config that failed validation: an InputError that carries every problem found, not
/// just the first (file() is the first problem's file).
class ConfigError : public InputError {
 public:
  explicit ConfigError(std::vector<ConfigIssue> issues)
      : InputError(issues.empty() ? std::string() : issues.front().file, Format(issues), Preformatted{}),
        issues_(std::move(issues)) {}
  const std::vector<ConfigIssue>& issues() const { return issues_; }

  static std::string Format(const std::vector<ConfigIssue>& issues) {
    std::string s =
        "invalid configuration (" + std::to_string(issues.size()) + " problem" + (issues.size() == 1 ? "" : "s") + "):";
    for (const auto& i : issues) s += "\n  " + i.file + ": " + i.key + ": " + i.why;
    return s;
  }

 private:
  std::vector<ConfigIssue> issues_;
};

/// A broken invariant inside vif: a bug, not the input. The tool reports it as such and
/// exits with its own status (3), so that a script can tell the two apart.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// An estimator could not go on (e.g. initialisation impossible); the message says why.
class EstimatorError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace vif
