#pragma once

// Text for a person: printf-style formatting into a std::string, for the verdict lines and
// tables saa prints.

#include <string>

namespace saa::reports {

/// printf's formatting, of any length.
[[gnu::format(printf, 1, 2)]] std::string Format(const char* fmt, ...);

}  // namespace saa::reports
