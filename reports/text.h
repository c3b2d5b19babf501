#pragma once

// Text for a person: printf-style formatting into a std::string, for the verdict lines and
// tables saa prints.

#include <string>
#include <string_view>

namespace saa::reports {

/// printf's formatting, of any length.
[[gnu::format(printf, 1, 2)]] std::string Format(const char* fmt, ...);

/// `text` for a cell of a Markdown table: "|" escaped, line breaks as spaces.
std::string MarkdownCell(std::string_view text);

}  // namespace saa::reports
