// Placeholder until the simulate subcommand lands; replaced by its implementation.
#include "commands.h"

namespace vif::cli {
Command SimulateCommand() {
  return {"simulate", "(not built yet)", "vif simulate", {}, [](const Args&) -> int {
            throw UsageError("'simulate' is not built yet");
          }};
}
}  // namespace vif::cli
