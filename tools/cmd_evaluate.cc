// Placeholder until the evaluate subcommand lands; replaced by its implementation.
#include "commands.h"

namespace vif::cli {
Command EvaluateCommand() {
  return {"evaluate", "(not built yet)", "vif evaluate", {}, [](const Args&) -> int {
            throw UsageError("'evaluate' is not built yet");
          }};
}
}  // namespace vif::cli
