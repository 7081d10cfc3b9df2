#pragma once
/// \file
/// A small JSON value type with insertion-ordered objects, a writer and a
/// parser. Used for every machine-readable output (metrics.json, summary.json).
///
/// Writer guarantees: output is valid JSON (RFC 8259); strings are escaped and
/// invalid UTF-8 is replaced by U+FFFD; doubles are written in their shortest
/// form that reads back to the same double; a non-finite double is written as
/// `null`, never as NaN/Infinity. The same value always gives the same bytes.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace vif::json {

/// One JSON value: null, bool, integer, number, string, array or object.
/// Objects keep their keys in insertion order (so output is deterministic and
/// reads in the order it was built).
class Value {
 public:
  enum class Type { kNull, kBool, kInt, kNumber, kString, kArray, kObject };
  using Member = std::pair<std::string, Value>;

  /// null.
  Value() = default;
  /// null.
  Value(std::nullptr_t) {}  // NOLINT(google-explicit-constructor)
  /// true / false.
  Value(bool b) : type_(Type::kBool), bool_(b) {}  // NOLINT
  /// A number; NaN and ±inf become null.
  Value(double d);  // NOLINT
  /// An integer (written without a decimal point). Unsigned values above
  /// INT64_MAX are stored as doubles.
  template <typename T,
            std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool>, int> = 0>
  Value(T i) {  // NOLINT
    if constexpr (std::is_unsigned_v<T> && sizeof(T) >= sizeof(int64_t)) {
      if (i > static_cast<T>(INT64_MAX)) {
        type_ = Type::kNumber;
        number_ = static_cast<double>(i);
        return;
      }
    }
    type_ = Type::kInt;
    int_ = static_cast<int64_t>(i);
  }
  /// A string (UTF-8).
  Value(std::string s) : type_(Type::kString), string_(std::move(s)) {}  // NOLINT
  /// A string (UTF-8).
  Value(const char* s) : Value(std::string(s)) {}  // NOLINT

  /// An empty array.
  static Value Array();
  /// An empty object.
  static Value Object();

  /// The kind of value held; the Is* helpers test it.
  Type type() const { return type_; }
  bool IsNull() const { return type_ == Type::kNull; }
  bool IsNumber() const { return type_ == Type::kInt || type_ == Type::kNumber; }
  bool IsString() const { return type_ == Type::kString; }
  bool IsArray() const { return type_ == Type::kArray; }
  bool IsObject() const { return type_ == Type::kObject; }

  /// The bool; throws std::logic_error if this is not a bool.
  bool AsBool() const;
  /// The number as a double (integers converted); throws if not a number.
  double AsDouble() const;
  /// The integer; throws if not an integer.
  int64_t AsInt() const;
  /// The string; throws if not a string.
  const std::string& AsString() const;

  /// Object: sets `key` (replacing its value in place if present, else
  /// appending). Turns a null into an object. Returns the stored value.
  Value& Set(const std::string& key, Value v);
  /// Array: appends. Turns a null into an array. Returns the stored value.
  Value& Push(Value v);

  /// Object: the value of `key`, or nullptr.
  const Value* Find(const std::string& key) const;
  /// Object: the value of `key`; throws std::out_of_range if absent.
  const Value& operator[](const std::string& key) const;
  /// Array: element i; throws std::out_of_range.
  const Value& operator[](size_t i) const;
  /// Number of elements (array) or members (object), else 0.
  size_t size() const;
  /// Array elements (empty unless an array).
  const std::vector<Value>& elements() const { return array_; }
  /// Object members in insertion order (empty unless an object).
  const std::vector<Member>& members() const { return object_; }

  /// Deep equality (object member order matters; 1 and 1.0 are equal).
  bool operator==(const Value& o) const;
  /// Negation of operator==.
  bool operator!=(const Value& o) const { return !(*this == o); }

 private:
  Type type_ = Type::kNull;
  bool bool_ = false;
  int64_t int_ = 0;
  double number_ = 0;
  std::string string_;
  std::vector<Value> array_;
  std::vector<Member> object_;
};

/// Serialises `v`. `indent` > 0: pretty-printed with that many spaces per level
/// and a trailing newline; `indent` <= 0: compact, one line, no trailing newline.
std::string Dump(const Value& v, int indent = 2);

/// Shortest decimal text that reads back as exactly `d` (locale independent),
/// e.g. 0.1 -> "0.1", 1.0 -> "1"; "null" for a non-finite `d`.
std::string FormatNumber(double d);

/// Parses JSON text (RFC 8259; duplicate keys: the last one wins). Throws
/// vif::InputError(source_name, line, what) on a syntax error.
Value Parse(const std::string& text, const std::string& source_name = "");

/// Reads and parses a JSON file; InputError naming the file (and line) on failure.
Value ReadFile(const std::filesystem::path& path);

/// Writes Dump(v, 2) to `path` atomically (WriteFileAtomically).
void WriteFile(const Value& v, const std::filesystem::path& path);

}  // namespace vif::json

namespace vif {

/// Writes `text` to `path` so that `path` is either left untouched or holds the
/// whole new text: writes `path`.tmp in the same folder, flushes, then renames
/// over `path`. Throws vif::InputError(path, 0, why) when the folder is
/// missing or not writable.
void WriteFileAtomically(const std::filesystem::path& path, const std::string& text);

}  // namespace vif
