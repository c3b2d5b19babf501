#include "runner/versions.h"

#include <Eigen/Core>
#include <boost/version.hpp>
#include <nlohmann/json.hpp>

#include "avoiders/avoider.h"

namespace saa::runner {

std::string ToolVersion() { return SAA_VERSION; }

std::string Build::Describe() const {
  if (tool_version.empty() && tool_commit.empty()) return "a saa that did not record its build";
  return "saa " + tool_version + " (commit " + tool_commit + ")";
}

Build ThisBuild() { return {ToolVersion(), ToolCommit()}; }

nlohmann::ordered_json BuildJson(const Build& b) { return {{"tool_version", b.tool_version}, {"tool_commit", b.tool_commit}}; }

nlohmann::ordered_json BuildsJson(const std::vector<Build>& builds) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const Build& b : builds) out.push_back(BuildJson(b));
  return out;
}

const char* InstructionSet() {
#if defined(SAA_SIMD_AVX2)
  return "x86-64 with AVX2, without FMA (SAA_SIMD)";
#elif defined(__x86_64__)
  return "x86-64 baseline (SAA_SIMD)";
#else
  return "this target's baseline";
#endif
}

std::string VersionText() {
  const auto num = [](int v) { return std::to_string(v); };
  std::string boost = BOOST_LIB_VERSION;  // "1_74"
  for (char& c : boost) c = c == '_' ? '.' : c;
  return "saa " + ToolVersion() + " (commit " + ToolCommit() + ")\n" + "  Eigen " + num(EIGEN_WORLD_VERSION) + "." +
         num(EIGEN_MAJOR_VERSION) + "." + num(EIGEN_MINOR_VERSION) + "\n" + avoiders::SolverVersions() + "  Boost " + boost +
         "\n" + "  nlohmann-json " + num(NLOHMANN_JSON_VERSION_MAJOR) + "." + num(NLOHMANN_JSON_VERSION_MINOR) + "." +
         num(NLOHMANN_JSON_VERSION_PATCH) + "\n" + "  code for " + InstructionSet() + "\n";
}

}  // namespace saa::runner
