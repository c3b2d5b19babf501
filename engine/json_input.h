#pragma once

// Every JSON document saa reads from outside (configs, reports, journal lines) passes through
// here: bounded in size and nesting, and strict where nlohmann::json is lenient.

#include <cstddef>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

namespace saa::engine {

/// Input that breaks a rule: a config, report or journal saa will not use. The CLI maps it to
/// exit code 2. what() names the source first: "FILE: /json/pointer = VALUE: rule".
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bounds on one JSON document.
struct JsonLimits {
  std::size_t max_bytes = std::size_t{16} << 20;  ///< configs: 16 MiB is a thousand times the largest shipped
  int max_depth = 64;                             ///< nested arrays and objects; configs use 5
  std::string_view what = "a config";             ///< for messages: "larger than the 16 MiB limit for a config"
};
/// Limits for reports (a million collided encounters listed fit in well under this).
inline constexpr JsonLimits kReportLimits{std::size_t{256} << 20, 64, "a report"};
/// Limits for one journal line (one block of records).
inline constexpr JsonLimits kJournalLineLimits{std::size_t{256} << 20, 16, "a journal line"};

/// `pointer` extended by one reference token, escaped as RFC 6901 says ("~" → "~0", "/" → "~1").
std::string AppendPointerToken(const std::string& pointer, std::string_view token);

/// Parses `text` as one JSON document, stricter than RFC 8259 allows a parser to be: no UTF-8
/// byte-order mark, no duplicate keys in an object, no number beyond a double's range, at most
/// `limits.max_depth` levels of nesting and `limits.max_bytes` bytes. Throws InputError
/// "SOURCE: /pointer: rule" (or "SOURCE: invalid JSON: …" with line and column).
nlohmann::json ParseJsonStrictly(std::string_view text, const std::string& source, const JsonLimits& limits = {});

/// Reads a file (or FIFO) of at most `limits.max_bytes` and parses it with ParseJsonStrictly.
/// A missing, unreadable or oversized file, or a directory, throws InputError naming it.
nlohmann::json ReadJsonFile(const std::string& path, const JsonLimits& limits = {});

/// Reads a whole file of at most `max_bytes`; throws InputError naming it.
std::string ReadTextFile(const std::string& path, std::size_t max_bytes, std::string_view what);

}  // namespace saa::engine
