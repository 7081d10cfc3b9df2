#pragma once
// The vif subcommands. Each lives in its own cmd_*.cc and only parses flags,
// calls the library and prints.
#include <filesystem>
#include <string>

#include "cli.h"

namespace vif {
struct Config;
struct FlightLog;
struct CompareOptions;
}  // namespace vif

namespace vif::cli {
Command SimulateCommand();
Command RunCommand();
Command EvaluateCommand();
Command DemoCommand();
Command CompareCommand();
Command CalibrateDragCommand();
Command BenchCommand();

/// Runs Compare with a progress bar (unless `quiet`), prints the table, failures, the
/// plot status and where the report is; returns the exit status (cmd_compare.cc).
int RunComparison(const Config& config, const FlightLog& log, CompareOptions options,
                  const std::filesystem::path& out, bool quiet, const std::string& who);
/// The current UTC time as YYYY-MM-DDTHH:MM:SSZ (report provenance).
std::string UtcTimestamp();
}  // namespace vif::cli
