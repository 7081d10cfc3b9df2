#pragma once
// The vif subcommands. Each lives in its own cmd_*.cc and only parses flags,
// calls the library and prints.
#include "cli.h"

namespace vif::cli {
Command SimulateCommand();
Command RunCommand();
Command EvaluateCommand();
Command DemoCommand();
}  // namespace vif::cli
