// Placeholder until the run subcommand lands; replaced by its implementation.
#include "commands.h"

namespace vif::cli {
Command RunCommand() {
  return {"run", "(not built yet)", "vif run", {}, [](const Args&) -> int {
            throw UsageError("'run' is not built yet");
          }};
}
}  // namespace vif::cli
