#include "reports/versions.h"

#include <Eigen/Core>
#include <boost/version.hpp>
#include <nlohmann/json.hpp>

#include "avoiders/avoider.h"
#include "reports/replay.h"

namespace saa::reports {

std::string VersionText() {
  const auto num = [](int v) { return std::to_string(v); };
  std::string boost = BOOST_LIB_VERSION;  // "1_74"
  for (char& c : boost) c = c == '_' ? '.' : c;
  return "saa " + ToolVersion() + " (commit " + ToolCommit() + ")\n" + "  Eigen " + num(EIGEN_WORLD_VERSION) + "." +
         num(EIGEN_MAJOR_VERSION) + "." + num(EIGEN_MINOR_VERSION) + "\n" + avoiders::SolverVersions() + "  Boost " + boost +
         "\n" + "  nlohmann-json " + num(NLOHMANN_JSON_VERSION_MAJOR) + "." + num(NLOHMANN_JSON_VERSION_MINOR) + "." +
         num(NLOHMANN_JSON_VERSION_PATCH) + "\n";
}

}  // namespace saa::reports
