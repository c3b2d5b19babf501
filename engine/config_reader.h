#pragma once

// Internal helper of engine/config.cc: reads one JSON object into typed fields, remembering
// every key it was asked about so that Finish() can reject the rest.

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "engine/config.h"

namespace saa::engine::config_internal {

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

std::string JoinPointer(const std::string& pointer, std::string_view key);

class ObjectReader {
 public:
  /// `j` must be an object, else ConfigError at `pointer`.
  ObjectReader(const nlohmann::json& j, const std::string& file, std::string pointer);

  void Number(std::string_view key, double& v, Rule rule = Any());
  void Bool(std::string_view key, bool& v);
  /// An integer (a JSON number without fraction) that satisfies `rule`.
  void Integer(std::string_view key, int& v, Rule rule = Any());
  /// A non-negative integer up to 2^64 − 1 (seeds, indices).
  void Unsigned(std::string_view key, std::uint64_t& v);
  void OptionalNumber(std::string_view key, std::optional<double>& v, Rule rule = Any());
  void Vec2(std::string_view key, Eigen::Vector2d& v);
  /// A string naming one of `names`; an unknown name lists the valid ones.
  template <class E>
  void Enum(std::string_view key, E& v, std::initializer_list<std::pair<std::string_view, E>> names);
  /// Registers `key` and returns its value, or nullptr when absent.
  const nlohmann::json* Find(std::string_view key);
  /// A sub-object reader for `key` (absent: reads an empty object, so defaults stay).
  ObjectReader Child(std::string_view key);
  /// Rejects every key not asked about, suggesting the nearest known one.
  void Finish() const;

  std::string Pointer(std::string_view key) const { return JoinPointer(pointer_, key); }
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
void ObjectReader::Enum(std::string_view key, E& v, std::initializer_list<std::pair<std::string_view, E>> names) {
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

}  // namespace saa::engine::config_internal
