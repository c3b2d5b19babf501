#include "engine/settings.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace saa::engine::settings {
namespace {

std::string FormatNumber(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

const nlohmann::json& EmptyObject() {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  return kEmpty;
}

}  // namespace

bool Rule::Holds(double v) const {
  if (!std::isfinite(v)) return false;
  const bool lo_ok = lo_open ? v > lo : v >= lo;
  const bool hi_ok = hi_open ? v < hi : v <= hi;
  return lo_ok && hi_ok;
}

std::string Rule::Describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi) {
    return "must be in " + std::string(lo_open ? "(" : "[") + FormatNumber(lo) + ", " + FormatNumber(hi) + (hi_open ? ")" : "]");
  }
  if (has_lo) return std::string("must be ") + (lo_open ? "> " : ">= ") + FormatNumber(lo);
  if (has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + FormatNumber(hi);
  return "must be a finite number";
}

void FailAt(const std::string& file, const std::string& pointer, const nlohmann::json& value, const std::string& rule) {
  std::string where = file + ": " + (pointer.empty() ? "/" : pointer);
  if (!value.is_discarded()) {
    std::string v = value.dump();
    if (v.size() > 80) v = v.substr(0, 72) + " ... " + (value.is_array() ? "]" : value.is_object() ? "}" : "");
    where += " = " + v;
  }
  throw ConfigError(where + ": " + rule, file, pointer.empty() ? "/" : pointer, rule);
}

namespace {
thread_local KeyRecorder* g_recorder = nullptr;

// Array indices become "*": the reference documents an element, not element 0.
std::string Generic(const std::string& pointer) {
  std::string out;
  std::size_t i = 0;
  while (i < pointer.size()) {
    const std::size_t next = pointer.find('/', i + 1);
    const std::string part = pointer.substr(i + 1, next == std::string::npos ? std::string::npos : next - i - 1);
    const bool index = !part.empty() && part.find_first_not_of("0123456789") == std::string::npos;
    out += "/" + (index ? std::string("*") : part);
    i = next == std::string::npos ? pointer.size() : next;
  }
  return out;
}
}  // namespace

KeyRecorder::KeyRecorder() : previous_(g_recorder) { g_recorder = this; }
KeyRecorder::~KeyRecorder() { g_recorder = previous_; }
KeyRecorder* KeyRecorder::Current() { return g_recorder; }

void KeyRecorder::Add(KeyInfo info) {
  for (const KeyInfo& k : keys_) {
    if (k.pointer == info.pointer) return;
  }
  keys_.push_back(std::move(info));
}

void SettingsReader::Document(std::string_view key, std::string type, nlohmann::json default_value, std::string_view doc, Rule rule,
                            std::string items, std::vector<std::string> choices) const {
  if (!g_recorder) return;
  g_recorder->Add({Generic(Pointer(key)), std::move(type), std::move(default_value), rule, std::move(choices), std::string(doc),
                   std::move(items)});
}

SettingsReader::SettingsReader(const nlohmann::json& j, const std::string& file, std::string pointer)
    : j_(j), file_(file), pointer_(std::move(pointer)) {
  if (!j_.is_object()) FailAt(file_, pointer_, j_, "must be an object");
}

const nlohmann::json* SettingsReader::Find(std::string_view key) {
  known_.emplace_back(key);
  const auto it = j_.find(key);
  return it == j_.end() ? nullptr : &*it;
}

void SettingsReader::Fail(std::string_view key, const nlohmann::json& value, const std::string& rule) const {
  // Echo the value as the file spells it, when the key is in the file.
  const auto it = j_.find(key);
  FailAt(file_, Pointer(key), it != j_.end() ? *it : value, rule);
}

void SettingsReader::Number(std::string_view key, double& v, Rule rule, std::string_view doc) {
  Document(key, "number", v, doc, rule);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_number()) Fail(key, *x, "must be a number");
  const double d = x->get<double>();
  if (!rule.Holds(d)) Fail(key, *x, rule.Describe());
  v = d;
}

void SettingsReader::Bool(std::string_view key, bool& v, std::string_view doc) {
  Document(key, "boolean", v, doc);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_boolean()) Fail(key, *x, "must be true or false");
  v = x->get<bool>();
}

void SettingsReader::String(std::string_view key, std::string& v, std::size_t max_length, std::string_view doc) {
  Document(key, "string", v, doc);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_string()) Fail(key, *x, "must be a string");
  if (x->get_ref<const std::string&>().size() > max_length) {
    Fail(key, *x, "must be at most " + std::to_string(max_length) + " bytes long");
  }
  v = x->get<std::string>();
}

void SettingsReader::Integer(std::string_view key, int& v, Rule rule, std::string_view doc) {
  Document(key, "integer", v, doc, rule);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_number_integer()) Fail(key, *x, "must be an integer");
  const auto d = x->get<std::int64_t>();
  if (!rule.Holds(static_cast<double>(d)) || d < std::numeric_limits<int>::min() || d > std::numeric_limits<int>::max()) {
    Fail(key, *x, rule.Describe());
  }
  v = static_cast<int>(d);
}

void SettingsReader::Unsigned(std::string_view key, std::uint64_t& v, std::string_view doc, Rule rule) {
  Document(key, "unsigned", v, doc, rule);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_number_unsigned()) Fail(key, *x, "must be an integer >= 0");
  if (!rule.Holds(x->get<double>())) Fail(key, *x, rule.Describe());
  v = x->get<std::uint64_t>();
}

void SettingsReader::OptionalNumber(std::string_view key, std::optional<double>& v, Rule rule, std::string_view doc) {
  Document(key, "number_or_null", v ? nlohmann::json(*v) : nlohmann::json(nullptr), doc, rule);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (x->is_null()) {
    v.reset();
    return;
  }
  if (!x->is_number()) Fail(key, *x, "must be a number or null");
  const double d = x->get<double>();
  if (!rule.Holds(d)) Fail(key, *x, rule.Describe());
  v = d;
}

void SettingsReader::Vec2(std::string_view key, Eigen::Vector2d& v, std::string_view doc) {
  Document(key, "vec2", nlohmann::json::array({v.x(), v.y()}), doc);
  const nlohmann::json* x = Find(key);
  if (!x) return;
  if (!x->is_array() || x->size() != 2 || !(*x)[0].is_number() || !(*x)[1].is_number()) {
    Fail(key, *x, "must be an array of two numbers [x, y]");
  }
  const Eigen::Vector2d d((*x)[0].get<double>(), (*x)[1].get<double>());
  if (!d.allFinite()) Fail(key, *x, "must be finite");
  v = d;
}

SettingsReader SettingsReader::Child(std::string_view key, std::string_view doc) {
  Document(key, "object", nlohmann::json(nlohmann::json::value_t::discarded), doc);
  const nlohmann::json* x = Find(key);
  return SettingsReader(x ? *x : EmptyObject(), file_, Pointer(key));
}

void SettingsReader::Finish() const {
  for (const auto& [key, value] : j_.items()) {
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    std::string nearest;
    std::size_t best = std::string::npos;
    std::string all;
    for (const std::string& k : known_) {
      if (const std::size_t d = EditDistance(key, k); d < best) best = d, nearest = k;
      all += (all.empty() ? "" : ", ") + k;
    }
    std::string msg = "unknown key";
    if (!nearest.empty()) msg += "; did you mean \"" + nearest + "\"? (known here: " + all + ")";
    FailAt(file_, Pointer(key), nlohmann::json(nlohmann::json::value_t::discarded), msg);
  }
}

}  // namespace saa::engine::settings
