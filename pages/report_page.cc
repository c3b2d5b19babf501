#include "pages/report_page.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include "engine/json_input.h"
#include "pages/flight.h"
#include "reports/campaign.h"
#include "reports/report.h"
#include "runner/campaign.h"
#include "runner/cause.h"
#include "runner/record.h"
#include "sampler/sampler.h"

namespace saa::pages {
namespace {

using engine::InputError;
using json = nlohmann::ordered_json;
using njson = nlohmann::json;

[[noreturn]] void Fail(const std::string& source, const std::string& pointer, const std::string& rule) {
  throw InputError(source + ": " + pointer + ": " + rule);
}

const njson& At(const njson& parent, const std::string& key, const std::string& source, const std::string& pointer) {
  if (!parent.is_object() || !parent.contains(key)) Fail(source, pointer + "/" + key, "missing");
  return parent.at(key);
}

double Number(const njson& parent, const std::string& key, const std::string& source, const std::string& pointer) {
  const njson& v = At(parent, key, source, pointer);
  if (v.is_null()) return std::nan("");
  if (!v.is_number()) Fail(source, pointer + "/" + key, "must be a number, not " + v.dump());
  return v.get<double>();
}

// A string field for a caption: "?" when absent or not a string.
std::string Text(const njson& parent, const char* key) {
  const auto it = parent.find(key);
  return it != parent.end() && it->is_string() ? it->get<std::string>() : "?";
}

bool IsCount(const njson& v) { return v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0); }

std::uint64_t Count(const njson& parent, const std::string& key, const std::string& source, const std::string& pointer) {
  const njson& v = At(parent, key, source, pointer);
  if (!IsCount(v)) Fail(source, pointer + "/" + key, "must be an integer >= 0, not " + v.dump());
  return v.get<std::uint64_t>();
}

json Field(const std::string& field, const std::string& type, const json& title) {
  return {{"field", field}, {"type", type}, {"title", title}};
}

const char* kSchema = "https://vega.github.io/schema/vega-lite/v5.json";

// Avoiders keep the report's order and one colour each, in every figure.
json AvoiderColor(const json& avoiders) {
  return {{"field", "avoider"}, {"type", "nominal"}, {"title", "avoider"}, {"scale", {{"domain", avoiders}, {"scheme", "tableau10"}}}};
}
json AvoiderAxis(const json& avoiders) {
  return {{"field", "avoider"}, {"type", "nominal"}, {"title", nullptr}, {"sort", avoiders}};
}

json CdfSpec(const std::string& data, const std::string& mark, const std::string& x_title, bool log_x,
             const std::vector<std::pair<double, std::string>>& rules, const json& avoiders) {
  json x = Field("x", "quantitative", x_title);
  if (log_x) x["scale"] = {{"type", "log"}};
  json layer = json::array();
  layer.push_back({{"data", {{"name", data}}},
                   {"mark", {{"type", "line"}, {"name", mark}, {"interpolate", "linear"}}},
                   {"encoding", {{"x", x}, {"y", Field("f", "quantitative", "share of runs below x")},
                                 {"color", AvoiderColor(avoiders)},
                                 {"tooltip", json::array({Field("avoider", "nominal", "avoider"), Field("x", "quantitative", x_title),
                                                          {{"field", "f"}, {"type", "quantitative"}, {"title", "F(x)"}, {"format", ".4f"}}})}}}});
  if (!rules.empty()) {
    json values = json::array();
    for (const auto& [v, label] : rules) values.push_back({{"x", v}, {"label", label}});
    layer.push_back({{"data", {{"values", values}}},
                     {"mark", {{"type", "rule"}, {"strokeDash", {4, 3}}, {"color", "#777"}}},
                     {"encoding", {{"x", {{"field", "x"}, {"type", "quantitative"}}}, {"tooltip", json::array({Field("label", "nominal", "")})}}}});
  }
  return {{"$schema", kSchema}, {"width", 560}, {"height", 260}, {"layer", layer}};
}

// The interval chart: a point per avoider with its 95 % interval.
json IntervalSpec(const std::string& data, const std::string& mark, const std::string& value_title, const std::string& scale,
                  double rule_at, const json& avoiders) {
  json x = Field("value", "quantitative", value_title);
  x["scale"] = {{"type", scale}};
  json layer = json::array(
      {{{"mark", {{"type", "rule"}, {"name", mark + "_intervals"}, {"strokeWidth", 2}}},
        {"encoding", {{"y", AvoiderAxis(avoiders)}, {"x", Field("lo", "quantitative", value_title)}, {"x2", {{"field", "hi"}}},
                      {"color", AvoiderColor(avoiders)}}}},
       {{"mark", {{"type", "point"}, {"name", mark}, {"filled", true}, {"size", 60}}},
        {"encoding", {{"y", AvoiderAxis(avoiders)}, {"x", x}, {"color", AvoiderColor(avoiders)},
                      {"tooltip", json::array({Field("avoider", "nominal", "avoider"), Field("value", "quantitative", value_title),
                                               Field("lo", "quantitative", "95% low"), Field("hi", "quantitative", "95% high"),
                                               Field("detail", "nominal", "")})}}}}});
  if (std::isfinite(rule_at)) {
    layer.push_back({{"data", {{"values", {{{"x", rule_at}}}}}},
                     {"mark", {{"type", "rule"}, {"strokeDash", {4, 3}}, {"color", "#777"}}},
                     {"encoding", {{"x", {{"field", "x"}, {"type", "quantitative"}}}}}});
  }
  json x_axis = x;
  x_axis["title"] = value_title;
  layer[0]["encoding"]["x"]["scale"] = x["scale"];
  return {{"$schema", kSchema}, {"width", 560}, {"data", {{"name", data}}}, {"layer", layer}};
}

struct Worst {
  std::uint64_t encounter = 0;
  double min_rd_m = std::nan("");
  runner::Outcome outcome = runner::Outcome::kOk;
  bool collision = false;
  std::string cause{};  ///< empty for a run that needs none (or a record of saa before 0.4.0)
};

// The records of the campaign, per avoider, worst first (errors and divergences before all).
std::map<std::string, std::vector<Worst>> ReadRecords(const std::string& path, const njson& report) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read the records file");
  std::map<std::string, std::vector<Worst>> by;
  std::set<std::pair<std::string, std::uint64_t>> seen;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    const std::string where = path + ":" + std::to_string(n);
    njson r;
    try {
      r = njson::parse(line);
    } catch (const njson::exception& e) {
      throw InputError(where + ": not a JSON record: " + e.what());
    }
    const std::string avoider = At(r, "avoider", where, "").is_string() ? r["avoider"].get<std::string>() : "";
    if (!report["avoiders"].contains(avoider)) Fail(where, "/avoider", "\"" + avoider + "\" is not an avoider of the report");
    Worst w;
    w.encounter = Count(r, "encounter", where, "");
    w.min_rd_m = Number(r, "min_rd_m", where, "");
    if (std::isnan(w.min_rd_m)) w.min_rd_m = INFINITY;  // null: nothing in the scene (or no value); never the worst
    const std::optional<runner::Outcome> outcome =
        runner::ParseOutcome(At(r, "outcome", where, "").is_string() ? r["outcome"].get<std::string>() : "");
    if (!outcome) Fail(where, "/outcome", "must be \"ok\", \"diverged\" or \"error\"");
    w.outcome = *outcome;
    w.collision = At(r, "collision", where, "").is_boolean() && r["collision"].get<bool>();
    if (r.contains("cause") && r["cause"].is_string()) w.cause = r["cause"].get<std::string>();
    if (!seen.insert({avoider, w.encounter}).second) {
      Fail(where, "/encounter", std::to_string(w.encounter) + " for " + avoider + " twice: not one campaign's records");
    }
    by[avoider].push_back(w);
  }
  for (const auto& [name, a] : report["avoiders"].items()) {
    const std::uint64_t runs = a["runs"].get<std::uint64_t>();
    if (by[name].size() != runs) {
      throw InputError(path + ": holds " + std::to_string(by[name].size()) + " records of " + name + ", the report " +
                       std::to_string(runs) + ": not this report's records");
    }
  }
  for (auto& [name, list] : by) {
    std::stable_sort(list.begin(), list.end(), [](const Worst& a, const Worst& b) {
      const bool fa = a.outcome != runner::Outcome::kOk, fb = b.outcome != runner::Outcome::kOk;
      if (fa != fb) return fa;
      if (fa) return a.encounter < b.encounter;
      return a.min_rd_m < b.min_rd_m || (a.min_rd_m == b.min_rd_m && a.encounter < b.encounter);
    });
  }
  return by;
}

std::string Quote(const std::string& s) {
  if (s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-./=:,+@%") == std::string::npos) {
    return s;
  }
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// A name as an element id and file name: letters, digits and _ only.
std::string Identifier(const std::string& name) {
  std::string out;
  for (char c : name) out += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return out;
}

// The command that rebuilds encounter k of the report at `src` and replays it with `avoider`, as HTML.
std::string ReplayCommand(const std::string& src, std::uint64_t k, const std::string& avoider) {
  const std::string n = std::to_string(k);
  return "saa sample " + Escape(Quote(src)) + " --encounter " + n + " &gt; encounter_" + n + ".json &amp;&amp; saa replay encounter_" +
         n + ".json --avoider " + Escape(Quote(avoider)) + " --html encounter_" + n + ".html";
}

std::string Rate(double v) { return std::isfinite(v) ? Num(v, 4) : "–"; }

// The decision list's order, for the colours and the legend (docs/failures.md).
json CauseDomain() {
  json domain = json::array();
  for (int i = 0; i < runner::kCauses; ++i) domain.push_back(std::string(runner::ToString(static_cast<runner::Cause>(i))));
  domain.push_back("unattributed");
  return domain;
}

Section WhySection(const json& causes, const json& breakdown, const json& warning,
                   const std::map<std::string, std::vector<std::string>>& sensitivity_rows, const json& names, Page& page) {
  page.AddData({{"report_causes", causes}, {"report_class_rates", breakdown}, {"report_warning_cdf", warning}});
  Section why{"Why it fails",
              "<p>Every counted collision and near miss has one cause, from the decision list of docs/failures.md; "
              "the records hold each run's cause and its evidence.</p>\n",
              {},
              ""};
  why.figures.push_back({"causes",
                         "Causes of the counted collisions and of the near misses, per avoider",
                         {{"$schema", kSchema},
                          {"data", {{"name", "report_causes"}}},
                          {"mark", {{"type", "bar"}, {"name", "cause_bars"}}},
                          {"width", 270},
                          {"encoding",
                           {{"y", AvoiderAxis(names)},
                            {"x", {{"field", "count"}, {"type", "quantitative"}, {"title", "runs"}, {"stack", "zero"}}},
                            {"column", {{"field", "kind"}, {"type", "nominal"}, {"title", nullptr}}},
                            {"color",
                             {{"field", "cause"},
                              {"type", "nominal"},
                              {"title", "cause"},
                              {"scale", {{"domain", CauseDomain()}, {"scheme", "category10"}}}}},
                            {"tooltip", json::array({Field("avoider", "nominal", "avoider"), Field("cause", "nominal", "cause"),
                                                     Field("kind", "nominal", ""), Field("count", "quantitative", "runs")})}}}}});
  if (!breakdown.empty()) {
    json layer =
        json::array({{{"mark", {{"type", "rule"}, {"name", "class_rate_intervals"}, {"strokeWidth", 2}}},
                      {"encoding",
                       {{"y", {{"field", "group"}, {"type", "nominal"}, {"title", nullptr}}},
                        {"yOffset", {{"field", "avoider"}, {"sort", names}}},
                        {"x", Field("lo", "quantitative", "collision rate given the class")},
                        {"x2", {{"field", "hi"}}},
                        {"color", AvoiderColor(names)}}}},
                     {{"mark", {{"type", "point"}, {"name", "class_rates"}, {"filled", true}, {"size", 40}}},
                      {"encoding",
                       {{"y", {{"field", "group"}, {"type", "nominal"}, {"title", nullptr}}},
                        {"yOffset", {{"field", "avoider"}, {"sort", names}}},
                        {"x", {{"field", "value"}, {"type", "quantitative"}, {"scale", {{"type", "sqrt"}}}}},
                        {"color", AvoiderColor(names)},
                        {"tooltip", json::array({Field("avoider", "nominal", "avoider"), Field("group", "nominal", "class"),
                                                 Field("value", "quantitative", "rate"), Field("lo", "quantitative", "95% low"),
                                                 Field("hi", "quantitative", "95% high"), Field("detail", "nominal", "")})}}}}});
    layer[0]["encoding"]["x"]["scale"] = {{"type", "sqrt"}};
    why.figures.push_back({"class_rates",
                           "Collision rate given the critical object's class, with its 95 % interval (square-root axis)",
                           {{"$schema", kSchema}, {"width", 560}, {"data", {{"name", "report_class_rates"}}}, {"layer", layer}}});
  }
  if (!warning.empty()) {
    why.figures.push_back({"warning_cdf", "Warning time of the counted collisions: contact minus alert",
                           CdfSpec("report_warning_cdf", "warning_cdf", "warning (s)", false, {}, names)});
  }
  std::string table;
  for (const auto& [name, rows] : sensitivity_rows) {
    for (const std::string& row : rows) table += row;
  }
  if (!table.empty()) {
    why.html_after +=
        "<p>The model's components whose distribution over the collisions differs most from that over every run "
        "(Kullback–Leibler divergence of the standard coordinate; at least ten collisions; what it does and does not "
        "mean: docs/failures.md, Sensitivity):</p>\n<table class=\"worst\"><tr><th>avoider</th><th>component</th>"
        "<th>divergence</th><th>collisions</th><th>how</th></tr>\n" +
        table + "</table>\n";
  }
  return why;
}

Page CampaignPage(const njson& r, const ReportPageOptions& o) {
  const std::string& src = o.source;
  const sampler::CampaignConfig campaign = sampler::CampaignFromJson(At(r, "config", src, ""), src + " (its config)");
  if (runner::CampaignHash(campaign) != r["campaign_hash"].get<std::string>()) {
    Fail(src, "/campaign_hash", "does not match the report's config: the report was edited");
  }
  const std::string perception(engine::ToString(campaign.base.perception.mode));
  std::string subtitle = "Campaign <code>" + Escape(r["campaign_hash"].get<std::string>()) + "</code>, seed " +
                         std::to_string(r["seed"].get<std::uint64_t>()) + ", " +
                         std::to_string(r["encounters"].get<std::uint64_t>()) + " encounters";
  if (r.contains("complete") && r["complete"].is_boolean() && !r["complete"].get<bool>()) {
    subtitle += " (<b>incomplete</b>: " + Escape((r.contains("covered_ranges") ? r["covered_ranges"].dump() : std::string("?"))) + " covered)";
  }
  subtitle += ", " + Escape(perception) + " perception; saa " + Escape(Text(r, "tool_version")) + " (" +
              Escape(Text(r, "tool_commit")) + ")";
  Page page("saa campaign report: " + src, subtitle);

  const njson& avoiders = r["avoiders"];
  // The campaign's order (the JSON object of avoiders is read sorted by name).
  std::vector<std::string> names;
  for (const std::string& name : campaign.avoiders) {
    if (avoiders.contains(name)) names.push_back(name);
  }
  for (const auto& [name, a] : avoiders.items()) {
    if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
  }
  json rates = json::array(), rr = json::array(), min_rd = json::array(), overshoot = json::array(), solve = json::array(),
       statuses = json::array(), causes = json::array(), breakdown = json::array(), warning = json::array();
  std::map<std::string, std::vector<std::string>> sensitivity_rows;
  std::string table =
      "<div class=\"wide\"><table class=\"summary\"><tr><th>avoider</th><th>runs</th><th>collisions</th><th>rate</th><th>95% "
      "interval</th>"
      "<th>near misses</th>"
      "<th>upper 95%</th><th>risk ratio vs none</th><th>induced / resolved</th><th>McNemar p</th>"
      "<th>min R_d p01 / p05 / p50 (m)</th><th>overshoot p95 / max (m/s)</th><th>solve p50 / p99 / max (µs)</th>"
      "<th>diverged / errors</th></tr>\n";
  double near_miss_m = std::numeric_limits<double>::quiet_NaN();
  for (const std::string& name : names) {
    const njson& a = avoiders[name];
    const std::string at = "/avoiders/" + name;
    const std::uint64_t runs = Count(a, "runs", src, at), collisions = Count(a, "collisions", src, at);
    // Diverged or failed runs count as collisions in the rate (reports before 0.3.0 have none).
    const std::uint64_t failed = a.contains("failed_runs") ? Count(a, "failed_runs", src, at) : 0;
    const std::string counted = std::to_string(collisions) + (failed ? " + " + std::to_string(failed) + " failed" : "");
    const double rate = Number(a, "collision_rate", src, at);
    // Near misses: 0 <= min R_d < the margin (reports before 0.3.0 have none).
    std::string near = "–";
    if (a.contains("near_misses")) {
      near = std::to_string(Count(a, "near_misses", src, at));
      near_miss_m = Number(a, "near_miss_m", src, at);  // the campaign's: one for every avoider
    }
    const njson& ci = At(a, "collision_rate_ci95", src, at);
    if (!ci.is_array() || ci.size() != 2 || !ci[0].is_number() || !ci[1].is_number()) {
      Fail(src, at + "/collision_rate_ci95", "must be [low, high]");
    }
    rates.push_back(
        {{"avoider", name}, {"value", rate}, {"lo", ci[0]}, {"hi", ci[1]}, {"detail", counted + " of " + std::to_string(runs)}});
    std::string rr_cell = "–", paired = "–", mcnemar = "–";
    if (a.contains("risk_ratio_vs_none") && a["risk_ratio_vs_none"].is_object()) {
      const njson& q = a["risk_ratio_vs_none"];
      const double v = Number(q, "value", src, at + "/risk_ratio_vs_none");
      const njson& qci = At(q, "ci95", src, at + "/risk_ratio_vs_none");
      if (std::isfinite(v) && qci.is_array() && qci.size() == 2 && qci[0].is_number() && qci[1].is_number()) {
        rr.push_back({{"avoider", name}, {"value", v}, {"lo", qci[0]}, {"hi", qci[1]}, {"detail", "vs none"}});
        rr_cell = Num(v, 3) + " [" + Num(qci[0].get<double>(), 3) + ",&nbsp;" + Num(qci[1].get<double>(), 3) + "]";
      }
      paired = std::to_string(Count(a, "induced_collisions", src, at)) + " / " + std::to_string(Count(a, "resolved_collisions", src, at));
      mcnemar = Num(Number(a, "mcnemar_p_vs_none", src, at), 3);
    }
    const njson& mr = At(a, "min_rd_m", src, at);
    const njson& ov = At(a, "velocity_overshoot_mps", src, at);
    const njson& st = At(a, "solve_time_us", src, at);
    for (const CdfPoint& p : HistogramCdf(At(mr, "histogram", src, at + "/min_rd_m"), src, at + "/min_rd_m/histogram")) {
      min_rd.push_back({{"avoider", name}, {"x", p.x}, {"f", p.f}});
    }
    if (Count(ov, "runs_with_avoid", src, at + "/velocity_overshoot_mps") > 0) {
      for (const CdfPoint& p : HistogramCdf(At(ov, "histogram", src, at + "/velocity_overshoot_mps"), src,
                                            at + "/velocity_overshoot_mps/histogram")) {
        overshoot.push_back({{"avoider", name}, {"x", p.x}, {"f", p.f}});
      }
    }
    const std::vector<CdfPoint> solve_cdf = HistogramCdf(At(st, "histogram", src, at + "/solve_time_us"), src, at + "/solve_time_us/histogram");
    for (const CdfPoint& p : solve_cdf) solve.push_back({{"avoider", name}, {"x", p.x}, {"f", p.f}});
    // Why it fails: causes, the class breakdown, warning times and the sensitivity ranking
    // (reports before 0.4.0 have none of them).
    if (a.contains("causes") && a["causes"].is_object()) {
      for (const auto& [cause, c] : a["causes"].items()) {
        const std::string where = at + "/causes/" + cause;
        causes.push_back(
            {{"avoider", name}, {"cause", cause}, {"kind", "collisions"}, {"count", Count(c, "collisions", src, where)}});
        causes.push_back(
            {{"avoider", name}, {"cause", cause}, {"kind", "near misses"}, {"count", Count(c, "near_misses", src, where)}});
      }
    }
    if (a.contains("breakdowns") && a["breakdowns"].is_object() && a["breakdowns"].contains("object_class")) {
      for (const auto& [group, g] : a["breakdowns"]["object_class"].items()) {
        const std::string where = at + "/breakdowns/object_class/" + group;
        const njson& gci = At(g, "collision_rate_ci95", src, where);
        if (!gci.is_array() || gci.size() != 2 || !gci[0].is_number() || !gci[1].is_number())
          Fail(src, where, "must hold [low, high]");
        if (Count(g, "runs", src, where) == 0) continue;
        breakdown.push_back({{"avoider", name},
                             {"group", group},
                             {"value", Number(g, "collision_rate", src, where)},
                             {"lo", gci[0]},
                             {"hi", gci[1]},
                             {"detail", std::to_string(Count(g, "collisions", src, where)) + " of " +
                                            std::to_string(Count(g, "runs", src, where))}});
      }
    }
    if (a.contains("warning_time_s") && a["warning_time_s"].is_object() &&
        Count(a["warning_time_s"], "runs", src, at + "/warning_time_s") > 0) {
      for (const CdfPoint& p : HistogramCdf(At(a["warning_time_s"], "histogram", src, at + "/warning_time_s"), src,
                                            at + "/warning_time_s/histogram")) {
        warning.push_back({{"avoider", name}, {"x", p.x}, {"f", p.f}});
      }
    }
    if (a.contains("sensitivity") && a["sensitivity"].is_object() && a["sensitivity"].contains("ranking")) {
      for (const njson& c : a["sensitivity"]["ranking"]) {
        if (sensitivity_rows[name].size() >= 3) break;
        std::string how = "–";
        if (c.contains("shift") && c["shift"].is_number()) {
          how = "mean shift " + Num(c["shift"].get<double>(), 3) + " sd, spread ×" +
                (c["sd_ratio"].is_number() ? Num(c["sd_ratio"].get<double>(), 3) : std::string("–"));
        } else if (c.contains("shares")) {
          how = "category shares (all → collisions):";
          for (const auto& [k, sh] : c["shares"].items()) {
            how += " " + Escape(k) + ": " + Num(sh["all"].get<double>(), 2) + "→" + Num(sh["collisions"].get<double>(), 2);
          }
        }
        sensitivity_rows[name].push_back(
            "<tr><td>" + Escape(name) + "</td><td><code>" + Escape(c["component"].get<std::string>()) + "</code></td><td>" +
            Num(c["distance"].get<double>(), 3) + "</td><td>" + std::to_string(c["collisions"].get<std::uint64_t>()) + " of " +
            std::to_string(c["runs"].get<std::uint64_t>()) + "</td><td>" + how + "</td></tr>\n");
      }
    }
    const njson& ss = At(a, "solver_statuses", src, at);
    if (!ss.is_object()) Fail(src, at + "/solver_statuses", "must be an object");
    for (const auto& [status, count] : ss.items()) {
      if (!IsCount(count)) Fail(src, at + "/solver_statuses/" + status, "must be a count");
      statuses.push_back({{"avoider", name}, {"status", status}, {"count", count}});
    }
    table += "<tr><td>" + Escape(name) + "</td><td>" + std::to_string(runs) + "</td><td>" + counted + "</td><td>" + Rate(rate) +
             "</td><td>[" + Rate(ci[0].get<double>()) + ",&nbsp;" + Rate(ci[1].get<double>()) + "]</td><td>" + near +
             "</td><td>" + Rate(Number(a, "collision_rate_upper95", src, at)) + "</td><td>" + rr_cell + "</td><td>" + paired +
             "</td><td>" + mcnemar + "</td><td>" + Num(Number(mr, "p01", src, at + "/min_rd_m"), 3) + " / " +
             Num(Number(mr, "p05", src, at + "/min_rd_m"), 3) + " / " + Num(Number(mr, "p50", src, at + "/min_rd_m"), 3) +
             "</td><td>" + Num(Number(ov, "p95", src, at + "/velocity_overshoot_mps"), 3) + " / " +
             Num(Number(ov, "max", src, at + "/velocity_overshoot_mps"), 3) + "</td><td>" +
             Num(Number(st, "p50", src, at + "/solve_time_us"), 3) + " / " +
             Num(Number(st, "p99", src, at + "/solve_time_us"), 3) + " / " +
             Num(Number(st, "max", src, at + "/solve_time_us"), 3) + "</td><td>" + std::to_string(Count(a, "diverged", src, at)) +
             " / " + std::to_string(Count(a, "errors", src, at)) + "</td></tr>\n";
  }
  table += "</table></div>\n";
  if (std::isfinite(near_miss_m)) {
    table += "<p>Near misses: runs that stayed clear by less than " + Num(near_miss_m, 3) + " m (0 ≤ min R_d &lt; " +
             Num(near_miss_m, 3) + " m). Diverged and failed runs count as collisions.</p>\n";
  }
  page.AddData({{"report_rates", rates}, {"report_risk_ratio", rr}, {"report_min_rd_cdf", min_rd},
                {"report_overshoot_cdf", overshoot}, {"report_solve_cdf", solve}, {"report_statuses", statuses}});

  page.Add({"Summary",
            "<p>Rates are per encounter, with exact (Clopper–Pearson) 95 % intervals; the risk ratio and McNemar's test pair "
            "each avoider with <code>none</code> on the same encounters (docs/outputs.md).</p>\n" + table,
            {}, ""});
  Section rate{"Collision rate", "", {}, ""};
  rate.figures.push_back({"collision_rate", "Collision rate per encounter, with its 95 % interval (square-root axis)",
                          IntervalSpec("report_rates", "collision_rates", "collision rate", "sqrt", std::nan(""), names)});
  if (!rr.empty()) {
    rate.figures.push_back({"risk_ratio", "Risk ratio against flying with no avoider, with its 95 % interval (log axis)",
                            IntervalSpec("report_risk_ratio", "risk_ratios", "risk ratio vs none", "log", 1.0, names)});
  }
  page.Add(rate);
  if (!causes.empty()) page.Add(WhySection(causes, breakdown, warning, sensitivity_rows, names, page));
  page.Add({"Separation and speed", "<p>Empirical CDFs drawn from the report's histograms (linear within a bin). "
                                    "The CDF of min R_d at 0 is the collision rate.</p>\n",
            {{"min_rd_cdf", "Minimum separation R_d per encounter",
              CdfSpec("report_min_rd_cdf", "min_rd_cdf", "min R_d (m)", false, {{0.0, "collision: R_d < 0"}}, names)},
             {"overshoot_cdf", "Velocity overshoot in AVOID: peak speed − r_max",
              CdfSpec("report_overshoot_cdf", "overshoot_cdf", "overshoot (m/s)", false, {{0.0, "r_max"}}, names)}},
            ""});
  Section solver{"Solver", "", {}, ""};
  if (!solve.empty()) {
    solver.figures.push_back({"solve_time_cdf", "Time per avoider command (solve), all commands of all runs",
                              CdfSpec("report_solve_cdf", "solve_time_cdf", "solve time (µs)", true, {}, names)});
  }
  if (!statuses.empty()) {
    solver.figures.push_back(
        {"solver_statuses", "Solver statuses, all solves of all runs",
         {{"$schema", kSchema}, {"width", 560}, {"data", {{"name", "report_statuses"}}},
          {"mark", {{"type", "bar"}, {"name", "status_bars"}}},
          {"encoding", {{"y", AvoiderAxis(names)}, {"x", {{"field", "count"}, {"type", "quantitative"}, {"title", "solves"}, {"stack", "normalize"}}},
                        {"color", Field("status", "nominal", "status")},
                        {"tooltip", json::array({Field("avoider", "nominal", "avoider"), Field("status", "nominal", "status"),
                                                 Field("count", "quantitative", "solves")})}}}}});
  }
  if (solver.figures.empty()) solver.html = "<p>No avoider of this campaign solves anything.</p>\n";
  page.Add(solver);

  // The worst encounters: from the records (every encounter ranked), else the collisions.
  std::map<std::string, std::vector<Worst>> worst;
  const bool ranked = !o.records_path.empty();
  if (ranked) {
    worst = ReadRecords(o.records_path, r);
  } else {
    for (const std::string& name : names) {
      for (const njson& k : avoiders[name]["collided_encounters"]) {
        if (worst[name].size() >= static_cast<std::size_t>(o.listed)) break;
        worst[name].push_back({k.get<std::uint64_t>(), std::nan(""), runner::Outcome::kOk, true});
      }
    }
  }
  std::string intro = ranked ? "<p>Ranked by min R_d from the records <code>" + Escape(o.records_path) +
                                   "</code>; runs that diverged or failed come first.</p>\n"
                             : "<p>The first collisions of each avoider by encounter index (give <code>--records</code> to rank "
                               "every encounter by min R_d). Each command rebuilds the encounter and replays it.</p>\n";
  page.Add({"Worst encounters", intro, {}, ""});
  for (const std::string& name : names) {
    std::vector<Worst>& list = worst[name];
    std::string cause_rows;
    if (ranked) {  // each cause's worst run, with the command that replays it
      std::set<std::string> shown;
      std::string rows;
      for (const Worst& w : list) {
        if (w.cause.empty() || !shown.insert(w.cause).second) continue;
        const std::string k = std::to_string(w.encounter);
        rows += "<tr><td>" + Escape(w.cause) + "</td><td>" + k + "</td><td>" + Num(w.min_rd_m, 5) + "</td><td class=\"cmd\">" +
                ReplayCommand(src, w.encounter, name) + "</td></tr>\n";
      }
      if (!rows.empty()) {
        cause_rows +=
            "<p>Each cause's worst run:</p>\n<table class=\"worst\"><tr><th>cause</th><th>encounter</th><th>min R_d (m)</th>"
            "<th>replay it</th></tr>\n" +
            rows + "</table>\n";
      }
    }
    if (list.size() > static_cast<std::size_t>(o.listed)) list.resize(static_cast<std::size_t>(o.listed));
    // Flown again once each: the few drawn below (their min R_d fills the table when unranked).
    std::vector<Flight> flights;
    for (std::size_t i = 0; i < list.size() && i < static_cast<std::size_t>(o.replays); ++i) {
      engine::Config e = sampler::SampleEncounter(campaign, list[i].encounter);
      e.avoider.name = name;
      flights.push_back(FlyAndRecord(e, o.replay_rate_hz));
      if (!ranked) list[i].min_rd_m = flights.back().metrics.min_rd_m;
    }
    std::string h = cause_rows;
    h += "<table class=\"worst\"><tr><th>encounter</th><th>min R_d (m)</th><th>outcome</th><th>replay it</th></tr>\n";
    for (const Worst& w : list) {
      const std::string k = std::to_string(w.encounter);
      h += "<tr><td>" + k + "</td><td>" + Num(w.min_rd_m, 5) + "</td><td>" +
           Escape(w.outcome == runner::Outcome::kOk ? (w.collision ? "collision" : "ok") : std::string(runner::ToString(w.outcome))) +
           "</td><td class=\"cmd\">" + ReplayCommand(src, w.encounter, name) + "</td></tr>\n";
    }
    if (list.empty()) h += "<tr><td colspan=\"4\">" + std::string(ranked ? "no runs" : "no collisions") + "</td></tr>\n";
    h += "</table>\n";
    page.Add({name + ": worst encounters", h, {}, ""});
    for (std::size_t i = 0; i < flights.size(); ++i) {
      const std::string id = "worst_" + Identifier(name) + "_" + std::to_string(list[i].encounter);
      page.AddData(FlightDatasets(flights[i], id));
      page.Add(FlightSection(flights[i], id, name + ", encounter " + std::to_string(list[i].encounter),
                             "<p>Flown again from the report's config: encounter " + std::to_string(list[i].encounter) +
                                 " depends only on the seed and its index.</p>\n"));
    }
  }
  return page;
}

Page EstimatePage(const njson& r, const ReportPageOptions& o) {
  const std::string& src = o.source;
  const std::string avoider = r["avoider"], method = r["method"];
  const double p = Number(r, "p", src, ""), upper = Number(r, "upper95", src, "");
  std::string subtitle = "Estimate of " + Escape(avoider) + "'s collision probability per encounter by " + Escape(method) + ", " +
                         std::to_string(r["runs"].get<std::uint64_t>()) + " runs; saa " +
                         Escape(Text(r, "tool_version"));
  Page page("saa estimate report: " + src, subtitle);
  std::string table = "<table class=\"summary\"><tr><th>avoider</th><th>method</th><th>p</th><th>95% interval</th><th>upper 95%</th>"
                      "<th>relative error</th><th>runs</th><th>failures</th><th>reliable</th></tr>\n";
  json interval = json::array();
  const njson& ci = At(r, "ci95", src, "");
  if (ci.is_array() && ci.size() == 2 && ci[0].is_number() && ci[1].is_number()) {
    interval.push_back({{"avoider", avoider}, {"value", p}, {"lo", ci[0]}, {"hi", ci[1]}, {"detail", method}});
  }
  table += "<tr><td>" + Escape(avoider) + "</td><td>" + Escape(method) + "</td><td>" + Num(p, 4) + "</td><td>" +
           (interval.empty() ? "–" : "[" + Num(ci[0].get<double>(), 4) + ", " + Num(ci[1].get<double>(), 4) + "]") + "</td><td>" +
           Num(upper, 4) + "</td><td>" + Num(Number(r, "relative_error", src, ""), 3) + "</td><td>" +
           std::to_string(r["runs"].get<std::uint64_t>()) + "</td><td>" + std::to_string(Count(r, "failures", src, "")) +
           "</td><td>" + (r["reliable"].get<bool>() ? "yes" : "<b>no</b>") + "</td></tr>\n</table>\n";
  const njson& warnings = At(r, "warnings", src, "");
  if (warnings.is_array()) {
    for (const njson& w : warnings) table += "<p class=\"error\">" + Escape(w.is_string() ? w.get<std::string>() : w.dump()) + "</p>\n";
  }
  if (const auto notes = r.find("notes"); notes != r.end() && notes->is_array()) {  // reports before notes have none
    for (const njson& n : *notes) table += "<p>" + Escape(n.is_string() ? n.get<std::string>() : n.dump()) + "</p>\n";
  }
  json stages = json::array();
  const njson& st = At(r, "stages", src, "");
  if (!st.is_array()) Fail(src, "/stages", "must be an array");
  for (std::size_t i = 0; i < st.size(); ++i) {
    const std::string at = "/stages/" + std::to_string(i);
    const std::uint64_t runs = Count(st[i], "runs", src, at), failures = Count(st[i], "failures", src, at);
    json row = {{"stage", static_cast<int>(i)}, {"kind", At(st[i], "kind", src, at)}, {"runs", runs}, {"failures", failures}};
    for (const char* key : {"threshold_m", "level_m"}) {
      if (st[i].contains(key)) row["level"] = st[i][key];
    }
    stages.push_back(row);
  }
  page.AddData({{"estimate_interval", interval}, {"estimate_stages", stages}});
  Section s{"Estimate", table, {}, ""};
  if (!interval.empty()) {
    s.figures.push_back({"estimate_interval", "The estimate with its 95 % interval (log axis)",
                         IntervalSpec("estimate_interval", "estimate_point", "collision probability", "symlog", std::nan(""), json::array({avoider}))});
  }
  if (!stages.empty()) {
    s.figures.push_back({"estimate_stages", "Stages: the level or elite threshold on min R_d, and failures found",
                         {{"$schema", kSchema}, {"width", 560}, {"height", 200}, {"data", {{"name", "estimate_stages"}}},
                          {"layer", json::array({{{"mark", {{"type", "line"}, {"name", "stage_levels"}, {"point", true}}},
                                                  {"encoding", {{"x", Field("stage", "ordinal", "stage")},
                                                                {"y", Field("level", "quantitative", "level / threshold (m)")},
                                                                {"tooltip", json::array({Field("kind", "nominal", "kind"), Field("runs", "quantitative", "runs"),
                                                                                         Field("failures", "quantitative", "failures"),
                                                                                         Field("level", "quantitative", "level (m)")})}}}}})}}});
  }
  page.Add(s);
  const njson& worst = At(r, "worst", src, "");
  if (!worst.is_array()) Fail(src, "/worst", "must be an array");
  std::string h = "<table class=\"worst\"><tr><th>run</th><th>score: min R_d (m)</th><th>outcome</th><th>log p(x)</th></tr>\n";
  for (std::size_t i = 0; i < worst.size(); ++i) {
    const std::string at = "/worst/" + std::to_string(i);
    h += "<tr><td>" + std::to_string(Count(worst[i], "run", src, at)) + "</td><td>" + Num(Number(worst[i], "score", src, at), 5) +
         "</td><td>" + Escape(At(worst[i], "outcome", src, at).dump()) + "</td><td>" + Num(Number(worst[i], "log_p", src, at), 4) +
         "</td></tr>\n";
  }
  h += "</table>\n<p>Each kept run's <code>config</code> in the report is a scenario: <code>saa replay FILE --html PAGE</code> "
       "draws it.</p>\n";
  page.Add({"Lowest-scoring runs", h, {}, ""});
  for (std::size_t i = 0; i < worst.size() && i < static_cast<std::size_t>(o.replays); ++i) {
    const std::string at = "/worst/" + std::to_string(i) + "/config";
    engine::Config e = engine::ConfigFromJson(At(worst[i], "config", src, "/worst/" + std::to_string(i)), src + " " + at);
    e.avoider.name = avoider;
    const Flight f = FlyAndRecord(e, o.replay_rate_hz);
    const std::string id = "worst_run_" + std::to_string(worst[i]["run"].get<std::uint64_t>());
    page.AddData(FlightDatasets(f, id));
    page.Add(FlightSection(f, id, "Run " + std::to_string(worst[i]["run"].get<std::uint64_t>()),
                           "<p>Flown again from its config in the report.</p>\n"));
  }
  return page;
}

// A falsification report: how the search converged, and the worst encounters it found.
Page FalsifyPage(const reports::FalsifyReport& r, const ReportPageOptions& o) {
  const std::string& src = o.source;
  const std::string method(sampler::ToString(r.method));
  const std::string who = r.differential ? r.avoiders[0] + " against " + r.avoiders[1] : r.avoiders[0];
  const std::string score = r.differential ? "objective (m)" : "best min R_d (m)";
  Page page("saa falsification report: " + src,
            (r.differential ? "Differential search: where " + Escape(r.avoiders[0]) + " collides and " + Escape(r.avoiders[1]) +
                                  " passes clearest"
                            : "Search for the lowest min R_d of " + Escape(r.avoiders[0])) +
                " by " + Escape(method) + ", " + std::to_string(r.runs) + " evaluations in " + std::to_string(r.starts) +
                " instance(s); saa " + Escape(Text(r.document, "tool_version")));
  const njson& d = r.document;
  const auto failures = std::count_if(r.worst.begin(), r.worst.end(), [](const reports::FalsifyKept& k) { return k.objective < 0.0; });
  std::string table =
      "<div class=\"wide\"><table class=\"summary\"><tr><th>avoider</th><th>method</th><th>evaluations</th><th>instances</th>"
      "<th>seed</th><th>best objective (m)</th><th>kept</th><th>of them below 0</th><th>min log p(x)</th><th>wall time (s)</th></tr>\n";
  table += "<tr><td>" + Escape(who) + "</td><td>" + Escape(method) + "</td><td>" + std::to_string(r.runs) + " of " +
           std::to_string(r.budget) + "</td><td>" + std::to_string(r.starts) + "</td><td>" + Escape(At(d, "seed", src, "").dump()) +
           "</td><td>" + (r.worst.empty() ? "–" : Num(r.worst.front().objective, 5)) + "</td><td>" + std::to_string(r.worst.size()) +
           "</td><td>" + std::to_string(failures) + "</td><td>" +
           (d.contains("min_log_density") && d["min_log_density"].is_number() ? Num(d["min_log_density"].get<double>(), 4) : "–") +
           "</td><td>" + (d.contains("wall_time_s") && d["wall_time_s"].is_number() ? Num(d["wall_time_s"].get<double>(), 3) : "–") +
           "</td></tr>\n</table></div>\n";
  page.Add({"Summary",
            "<p>" + Escape(Text(d, "objective")) + ". Below 0 is a collision" +
                (r.differential ? " of " + Escape(r.avoiders[0]) + " where " + Escape(r.avoiders[1]) + " passes" : "") +
                ". Every evaluation flies under one noise realisation, so each kept encounter replays to its score "
                "exactly (docs/falsify.md).</p>\n" + table,
            {}, ""});

  // Convergence: the search's best so far, and each instance's own.
  json search = json::array(), instances = json::array();
  for (std::size_t i = 0; i < r.curve.size(); ++i) {
    if (!std::isfinite(r.curve[i])) continue;
    search.push_back({{"evaluation", std::min<std::uint64_t>(r.runs, (i + 1) * r.curve_every)}, {"best", r.curve[i]}});
  }
  for (const reports::FalsifyCurve& c : r.instance_curves) {
    for (std::size_t i = 0; i < c.best.size(); ++i) {
      if (!std::isfinite(c.best[i])) continue;
      instances.push_back({{"instance", "instance " + std::to_string(c.instance)},
                           {"evaluation", std::min<std::uint64_t>(c.evaluations, (i + 1) * c.every)},
                           {"best", c.best[i]}});
    }
  }
  page.AddData({{"falsify_search", search}, {"falsify_instances", instances}});
  const auto curve_spec = [&](const std::string& data, const std::string& mark, const json& color, const std::string& x_title) {
    json line = {{"mark", {{"type", "line"}, {"name", mark}, {"interpolate", "step-after"}, {"point", false}}},
                 {"encoding", {{"x", Field("evaluation", "quantitative", x_title)}, {"y", Field("best", "quantitative", score)},
                               {"tooltip", json::array({Field("evaluation", "quantitative", "evaluation"),
                                                        Field("best", "quantitative", "best so far")})}}}};
    if (!color.is_null()) {
      line["encoding"]["color"] = color;
      line["encoding"]["tooltip"].push_back(Field("instance", "nominal", "instance"));
    }
    json zero = {{"data", {{"values", json::array({{{"y", 0.0}}})}}},
                 {"mark", {{"type", "rule"}, {"strokeDash", {4, 4}}, {"color", "#b00"}}},
                 {"encoding", {{"y", {{"field", "y"}, {"type", "quantitative"}}}}}};
    return json{{"$schema", kSchema}, {"width", 560}, {"height", 240}, {"data", {{"name", data}}},
                {"layer", json::array({line, zero})}};
  };
  Section convergence{"Convergence", "<p>The best objective found so far; the dashed line is 0, a collision below it.</p>\n", {}, ""};
  convergence.figures.push_back({"falsify_search", "The search: all instances' evaluations, interleaved",
                                 curve_spec("falsify_search", "search_curve", nullptr, "evaluations in all")});
  if (!instances.empty()) {
    convergence.figures.push_back({"falsify_instances", "Each instance: its own evaluations",
                                   curve_spec("falsify_instances", "instance_curves", Field("instance", "nominal", "instance"),
                                              "evaluations of the instance")});
  }
  page.Add(convergence);

  // The worst encounters, with the commands that replay them.
  std::string h = "<table class=\"worst\"><tr><th>rank</th><th>evaluation</th><th>instance</th><th>objective (m)</th>";
  for (const std::string& a : r.avoiders) h += "<th>" + Escape(a) + " min R_d (m)</th>";
  h += "<th>log p(x)</th><th>replay it</th></tr>\n";
  for (const reports::FalsifyKept& k : r.worst) {
    const std::string n = std::to_string(k.rank);
    h += "<tr><td>" + n + "</td><td>" + std::to_string(k.run) + "</td><td>" + std::to_string(k.instance) + "</td><td>" +
         Num(k.objective, 5) + "</td>";
    for (const auto& [a, v] : k.scores) h += "<td>" + Num(v, 5) + "</td>";
    h += "<td>" + Num(k.log_p, 4) + "</td><td class=\"cmd\">saa sample " + Escape(Quote(src)) + " --worst " + n + " &gt; worst_" + n +
         ".json &amp;&amp; saa replay worst_" + n + ".json --avoider " + Escape(Quote(r.avoiders[0])) + " --html worst_" + n +
         ".html</td></tr>\n";
  }
  if (r.worst.empty()) h += "<tr><td colspan=\"" + std::to_string(6 + r.avoiders.size()) + "\">none kept</td></tr>\n";
  h += "</table>\n";
  page.Add({"Worst encounters", h, {}, ""});
  for (std::size_t i = 0; i < r.worst.size() && i < static_cast<std::size_t>(o.replays); ++i) {
    const reports::FalsifyKept& k = r.worst[i];
    const std::string at = "/worst/" + std::to_string(i) + "/config";
    for (const std::string& a : r.avoiders) {
      engine::Config e = engine::ConfigFromJson(k.config, src + " " + at);
      e.avoider.name = a;
      const Flight f = FlyAndRecord(e, o.replay_rate_hz);
      const std::string id = "worst_" + std::to_string(k.rank) + "_" + Identifier(a);
      page.AddData(FlightDatasets(f, id));
      page.Add(FlightSection(f, id, "Rank " + std::to_string(k.rank) + ", " + a,
                             "<p>Evaluation " + std::to_string(k.run) + " flown again from its config in the report: min R_d " +
                                 Num(f.metrics.min_rd_m, 5) + " m.</p>\n"));
    }
  }
  return page;
}

}  // namespace

std::vector<CdfPoint> HistogramCdf(const njson& h, const std::string& source, const std::string& pointer) {
  const double lo = Number(h, "lo", source, pointer), width = Number(h, "width", source, pointer);
  if (!std::isfinite(lo) || !(width > 0.0)) Fail(source, pointer, "needs a finite lo and a width > 0");
  const njson& counts = At(h, "counts", source, pointer);
  if (!counts.is_array() || counts.empty()) Fail(source, pointer + "/counts", "must be a non-empty array");
  const bool log10 = At(h, "log10", source, pointer).is_boolean() && h["log10"].get<bool>();
  const std::uint64_t under = Count(h, "underflow", source, pointer), over = Count(h, "overflow", source, pointer);
  std::vector<std::uint64_t> c(counts.size());
  std::uint64_t total = under + over;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (!IsCount(counts[i])) Fail(source, pointer + "/counts/" + std::to_string(i), "must be a count");
    c[i] = counts[i].get<std::uint64_t>();
    total += c[i];
  }
  std::vector<CdfPoint> all(c.size() + 1);
  std::uint64_t below = under;
  for (std::size_t i = 0; i <= c.size(); ++i) {
    const double edge = lo + static_cast<double>(i) * width;
    all[i] = {log10 ? std::pow(10.0, edge) : edge, total ? static_cast<double>(below) / static_cast<double>(total) : 0.0};
    if (i < c.size()) below += c[i];
  }
  if (total == 0) return {};
  // Only the edges where F changes or stops changing: between them the line is straight anyway.
  std::vector<CdfPoint> out;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const bool changes_before = i > 0 && all[i - 1].f != all[i].f, changes_after = i + 1 < all.size() && all[i + 1].f != all[i].f;
    if (changes_before || changes_after) out.push_back(all[i]);
  }
  if (out.empty()) out.push_back(all.front());  // every value under- or overflowed
  return out;
}

reports::AnyDocument ReadPageInput(const std::string& path) { return reports::ReadAnyDocument(path, "saa report draws"); }

Page ReportPage(const reports::AnyDocument& report, const ReportPageOptions& options) {
  try {
    if (const auto* estimate = std::get_if<reports::EstimateReport>(&report)) return EstimatePage(estimate->document, options);
    if (const auto* search = std::get_if<reports::FalsifyReport>(&report)) return FalsifyPage(*search, options);
    return CampaignPage(std::get<reports::CampaignReport>(report).document, options);
  } catch (const njson::exception& e) {  // a field of the wrong kind the checks above did not name
    throw InputError(options.source + ": not a report this saa can draw: " + e.what());
  }
}

}  // namespace saa::pages
