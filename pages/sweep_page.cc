#include "pages/sweep_page.h"

#include <cmath>
#include <map>
#include <set>

#include "engine/config.h"

namespace saa::pages {
namespace {

using engine::InputError;
using json = nlohmann::ordered_json;
using njson = nlohmann::json;

const char* kSchema = "https://vega.github.io/schema/vega-lite/v5.json";

// Reads the document, every field it uses checked: "SOURCE: /pointer: rule" otherwise.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}
  [[noreturn]] void Fail(const std::string& pointer, const std::string& rule) const {
    throw InputError(source_ + ": " + pointer + ": " + rule);
  }
  const njson& At(const njson& parent, const std::string& key, const std::string& pointer) const {
    if (!parent.is_object() || !parent.contains(key)) Fail(pointer + "/" + key, "missing");
    return parent.at(key);
  }
  const njson& Array(const njson& parent, const std::string& key, const std::string& pointer) const {
    const njson& v = At(parent, key, pointer);
    if (!v.is_array()) Fail(pointer + "/" + key, "must be an array");
    return v;
  }
  std::string String(const njson& parent, const std::string& key, const std::string& pointer) const {
    const njson& v = At(parent, key, pointer);
    if (!v.is_string()) Fail(pointer + "/" + key, "must be a string");
    return v.get<std::string>();
  }
  // A number, NaN for null.
  double Number(const njson& parent, const std::string& key, const std::string& pointer) const {
    const njson& v = At(parent, key, pointer);
    if (v.is_null()) return std::nan("");
    if (!v.is_number()) Fail(pointer + "/" + key, "must be a number or null, not " + v.dump());
    return v.get<double>();
  }
  // An interval [lo, hi], NaNs for null.
  std::pair<double, double> Interval(const njson& parent, const std::string& key, const std::string& pointer) const {
    const njson& v = At(parent, key, pointer);
    if (v.is_null()) return {std::nan(""), std::nan("")};
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
      Fail(pointer + "/" + key, "must be an interval [lo, hi]");
    }
    return {v[0].get<double>(), v[1].get<double>()};
  }

 private:
  std::string source_;
};

json Field(const std::string& field, const std::string& type, const json& title) {
  return {{"field", field}, {"type", type}, {"title", title}};
}

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string ValueText(const njson& v) {
  if (v.is_number_float()) return Num(v.get<double>(), 4);
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

// The metrics a page offers on its axis plots, with their titles and interval fields.
struct MetricInfo {
  const char* name;
  const char* title;
  const char* interval;  // the metrics' field of its 95 % interval; "" when none
};
constexpr MetricInfo kMetrics[] = {
    {"collision_rate", "collision rate", "collision_rate_ci95"},
    {"risk_ratio", "risk ratio vs the pilot alone", "risk_ratio_ci95"},
    {"unnecessary_intervention_rate", "unnecessary-intervention rate", "unnecessary_intervention_rate_ci95"},
    {"intervention_rate", "intervention rate", "intervention_rate_ci95"},
    {"near_miss_rate", "near-miss rate", ""},
    {"avoid_episodes", "AVOID episodes per encounter", ""},
    {"time_in_avoid_s", "time in AVOID (s)", ""},
    {"time_in_coast_s", "time in COAST (s)", ""},
    {"path_deviation_m", "path deviation (m)", ""},
    {"velocity_overshoot_mps", "velocity overshoot (m/s)", ""},
    {"min_rd_p05_m", "min R_d, 5th percentile (m)", ""},
};

std::string TitleOf(const std::string& metric) {
  for (const MetricInfo& m : kMetrics) {
    if (metric == m.name) return m.title;
  }
  return metric;
}

}  // namespace

Page SweepPage(const njson& doc, const std::string& source) {
  const Reader rd(source);
  if (!doc.is_object() || doc.value("schema", njson()) != "saa.sweep") rd.Fail("/schema", "must be \"saa.sweep\"");
  if (doc.value("version", njson()) != 1) rd.Fail("/version", "must be 1 (a sweep report this saa writes)");
  const njson& sweep = rd.At(doc, "sweep", "");
  const std::string file = rd.String(sweep, "file", "/sweep");
  std::vector<std::string> axes;
  std::vector<bool> numeric;
  for (std::size_t a = 0; a < rd.Array(sweep, "axes", "/sweep").size(); ++a) {
    const njson& axis = sweep["axes"][a];
    axes.push_back(rd.String(axis, "name", "/sweep/axes/" + std::to_string(a)));
    bool all_numbers = true;
    for (const njson& v : rd.Array(axis, "values", "/sweep/axes/" + std::to_string(a)))
      all_numbers = all_numbers && v.is_number();
    numeric.push_back(all_numbers);
  }
  if (axes.empty()) rd.Fail("/sweep/axes", "must hold an axis");
  std::vector<std::string> avoiders;
  for (const njson& a : rd.Array(sweep, "avoiders", "/sweep")) {
    if (!a.is_string()) rd.Fail("/sweep/avoiders", "must be avoider names");
    avoiders.push_back(a.get<std::string>());
  }
  const njson& pareto = rd.At(doc, "pareto", "");
  const std::string px = rd.String(pareto, "x", "/pareto"), py = rd.String(pareto, "y", "/pareto");
  const njson& points = rd.Array(doc, "points", "");
  const bool grid = !points.empty() && points[0].contains("grid") && points[0]["grid"].is_array();

  // The series a point belongs to on an axis's plot: its avoider and the other axes' values.
  const auto series = [&](const njson& p, const std::string& avoider, std::size_t along) {
    std::string s = avoider;
    for (std::size_t a = 0; a < axes.size(); ++a) {
      if (a != along) s += " · " + axes[a] + " " + ValueText(p["values"][axes[a]]);
    }
    return s;
  };
  std::map<std::string, std::set<std::uint64_t>> front;
  for (const auto& [name, list] : rd.At(pareto, "front", "/pareto").items()) {
    for (const njson& i : list) front[name].insert(i.get<std::uint64_t>());
  }
  json soc = json::array(), long_rows = json::array(), heat = json::array(), pareto_rows = json::array();
  std::string table;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string at = "/points/" + std::to_string(i);
    const njson& p = points[i];
    const njson& values = rd.At(p, "values", at);
    const njson& metrics = rd.At(p, "metrics", at);
    std::string cells;
    for (const std::string& axis : axes) cells += "<td>" + Escape(ValueText(rd.At(values, axis, at + "/values"))) + "</td>";
    bool heat_row = grid && axes.size() >= 2;
    for (std::size_t a = 2; heat_row && a < axes.size(); ++a) heat_row = p["grid"][a] == 0;
    for (const std::string& name : avoiders) {
      const std::string mat = at + "/metrics/" + name;
      const njson& m = rd.At(metrics, name, at + "/metrics");
      const double cr = rd.Number(m, "collision_rate", mat), rr = rd.Number(m, "risk_ratio", mat);
      const double uir = rd.Number(m, "unnecessary_intervention_rate", mat);
      const auto [cr_lo, cr_hi] = rd.Interval(m, "collision_rate_ci95", mat);
      const auto [rr_lo, rr_hi] = rd.Interval(m, "risk_ratio_ci95", mat);
      const auto [uir_lo, uir_hi] = rd.Interval(m, "unnecessary_intervention_rate_ci95", mat);
      const std::string label = ValueText(values[axes[0]]);
      if (name != "none" && std::isfinite(rr) && std::isfinite(uir)) {
        soc.push_back({{"point", i},
                       {"avoider", name},
                       {"series", series(p, name, 0)},
                       {"order", p["grid"].is_array() ? json(p["grid"][0]) : json(values[axes[0]])},
                       {"label", label},
                       {"x", uir},
                       {"x_lo", uir_lo},
                       {"x_hi", uir_hi},
                       {"y", rr},
                       {"y_lo", rr_lo},
                       {"y_hi", rr_hi}});
      }
      for (const MetricInfo& info : kMetrics) {
        const double v = rd.Number(m, info.name, mat);
        if (!std::isfinite(v)) continue;
        json row = {{"point", i}, {"avoider", name}, {"metric", info.name}, {"value", v}};
        if (*info.interval) {
          const auto [lo, hi] = rd.Interval(m, info.interval, mat);
          row["lo"] = NumberOrNull(lo), row["hi"] = NumberOrNull(hi);
        }
        for (std::size_t a = 0; a < axes.size(); ++a) {
          row["a" + std::to_string(a)] = values[axes[a]];
          row["s" + std::to_string(a)] = series(p, name, a);
        }
        long_rows.push_back(row);
      }
      if (heat_row) {
        heat.push_back({{"avoider", name},
                        {"x", ValueText(values[axes[0]])},
                        {"y", ValueText(values[axes[1]])},
                        {"xi", p["grid"][0]},
                        {"yi", p["grid"][1]},
                        {"value", NumberOrNull(cr)},
                        {"text", std::isfinite(cr) ? Num(cr, 3) : std::string("–")}});
      }
      if (name != "none") {
        const double x = rd.Number(m, px, mat), y = rd.Number(m, py, mat);
        const bool on = front[name].count(i) > 0;
        if (std::isfinite(x) && std::isfinite(y)) {
          pareto_rows.push_back({{"point", i}, {"avoider", name}, {"x", x}, {"y", y}, {"front", on}, {"label", label}});
        }
      }
      table += "<tr><td>" + std::to_string(i) + "</td>" + cells + "<td>" + Escape(name) + "</td><td>" + Num(cr, 4) + " [" +
               Num(cr_lo, 3) + ", " + Num(cr_hi, 3) + "]</td><td>" + Num(rr, 3) + "</td><td>" +
               Num(rd.Number(m, "intervention_rate", mat), 3) + "</td><td>" + Num(uir, 3) + "</td><td>" +
               Num(rd.Number(m, "path_deviation_m", mat), 3) + "</td><td>" + (front[name].count(i) ? "yes" : "") +
               "</td><td class=\"cmd\">saa sweep " + Escape(file) + " --point-config " + std::to_string(i) + " &gt; point" +
               std::to_string(i) + ".json &amp;&amp; saa campaign point" + std::to_string(i) + ".json</td></tr>\n";
    }
  }
  std::string head;
  for (const std::string& axis : axes) head += "<th>" + Escape(axis) + "</th>";
  const std::string subtitle =
      Escape(std::to_string(points.size())) + " points of " + Escape(file) + " (" + (grid ? "grid" : "Latin hypercube") + "), " +
      Escape(doc.value("encounters_requested", njson(0)).dump()) + " encounters each, the same encounters at every point; saa " +
      Escape(doc.value("tool_version", std::string("?")));
  Page page("saa sweep report: " + source, subtitle);
  page.AddData({{"sweep_soc", soc}, {"sweep_metrics", long_rows}, {"sweep_heat", heat}, {"sweep_pareto", pareto_rows}});

  // SOC curves: each avoider's unnecessary interventions against its risk ratio, a curve along
  // the first axis (one per value of the others), every point labelled with its value.
  {
    const json color = {
        {"field", "series"}, {"type", "nominal"}, {"title", "avoider and other axes"}, {"scale", {{"scheme", "tableau10"}}}};
    json x = Field("x", "quantitative", "unnecessary-intervention rate (AVOID where the pilot alone passes clear)");
    x["scale"] = {{"zero", false}};
    json y = Field("y", "quantitative", "risk ratio vs the pilot alone");
    y["scale"] = {{"type", "log"}};
    json layer =
        json::array({{{"mark", {{"type", "rule"}, {"name", "soc_xbars"}}},
                      {"encoding",
                       {{"x", Field("x_lo", "quantitative", "")},
                        {"x2", {{"field", "x_hi"}}},
                        {"y", {{"field", "y"}, {"type", "quantitative"}}},
                        {"color", color}}}},
                     {{"mark", {{"type", "rule"}, {"name", "soc_ybars"}}},
                      {"encoding",
                       {{"y", {{"field", "y_lo"}, {"type", "quantitative"}}},
                        {"y2", {{"field", "y_hi"}}},
                        {"x", {{"field", "x"}, {"type", "quantitative"}}},
                        {"color", color}}}},
                     {{"mark", {{"type", "line"}, {"name", "soc_lines"}}},
                      {"encoding", {{"x", x}, {"y", y}, {"color", color}, {"order", {{"field", "order"}}}}}},
                     {{"mark", {{"type", "point"}, {"name", "soc_points"}, {"filled", true}, {"size", 50}}},
                      {"encoding",
                       {{"x", x},
                        {"y", y},
                        {"color", color},
                        {"tooltip", json::array({Field("point", "ordinal", "point"), Field("series", "nominal", "series"),
                                                 Field("label", "nominal", axes[0]), Field("x", "quantitative", "unnecessary"),
                                                 Field("y", "quantitative", "risk ratio")})}}}},
                     {{"mark", {{"type", "text"}, {"name", "soc_labels"}, {"dx", 8}, {"dy", -6}, {"fontSize", 10}}},
                      {"encoding", {{"x", x}, {"y", y}, {"text", {{"field", "label"}}}, {"color", color}}}}});
    page.Add({"SOC curves",
              "<p>Each point is a full campaign on the same encounters. Left is fewer interventions the pilot did not need; "
              "down is fewer collisions than the pilot alone. Labels give " +
                  Escape(axes[0]) + "; bars are 95 % intervals.</p>",
              {{"sweep_soc",
                "SOC: unnecessary interventions against risk ratio",
                {{"$schema", kSchema}, {"width", 560}, {"height", 340}, {"data", {{"name", "sweep_soc"}}}, {"layer", layer}}}},
              ""});
  }
  // Any metric against each axis.
  {
    Section s{"Metrics along each axis",
              "<p>Choose the metric under each plot. Bars are 95 % intervals where the metric has one.</p>",
              {},
              ""};
    json options = json::array(), labels = json::array();
    for (const MetricInfo& m : kMetrics) options.push_back(m.name), labels.push_back(m.title);
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const std::string id = std::to_string(a), f = "a" + id;
      const std::string param = "metric_" + id;
      const json color = {
          {"field", "s" + id}, {"type", "nominal"}, {"title", "avoider and other axes"}, {"scale", {{"scheme", "tableau10"}}}};
      const json x = Field(f, numeric[a] ? "quantitative" : "ordinal", axes[a]);
      const json yv = Field("value", "quantitative", "the metric");
      json layer = json::array(
          {{{"mark", {{"type", "rule"}, {"name", "axis" + id + "_bars"}}},
            {"encoding",
             {{"x", x}, {"y", {{"field", "lo"}, {"type", "quantitative"}}}, {"y2", {{"field", "hi"}}}, {"color", color}}}},
           {{"mark", {{"type", "line"}, {"name", "axis" + id + "_lines"}, {"point", false}}},
            {"encoding", {{"x", x}, {"y", yv}, {"color", color}}}},
           {{"mark", {{"type", "point"}, {"name", "axis" + id + "_points"}, {"filled", true}}},
            {"encoding",
             {{"x", x},
              {"y", yv},
              {"color", color},
              {"tooltip", json::array({Field("point", "ordinal", "point"), Field("avoider", "nominal", "avoider"),
                                       Field("metric", "nominal", "metric"), Field("value", "quantitative", "value")})}}}}});
      s.figures.push_back({"sweep_axis_" + id,
                           "Metric against " + axes[a],
                           {{"$schema", kSchema},
                            {"width", 560},
                            {"height", 260},
                            {"data", {{"name", "sweep_metrics"}}},
                            {"params",
                             {{{"name", param},
                               {"value", "collision_rate"},
                               {"bind", {{"input", "select"}, {"options", options}, {"labels", labels}, {"name", "metric "}}}}}},
                            {"transform", {{{"filter", "datum.metric == " + param}}}},
                            {"layer", layer}}});
    }
    page.Add(std::move(s));
  }
  // A heat map over the first two axes, per avoider.
  if (!heat.empty()) {
    const json hx = {{"field", "x"}, {"type", "ordinal"}, {"title", axes[0]}, {"sort", {{"field", "xi"}}}};
    const json hy = {{"field", "y"}, {"type", "ordinal"}, {"title", axes[1]}, {"sort", {{"field", "yi"}}}};
    const json cells = {
        {"mark", {{"type", "rect"}, {"name", "heat_cells"}}},
        {"encoding",
         {{"x", hx},
          {"y", hy},
          {"color",
           {{"field", "value"}, {"type", "quantitative"}, {"title", "collision rate"}, {"scale", {{"scheme", "orangered"}}}}}}}};
    const json labels = {{"mark", {{"type", "text"}, {"name", "heat_labels"}, {"fontSize", 10}}},
                         {"encoding", {{"x", hx}, {"y", hy}, {"text", {{"field", "text"}}}}}};
    json inner = json::object();
    inner["width"] = 240, inner["height"] = 200, inner["layer"] = json::array({cells, labels});
    json spec = json::object();
    spec["$schema"] = kSchema;
    spec["data"] = {{"name", "sweep_heat"}};
    spec["facet"] = {{"column", {{"field", "avoider"}, {"type", "nominal"}, {"title", nullptr}, {"sort", avoiders}}}};
    spec["spec"] = inner;
    page.Add({"Collision rate over " + axes[0] + " and " + axes[1],
              axes.size() > 2 ? "<p>The other axes at their first values.</p>" : "",
              {{"sweep_heat", "Collision rate: " + axes[0] + " × " + axes[1], spec}},
              ""});
  }
  // The Pareto front of the sweep's pair.
  {
    const json color = {{"field", "avoider"}, {"type", "nominal"}, {"title", "avoider"}, {"scale", {{"scheme", "tableau10"}}}};
    json x = Field("x", "quantitative", TitleOf(px)), y = Field("y", "quantitative", TitleOf(py));
    x["scale"] = {{"zero", false}}, y["scale"] = {{"zero", false}};
    json layer =
        json::array({{{"mark", {{"type", "point"}, {"name", "pareto_points"}, {"opacity", 0.5}}},
                      {"encoding",
                       {{"x", x},
                        {"y", y},
                        {"color", color},
                        {"tooltip", json::array({Field("point", "ordinal", "point"), Field("avoider", "nominal", "avoider"),
                                                 Field("x", "quantitative", px), Field("y", "quantitative", py)})}}}},
                     {{"transform", {{{"filter", "datum.front"}}}},
                      {"mark",
                       {{"type", "line"},
                        {"name", "pareto_front"},
                        {"interpolate", "step-after"},
                        {"point", {{"filled", true}, {"size", 70}}}}},
                      {"encoding", {{"x", x}, {"y", y}, {"color", color}, {"order", {{"field", "x"}}}}}}});
    page.Add({"Pareto front",
              "<p>Points no other point beats in both " + Escape(TitleOf(px)) + " and " + Escape(TitleOf(py)) +
                  " (both lower is better), joined; the others faint.</p>",
              {{"sweep_pareto",
                "Pareto front: " + TitleOf(px) + " against " + TitleOf(py),
                {{"$schema", kSchema}, {"width", 560}, {"height", 300}, {"data", {{"name", "sweep_pareto"}}}, {"layer", layer}}}},
              ""});
  }
  // Every point, and the command that flies its campaign alone.
  std::string comparisons;
  for (std::size_t c = 0; c < rd.Array(doc, "comparisons", "").size(); ++c) {
    const njson& k = doc["comparisons"][c];
    const std::string at = "/comparisons/" + std::to_string(c);
    const double p = rd.Number(k, "mcnemar_p", at);
    if (!(p < 0.05)) continue;
    comparisons += "<tr><td>" + Escape(rd.String(k, "axis", at)) + "</td><td>" + rd.At(k, "from", at).dump() + " → " +
                   rd.At(k, "to", at).dump() + "</td><td>" + Escape(rd.String(k, "avoider", at)) + "</td><td>" +
                   rd.At(k, "collisions_from", at).dump() + " → " + rd.At(k, "collisions_to", at).dump() + "</td><td>" +
                   rd.At(k, "only_from", at).dump() + " / " + rd.At(k, "only_to", at).dump() + "</td><td>" + Num(p, 3) +
                   "</td></tr>\n";
  }
  page.Add({"Points",
            "<div class=\"wide\"><table class=\"points\"><tr><th>point</th>" + head +
                "<th>avoider</th><th>collision rate [95%]</th><th>risk ratio</th><th>interventions</th><th>unnecessary</th>"
                "<th>path dev. (m)</th><th>Pareto</th><th>fly it alone</th></tr>\n" +
                table + "</table></div>\n" +
                (comparisons.empty()
                     ? std::string("<p>No neighbouring points differ in their collisions at p &lt; 0.05 (exact McNemar test on "
                                   "the encounters that collide at one point only).</p>\n")
                     : "<p>Neighbouring points whose collisions differ at p &lt; 0.05 (exact McNemar test; discordant: "
                       "encounters that collide at one point only):</p>\n<div class=\"wide\"><table class=\"comparisons\"><tr>"
                       "<th>axis</th><th>points</th><th>avoider</th><th>collisions</th><th>discordant</th><th>p</th></tr>\n" +
                           comparisons + "</table></div>\n"),
            {},
            ""});
  return page;
}

}  // namespace saa::pages
