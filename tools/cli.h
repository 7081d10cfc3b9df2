#pragma once
// Command-line plumbing shared by the vif subcommands: flag parsing, usage
// errors and the mapping of library errors to exit statuses.
//   0 ok, 1 bad input (files, config, data), 2 usage (flags), 3 internal error (a bug).

#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace vif::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitBadInput = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitInternal = 3;

/// Wrong flags or arguments: reported with the subcommand's usage, exit 2.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One flag a subcommand accepts. `takes_value` flags are `--name VALUE` (or `--name=VALUE`).
struct Flag {
  std::string name;  ///< without the leading dashes
  bool takes_value;
  std::string help;
};

/// Parsed flags of one subcommand.
class Args {
 public:
  Args(const std::vector<std::string>& argv, const std::vector<Flag>& flags);
  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  std::string Get(const std::string& name, const std::string& fallback = "") const;
  std::string Require(const std::string& name) const;
  /// The output path given by flag `name` (required when `fallback` is empty); an empty
  /// value is a usage error, as an empty path names nothing to write.
  std::string OutputPath(const std::string& name, const std::string& fallback = "") const;
  double GetDouble(const std::string& name, double fallback) const;
  long long GetInt(const std::string& name, long long fallback) const;
  bool help() const { return help_; }

 private:
  std::map<std::string, std::string> values_;
  bool help_ = false;
};

/// A subcommand: name, one-line summary, usage text (with examples), flags and body.
struct Command {
  std::string name;
  std::string summary;
  std::string usage;
  std::vector<Flag> flags;
  std::function<int(const Args&)> run;
};

/// Prints the usage and flag list of `cmd` to stdout.
void PrintHelp(const Command& cmd);

/// Parses argv for `cmd`, runs it and maps exceptions to exit statuses with a
/// message on stderr. Never lets an exception escape.
int Dispatch(const Command& cmd, const std::vector<std::string>& argv);

/// True when stderr is a terminal (progress bars are drawn only then).
bool StderrIsTty();

}  // namespace vif::cli
