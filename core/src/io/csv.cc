#include "vif/io/csv.h"

#include <unistd.h>

#include <cctype>
#include <charconv>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "vif/core/error.h"

namespace vif::io {
namespace {

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

bool EqualsNoCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

}  // namespace

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view line, char sep) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t pos = line.find(sep, start);
    if (pos == std::string_view::npos) {
      fields.push_back(Trim(line.substr(start)));
      return fields;
    }
    fields.push_back(Trim(line.substr(start, pos - start)));
    start = pos + 1;
  }
}

std::optional<double> ParseDouble(std::string_view field) {
  std::string_view s = Trim(field);
  bool negative = false;
  if (!s.empty() && (s.front() == '+' || s.front() == '-')) {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  if (!s.empty() && s.front() == '.' && s.size() > 1 && !IsDigit(s[1])) s.remove_prefix(1);  // YAML .inf
  if (EqualsNoCase(s, "inf") || EqualsNoCase(s, "infinity")) {
    return negative ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
  }
  if (EqualsNoCase(s, "nan")) return std::numeric_limits<double>::quiet_NaN();
  if (s.empty() || s.front() == '+' || s.front() == '-') return std::nullopt;
  double x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x, std::chars_format::general);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return negative ? -x : x;
}

std::optional<int64_t> ParseInt64(std::string_view field) {
  std::string_view s = Trim(field);
  if (!s.empty() && s.front() == '+') {
    s.remove_prefix(1);
    if (!s.empty() && s.front() == '-') return std::nullopt;
  }
  if (s.empty()) return std::nullopt;
  int64_t x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (ec != std::errc() || ptr != s.data() + s.size()) return std::nullopt;
  return x;
}

std::optional<ParsedStamp> ParseStampNs(std::string_view field, std::string* why) {
  std::string_view s = Trim(field);
  const auto fail = [&](const std::string& reason) -> std::optional<ParsedStamp> {
    if (why) *why = reason;
    return std::nullopt;
  };
  const std::string quoted = "'" + std::string(s) + "'";
  if (s.empty()) return fail("empty timestamp");
  bool negative = false;
  if (s.front() == '+' || s.front() == '-') {
    negative = s.front() == '-';
    s.remove_prefix(1);
  }
  // Mantissa digits (without the point), number of digits after the point, exponent.
  std::string digits;
  int fraction_digits = 0;
  bool seen_point = false;
  bool seen_exponent = false;
  int64_t exponent = 0;
  size_t i = 0;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (IsDigit(c)) {
      digits.push_back(c);
      if (seen_point) ++fraction_digits;
    } else if (c == '.' && !seen_point) {
      seen_point = true;
    } else {
      break;
    }
  }
  if (digits.empty()) return fail("timestamp " + quoted + " is not a number");
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    seen_exponent = true;
    const auto e = ParseInt64(s.substr(i + 1));
    if (!e || *e > 1000 || *e < -1000) return fail("timestamp " + quoted + " is not a number");
    exponent = *e;
    i = s.size();
  }
  if (i != s.size()) return fail("timestamp " + quoted + " is not a number");

  int64_t scale = exponent - fraction_digits;  // value = digits * 10^scale
  ParsedStamp out;
  out.plain_integer = !seen_point && !seen_exponent;
  while (scale < 0) {
    if (digits.back() != '0') {
      return fail("timestamp " + quoted + " is not a whole number of nanoseconds");
    }
    digits.pop_back();
    ++scale;
    if (digits.empty()) digits = "0";
  }
  constexpr uint64_t kMax = static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
  uint64_t value = 0;
  const auto too_large = [&]() { return fail("timestamp " + quoted + " is out of range"); };
  for (char c : digits) {
    const uint64_t d = static_cast<uint64_t>(c - '0');
    if (value > (kMax - d) / 10) return too_large();
    value = value * 10 + d;
  }
  uint64_t resolution = 1;
  for (int64_t k = 0; k < scale; ++k) {
    if (value != 0 && value > kMax / 10) return too_large();
    value *= 10;
    if (resolution > kMax / 10) return too_large();
    resolution *= 10;
  }
  out.t_ns = negative ? -static_cast<int64_t>(value) : static_cast<int64_t>(value);
  out.resolution_ns = static_cast<int64_t>(resolution);
  return out;
}

std::string QuoteExcerpt(std::string_view s, size_t max) {
  std::string t = "'";
  for (size_t i = 0; i < s.size() && i < max; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      t.push_back(static_cast<char>(c));
    } else {
      static const char kHex[] = "0123456789abcdef";
      t += "\\x";
      t.push_back(kHex[c >> 4]);
      t.push_back(kHex[c & 0xf]);
    }
  }
  if (s.size() > max) t += "...";
  return t + "'";
}

std::string FormatDouble(double x) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), x);
  if (ec != std::errc()) return "nan";
  return std::string(buf, ptr);
}

void WriteFileAtomic(const std::filesystem::path& file, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path parent = file.has_parent_path() ? file.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw InputError(file.string(), 0, "cannot write: folder '" + parent.string() + "' does not exist");
  if (fs::is_directory(file, ec)) throw InputError(file.string(), 0, "cannot write: it is a folder");
  const fs::path tmp = parent / ("." + file.filename().string() + ".tmp-" + std::to_string(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(file.string(), 0, "cannot write: cannot create '" + tmp.string() + "'");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.close();
    if (!out) {
      fs::remove(tmp, ec);
      throw InputError(file.string(), 0, "cannot write: write to '" + tmp.string() + "' failed");
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw InputError(file.string(), 0, "cannot write: rename failed: " + ec.message());
  }
}

std::string ReadTextFile(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) throw InputError(file.string(), 0, "file not found");
  if (!std::filesystem::is_regular_file(file, ec)) throw InputError(file.string(), 0, "not a regular file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), 0, "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(file.string(), 0, "read failed");
  return ss.str();
}

}  // namespace vif::io
