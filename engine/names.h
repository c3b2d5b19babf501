#pragma once

// The names of an enum's values, as configs, command lines and reports write them: one table
// per enum gives both directions, and an unknown name is refused with the valid ones listed.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace saa::engine {

template <typename E, std::size_t N>
class Names {
 public:
  constexpr explicit Names(std::array<std::pair<E, std::string_view>, N> table) : table_(table) {}

  /// The name of `e` ("?" for a value the table lacks).
  constexpr std::string_view Of(E e) const {
    for (const auto& [value, name] : table_) {
      if (value == e) return name;
    }
    return "?";
  }
  /// The value of that name; nullopt for any other text.
  constexpr std::optional<E> Find(std::string_view name) const {
    for (const auto& [value, text] : table_) {
      if (text == name) return value;
    }
    return std::nullopt;
  }
  /// "a, b, c": the valid names, for messages.
  std::string Choices() const {
    std::string out;
    for (const auto& [value, name] : table_) out += (out.empty() ? "" : ", ") + std::string(name);
    return out;
  }

 private:
  std::array<std::pair<E, std::string_view>, N> table_;
};

}  // namespace saa::engine
