#pragma once
/// \file
/// The JSON value type of every machine-readable output, declared without the whole of
/// nlohmann/json (for headers that only name it); vif/io/json.h has the full type.

#include <nlohmann/json_fwd.hpp>

namespace vif::json {

/// A JSON value (nlohmann-json) whose objects keep their keys in insertion order, so that
/// output is deterministic and reads in the order it was built.
using Value = nlohmann::ordered_json;

}  // namespace vif::json
