#pragma once
/// \file
/// Small text helpers shared by the csv and config readers/writers: strict number
/// parsing, shortest round-trip number formatting, line splitting and atomic file writes.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace vif::io {

/// `s` without leading and trailing blanks (space, tab, CR).
std::string_view Trim(std::string_view s);

/// Splits one line at `sep`; fields are trimmed. An empty line gives one empty field.
std::vector<std::string_view> Split(std::string_view line, char sep = ',');

/// Parses a whole (trimmed) field as a double: decimal or scientific notation, an
/// optional leading '+', and `nan`/`inf`/`.nan`/`.inf` (any case, optional sign),
/// which are returned as such so that the caller can report them as not finite.
/// Correctly rounded. std::nullopt when the field is not entirely a number.
std::optional<double> ParseDouble(std::string_view field);

/// Parses a whole (trimmed) field as a decimal integer (optional sign); std::nullopt
/// when it is not one or overflows.
std::optional<int64_t> ParseInt64(std::string_view field);

/// A timestamp field parsed to integer nanoseconds.
struct ParsedStamp {
  int64_t t_ns = 0;
  /// False when the field was written as a decimal fraction or with an exponent
  /// (e.g. `1.40363657975856E+018`): the value is exact but the writer's precision is lost.
  bool plain_integer = true;
  /// For non-plain stamps, the place value of the last written digit (ns), e.g. 10000.
  int64_t resolution_ns = 1;
};

/// Parses a timestamp in nanoseconds exactly (no detour through double). Accepts a plain
/// integer, or a decimal/scientific number that is a whole number of nanoseconds.
/// On failure returns std::nullopt and sets `why`.
std::optional<ParsedStamp> ParseStampNs(std::string_view field, std::string* why);

/// `s` in single quotes for an error message: at most `max` bytes (then "..."), with
/// every byte that is not printable ASCII written as `\xNN`, so that a NUL or a control
/// byte in the input cannot cut or garble the message.
std::string QuoteExcerpt(std::string_view s, size_t max = 60);

/// Shortest decimal text that reads back to exactly `x` (std::to_chars).
std::string FormatDouble(double x);

/// Writes `text` to `file` so that `file` is either left untouched or holds the whole new
/// text: a hidden temporary file beside it (`.<name>.tmp-<pid>`), then a rename over it.
/// \throws InputError(file, 0, why) when the folder
/// is missing, `file` is a folder, or writing fails.
void WriteFileAtomic(const std::filesystem::path& file, const std::string& text);

/// Reads a whole regular file: every reader of user input goes through it, so that a
/// device, a FIFO or a folder (e.g. /dev/zero) is refused instead of read without end.
/// \throws InputError (file, 0, "file not found" | "not a regular file" | "cannot open file").
std::string ReadTextFile(const std::filesystem::path& file);

}  // namespace vif::io
