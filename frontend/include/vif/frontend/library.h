#pragma once
/// \file
/// The image front end's library identity (its tracker and renderer headers live beside this file).

namespace vif::frontend {
/// "vif_frontend".
const char* LibraryName();
}  // namespace vif::frontend
