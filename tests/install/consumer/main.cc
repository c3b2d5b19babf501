// Flies the paper's scenario with guidance through the installed libraries, as saa replay does.

#include <cstdio>

#include <avoiders/avoider.h>
#include <reports/replay.h>

int main() {
  saa::engine::Config c;  // the paper's Section VI scenario
  c.avoider.name = "guidance";
  saa::avoiders::ValidateAvoiderConfig(c, "built-in");
  const saa::engine::RunMetrics m = saa::reports::RunReplay(c);
  std::printf("collision %d min_rd_m %.6f\n", m.collision() ? 1 : 0, m.min_rd_m);
  return m.collision() ? 1 : 0;
}
