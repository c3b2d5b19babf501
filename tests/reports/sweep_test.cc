#include "reports/sweep.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "reports/aggregate.h"

namespace saa::reports {
namespace {

// No worse in both and better in one.
bool Dominates(const std::pair<double, double>& a, const std::pair<double, double>& b) {
  return a.first <= b.first && a.second <= b.second && (a.first < b.first || a.second < b.second);
}

TEST(Sweep, TheParetoFrontIsWhatBruteForceFinds) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 500; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 30);
    std::vector<std::pair<double, double>> xy;
    for (int i = 0; i < n; ++i) {
      // Few distinct values: many ties and equal points; now and then a missing metric.
      const auto v = [&] { return rng() % 13 == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(rng() % 6); };
      xy.emplace_back(v(), v());
    }
    std::vector<std::size_t> brute;
    for (std::size_t i = 0; i < xy.size(); ++i) {
      if (!std::isfinite(xy[i].first) || !std::isfinite(xy[i].second)) continue;
      bool dominated = false;
      for (std::size_t j = 0; j < xy.size(); ++j) {
        dominated = dominated || (std::isfinite(xy[j].first) && std::isfinite(xy[j].second) && Dominates(xy[j], xy[i]));
      }
      if (!dominated) brute.push_back(i);
    }
    std::vector<std::size_t> front = ParetoFront(xy);
    for (std::size_t k = 1; k < front.size(); ++k) EXPECT_LE(xy[front[k - 1]].first, xy[front[k]].first) << "in increasing x";
    std::sort(front.begin(), front.end());
    EXPECT_EQ(front, brute) << "trial " << trial;
  }
}

runner::EncounterRecord Flight(double min_rd_m, std::int64_t interventions, bool collision = false) {
  runner::EncounterRecord r;
  r.min_rd_m = min_rd_m, r.interventions = interventions, r.collision = collision;
  return r;
}

TEST(Sweep, AnInterventionIsUnnecessaryWhenThePilotAlonePassesClearByTheMargin) {
  AvoiderAggregate a;
  a.near_miss_m = 0.5;
  a.AddPilotComparison(Flight(3.0, 1), Flight(0.6, 1));         // the pilot passes clear: unnecessary
  a.AddPilotComparison(Flight(3.0, 2), Flight(0.4, 1));         // the pilot's near miss: needed
  a.AddPilotComparison(Flight(3.0, 1), Flight(-0.2, 1, true));  // the pilot collides: needed
  a.AddPilotComparison(Flight(0.6, 0), Flight(5.0, 0));         // no intervention
  runner::EncounterRecord error = Flight(NAN, 1);
  error.outcome = runner::Outcome::kError;
  a.AddPilotComparison(error, Flight(5.0, 0));  // no flight: not counted
  runner::EncounterRecord diverged = Flight(5.0, 0);
  diverged.outcome = runner::Outcome::kDiverged;
  a.AddPilotComparison(Flight(3.0, 1), diverged);  // the pilot's run failed: needed
  EXPECT_EQ(a.unnecessary, 1u);
  AvoiderAggregate b = a;
  b.Merge(a);
  EXPECT_EQ(b.unnecessary, 2u);
}

}  // namespace
}  // namespace saa::reports
