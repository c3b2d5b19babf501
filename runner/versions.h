#pragma once

// What built this saa: the version, the commit and the libraries, as report files and
// journals record them.

#include <string>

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

}  // namespace saa::runner
