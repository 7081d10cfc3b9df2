#pragma once
// The vif subcommands. Each lives in its own cmd_*.cc and only parses flags,
// calls the library and prints.
#include <filesystem>
#include <functional>
#include <string>

#include "cli.h"

namespace vif {
struct Config;
struct FlightLog;
struct CompareOptions;
struct CompareResult;
}  // namespace vif

namespace vif::cli {
Command SimulateCommand();
Command RunCommand();
Command EvaluateCommand();
Command DemoCommand();
Command CompareCommand();
Command CalibrateDragCommand();
Command BenchCommand();

/// Runs `compare` (Compare, or the demo's CompareInto and more) with a progress bar
/// (unless `quiet`), prints the table, failures, the plot status and where the report is
/// in `out`; returns the exit status: 1 when every variant failed (then `compare` left
/// `out` as it was), else 0 (cmd_compare.cc).
int RunComparison(CompareOptions options, const std::filesystem::path& out, bool quiet, const std::string& who,
                  const std::function<CompareResult(const CompareOptions&)>& compare);
/// The current UTC time as YYYY-MM-DDTHH:MM:SSZ (report provenance).
std::string UtcTimestamp();
}  // namespace vif::cli
