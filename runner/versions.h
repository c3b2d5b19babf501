#pragma once

// What built this saa: the version, the commit and the libraries, as report files and
// journals record them.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace saa::runner {

/// The tool's version, as in the report files.
std::string ToolVersion();

/// The git commit saa was built from ("…-dirty" with uncommitted changes, "unknown" outside a
/// checkout), as in report files.
const char* ToolCommit();

/// The instruction set the code was generated for (the SAA_SIMD build option): results are the
/// same bits for each.
const char* InstructionSet();

/// What `saa --version` prints: the version, the commit and the libraries saa was built with.
std::string VersionText();

/// A build of saa as journals and reports name it: its version and commit (both empty for a
/// journal written before journals named their build).
struct Build {
  std::string tool_version, tool_commit;
  bool operator==(const Build&) const = default;
  /// "saa 0.3.0 (commit 0123456789ab)", or "a saa that did not record its build".
  std::string Describe() const;
};
/// This build.
Build ThisBuild();
/// A build as journals and reports write it: {"tool_version", "tool_commit"}.
nlohmann::ordered_json BuildJson(const Build& b);
/// Builds as a report's "builds" lists them.
nlohmann::ordered_json BuildsJson(const std::vector<Build>& builds);

}  // namespace saa::runner
