#pragma once

#include <string>
#include <string_view>

namespace saa::reports {

/// Writes `content` to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed over `path`. A crash leaves either the old file or the new one, never half of one.
/// Throws std::runtime_error naming the path on failure.
void WriteFileAtomically(const std::string& path, std::string_view content);

}  // namespace saa::reports
