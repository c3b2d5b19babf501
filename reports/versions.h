#pragma once

#include <string>

namespace saa::reports {

/// The git commit saa was built from ("…-dirty" with uncommitted changes, "unknown" outside a
/// checkout), as in report files.
const char* ToolCommit();

/// What `saa --version` prints: the version, the commit and the libraries saa was built with.
std::string VersionText();

}  // namespace saa::reports
