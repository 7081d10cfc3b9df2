// The front-end library identity.
#include "vif/frontend/library.h"

namespace vif::frontend {
const char* LibraryName() { return "vif_frontend"; }
}  // namespace vif::frontend
