#pragma once
/// \file
/// JSON files of vif (metrics.json, summary.json): nlohmann-json values written and read
/// under the rules of the project.
///
/// Writer guarantees: output is valid JSON (RFC 8259); strings are escaped and invalid
/// UTF-8 is replaced by U+FFFD; doubles are written in their shortest form that reads
/// back to the same double; a non-finite double is written as `null`, never as
/// NaN/Infinity. The same value always gives the same bytes.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "vif/io/json_fwd.h"

namespace vif::json {

/// `d`, or null when `d` is not finite (for the results whose undefined numbers are null).
Value Number(double d);

/// Serialises `v` pretty-printed, two spaces per level, with a trailing newline.
std::string Dump(const Value& v);

/// Parses JSON text (RFC 8259; duplicate keys: the last one wins).
/// \throws vif::InputError(source_name, line, what) on a syntax error.
Value Parse(const std::string& text, const std::string& source_name = "");

/// Reads and parses a JSON file. \throws InputError naming the file (and line) on failure.
Value ReadFile(const std::filesystem::path& path);

/// Writes Dump(v) to `path` atomically (io::WriteFileAtomic).
void WriteFile(const Value& v, const std::filesystem::path& path);

}  // namespace vif::json
