// vif: model-aided visual-inertial fusion for quadrotors. Subcommand dispatch.
#include <iostream>
#include <string>
#include <vector>
#ifdef __GLIBC__  // defined by the standard headers above
#include <malloc.h>
#endif

#include "commands.h"

namespace {

std::vector<vif::cli::Command> AllCommands() {
  return {vif::cli::SimulateCommand(), vif::cli::RunCommand(),           vif::cli::EvaluateCommand(),
          vif::cli::CompareCommand(),  vif::cli::CalibrateDragCommand(), vif::cli::DemoCommand(),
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
  std::cout << "\nExit status: 0 ok, 1 bad input, 2 usage, 3 internal error.\n";
}

}  // namespace

int main(int argc, char** argv) {
#ifdef __GLIBC__
  // The smoother allocates and frees a few MB per image (Ceres' per-solve structures, the
  // marginal covariance). By default glibc hands the free top of the heap back to the
  // kernel once it exceeds 128 kB, and the next image page-faults it in again: measured,
  // a smoother image took 17-23 ms that way against 10 ms without (same computation, sys
  // time 1.2 s against 0.04 s), and which one a run got depended on whether it had read a
  // large file first (glibc then raises the limits itself). Fixed limits make it the same
  // for every command.
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
#endif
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
