#pragma once

// A page for a campaign report (saa.report), an estimate report (saa.estimate) or a
// falsification report (saa.falsify): the numbers a safety engineer compares at a glance, how
// an estimate or a search got there, and the worst encounters flown again.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pages/page.h"
#include "reports/report.h"

namespace saa::pages {

struct ReportPageOptions {
  std::string source;        ///< the report's path, for messages and the commands shown
  std::string records_path;  ///< the campaign's --records file: ranks every encounter by min R_d
  int replays = 2;           ///< worst encounters per avoider flown again and drawn (0: none)
  int listed = 10;           ///< worst encounters listed per avoider
  double replay_rate_hz = 20.0;
};

/// Reads a report file for a page: a saa.report, saa.estimate or saa.falsify of version 1,
/// checked (reports::ReadAnyDocument). Throws engine::InputError naming the file (and the
/// field) for anything else, truncated or damaged.
reports::AnyDocument ReadPageInput(const std::string& path);

/// The page. Throws engine::InputError when a field the page draws is missing or malformed, or
/// when the records are not this campaign's.
Page ReportPage(const reports::AnyDocument& report, const ReportPageOptions& options);

/// The points of an empirical CDF drawn from a report histogram ({lo, width, log10, counts,
/// underflow, overflow}): (x, F) at every bin edge where F changes or stops changing, with F
/// the share of values below x (linear between edges, as within a bin the histogram knows no
/// more). x is 10^edge for a log10 histogram. `source`/`pointer` name it in errors.
struct CdfPoint {
  double x = 0.0, f = 0.0;
};
std::vector<CdfPoint> HistogramCdf(const nlohmann::json& histogram, const std::string& source, const std::string& pointer);

}  // namespace saa::pages
