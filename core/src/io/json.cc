#include "vif/io/json.h"

#include <algorithm>
#include <cmath>

#include "vif/core/error.h"
#include "vif/io/csv.h"

namespace vif::json {
namespace {

/// nlohmann's message without its "[json.exception.…] " tag and "parse error at line L,
/// column C: " prefix (the line goes into InputError).
std::string Reason(const nlohmann::json::exception& e) {
  std::string s = e.what();
  const size_t tag = s.find("] ");
  if (tag != std::string::npos) s.erase(0, tag + 2);
  if (s.rfind("parse error at line ", 0) == 0) {
    const size_t colon = s.find(": ");
    if (colon != std::string::npos) s.erase(0, colon + 2);
  }
  return s;
}

}  // namespace

Value Number(double d) { return std::isfinite(d) ? Value(d) : Value(); }

std::string Dump(const Value& v) { return v.dump(2, ' ', false, Value::error_handler_t::replace) + "\n"; }

Value Parse(const std::string& text, const std::string& source_name) {
  try {
    return Value::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte: 1-based index of the character the parser stopped at.
    const size_t before = std::min(e.byte > 0 ? e.byte - 1 : 0, text.size());
    const int line =
        1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(before), '\n'));
    throw InputError(source_name, line, "invalid JSON: " + Reason(e));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source_name, 0, "invalid JSON: " + Reason(e));
  }
}

Value ReadFile(const std::filesystem::path& path) { return Parse(io::ReadTextFile(path), path.string()); }

void WriteFile(const Value& v, const std::filesystem::path& path) { io::WriteFileAtomic(path, Dump(v)); }

}  // namespace vif::json
