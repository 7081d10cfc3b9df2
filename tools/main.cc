// vif: model-aided visual-inertial fusion for quadrotors. Subcommand dispatch.
#include <iostream>
#include <string>
#include <vector>

#include "commands.h"

namespace {

std::vector<vif::cli::Command> AllCommands() {
  return {vif::cli::SimulateCommand(), vif::cli::RunCommand(), vif::cli::EvaluateCommand(),
          vif::cli::CompareCommand(), vif::cli::CalibrateDragCommand(), vif::cli::DemoCommand(),
          vif::cli::BenchCommand()};
}

void PrintTopHelp(const std::vector<vif::cli::Command>& cmds) {
  std::cout << "vif " << VIF_VERSION
            << ": model-aided visual-inertial fusion for quadrotors\n\n"
               "Usage: vif <command> [flags]    (vif <command> --help for details)\n\n"
               "Commands:\n";
  for (const auto& c : cmds) {
    std::string n = "  " + c.name;
    n.resize(18, ' ');
    std::cout << n << c.summary << "\n";
  }
  std::cout << "\nExit status: 0 ok, 1 bad input, 2 usage.\n";
}

}  // namespace

int main(int argc, char** argv) {
  const auto cmds = AllCommands();
  if (argc < 2) {
    PrintTopHelp(cmds);
    return vif::cli::kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "-h" || name == "--help" || name == "help") {
    PrintTopHelp(cmds);
    return vif::cli::kExitOk;
  }
  if (name == "--version") {
    std::cout << "vif " << VIF_VERSION << "\n";
    return vif::cli::kExitOk;
  }
  for (const auto& c : cmds)
    if (c.name == name) return vif::cli::Dispatch(c, std::vector<std::string>(argv + 2, argv + argc));
  std::cerr << "vif: unknown command '" << name << "' (see 'vif --help')\n";
  return vif::cli::kExitUsage;
}
