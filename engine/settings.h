#pragma once

// The settings reader: public API, for saa's own config sections and for avoider plugins
// (avoiders/avoider.h names it SettingsReader). It reads one JSON object into typed fields,
// each checked against its type and rule, remembers every key it was asked about so that
// Finish() can reject the rest (suggesting the nearest), and, while a KeyRecorder is alive,
// documents every key it reads: the generated config reference and JSON Schema come from it.
// Every error is an engine::ConfigError "FILE: /json/pointer = VALUE: RULE".

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/config.h"

namespace saa::engine::settings {

/// A numeric range rule, printed as "must be > 0", "must be in [0, 1]", ...
struct Rule {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool Holds(double v) const;
  std::string Describe() const;
};
inline Rule Any() { return {}; }
inline Rule Gt(double lo) { return {lo, std::numeric_limits<double>::infinity(), true, false}; }
inline Rule Ge(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }
inline Rule Lt(double hi) { return {-std::numeric_limits<double>::infinity(), hi, false, true}; }
inline Rule Between(double lo, double hi) { return {lo, hi, false, false}; }
inline Rule OpenBetween(double lo, double hi) { return {lo, hi, true, true}; }


/// One key as its reader declares it: the source of the generated config reference
/// (docs/config.md) and schema (docs/schemas/config.schema.json).
struct KeyInfo {
  std::string pointer;  ///< "/sim/dt_s"; array elements as "/scenario/objects/*/radius_m"
  std::string type;     ///< number, integer, unsigned, boolean, string, enum, vec2, range, array, object, number_or_null
  nlohmann::json default_value;
  Rule rule;                         ///< numbers, integers and both ends of a range
  std::vector<std::string> choices;  ///< enums
  std::string doc;                   ///< one line: what the key means
  std::string items;                 ///< arrays: "object" (elements documented as /KEY/*/...), "string", "unsigned"
};

/// While one is alive on a thread, every SettingsReader on that thread records each key it
/// reads, with the value it holds before reading (the default). Nests.
class KeyRecorder {
 public:
  KeyRecorder();
  ~KeyRecorder();
  KeyRecorder(const KeyRecorder&) = delete;
  KeyRecorder& operator=(const KeyRecorder&) = delete;
  const std::vector<KeyInfo>& keys() const { return keys_; }
  /// Records `info` (a pointer seen before keeps its first record).
  void Add(KeyInfo info);
  static KeyRecorder* Current();

 private:
  std::vector<KeyInfo> keys_;
  KeyRecorder* previous_;
};

class SettingsReader {
 public:
  /// `j` must be an object, else ConfigError at `pointer`.
  SettingsReader(const nlohmann::json& j, const std::string& file, std::string pointer);

  // Each reads `key` into `v` when the file has it; `doc` is the key's one-line meaning.
  void Number(std::string_view key, double& v, Rule rule, std::string_view doc);
  void Bool(std::string_view key, bool& v, std::string_view doc);
  /// A string of at most `max_length` bytes.
  void String(std::string_view key, std::string& v, std::size_t max_length, std::string_view doc);
  /// An integer (a JSON number without fraction) that satisfies `rule`.
  void Integer(std::string_view key, int& v, Rule rule, std::string_view doc);
  /// A non-negative integer up to 2^64 − 1 (seeds, indices).
  void Unsigned(std::string_view key, std::uint64_t& v, std::string_view doc, Rule rule = Any());
  void OptionalNumber(std::string_view key, std::optional<double>& v, Rule rule, std::string_view doc);
  void Vec2(std::string_view key, Eigen::Vector2d& v, std::string_view doc);
  /// A string naming one of `names`; an unknown name lists the valid ones.
  template <class E>
  void Enum(std::string_view key, E& v, std::initializer_list<std::pair<std::string_view, E>> names, std::string_view doc);
  /// Registers `key` and returns its value, or nullptr when absent (for keys read by hand;
  /// document them with Document).
  const nlohmann::json* Find(std::string_view key);
  /// Records a key read by hand (see KeyRecorder); no effect without a recorder.
  void Document(std::string_view key, std::string type, nlohmann::json default_value, std::string_view doc, Rule rule = Any(),
                std::string items = {}, std::vector<std::string> choices = {}) const;
  /// A sub-object reader for `key` (absent: reads an empty object, so defaults stay).
  SettingsReader Child(std::string_view key, std::string_view doc);
  /// Rejects every key not asked about, suggesting the nearest known one.
  void Finish() const;

  std::string Pointer(std::string_view key) const { return AppendPointerToken(pointer_, key); }
  const std::string& file() const { return file_; }
  /// Throws ConfigError for `key`, quoting the file's value (else `value`) and the rule.
  [[noreturn]] void Fail(std::string_view key, const nlohmann::json& value, const std::string& rule) const;

 private:
  const nlohmann::json& j_;
  std::string file_;
  std::string pointer_;
  std::vector<std::string> known_;
};

[[noreturn]] void FailAt(const std::string& file, const std::string& pointer, const nlohmann::json& value,
                         const std::string& rule);

template <class E>
void SettingsReader::Enum(std::string_view key, E& v, std::initializer_list<std::pair<std::string_view, E>> names,
                        std::string_view doc) {
  if (KeyRecorder::Current()) {
    std::vector<std::string> choices;
    std::string current;
    for (const auto& [name, value] : names) {
      choices.emplace_back(name);
      if (value == v) current = name;
    }
    Document(key, "enum", current, doc, Any(), {}, choices);
  }
  const nlohmann::json* x = Find(key);
  if (!x) return;
  std::string valid;
  for (const auto& [name, value] : names) {
    if (x->is_string() && x->get_ref<const std::string&>() == name) {
      v = value;
      return;
    }
    valid += (valid.empty() ? "\"" : ", \"") + std::string(name) + "\"";
  }
  Fail(key, *x, "must be one of " + valid);
}

}  // namespace saa::engine::settings
