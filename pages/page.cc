#include "pages/page.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "pages/assets.h"
#include "runner/versions.h"

namespace saa::pages {
namespace {

using json = nlohmann::ordered_json;

constexpr const char* kStyle = R"(
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #222; margin: 24px auto; max-width: 1180px; padding: 0 16px; }
h1 { font-size: 22px; margin-bottom: 4px; } h2 { font-size: 18px; margin-top: 36px; border-bottom: 1px solid #ddd; }
.subtitle { color: #555; margin-top: 0; }
figure { margin: 16px 0; } figcaption { font-weight: 600; margin-bottom: 4px; }
table { border-collapse: collapse; margin: 12px 0; font-variant-numeric: tabular-nums; }
caption { text-align: left; font-weight: 600; padding-bottom: 4px; }
th, td { border: 1px solid #ddd; padding: 3px 8px; text-align: right; } th { background: #f4f4f4; }
td:first-child, th:first-child { text-align: left; }
table.summary { font-size: 13px; } table.summary th, table.summary td { padding: 3px 6px; }
.wide, div.plot { overflow-x: auto; max-width: 100%; }
td.cmd { text-align: left; font-family: ui-monospace, monospace; font-size: 12px; }
.verdict.bad { color: #b00; font-weight: 600; } .verdict.good { color: #060; font-weight: 600; }
.tables { display: flex; flex-wrap: wrap; gap: 24px; align-items: flex-start; }
.vega-bind { margin: 4px 0; } .vega-bind select { max-width: 420px; }
.error { color: #b00; font-weight: 600; }
footer { margin-top: 40px; color: #777; font-size: 12px; }
)";

// Draws every figure; window.saa holds the views and any error, for readers and for tests.
constexpr const char* kRunner = R"(
(function () {
  const saa = window.saa = { views: {}, errors: [], done: false };
  window.addEventListener('error', e => saa.errors.push(String(e.message)));
  const doc = JSON.parse(document.getElementById('saa-data').textContent);
  saa.datasets = doc.datasets;
  function names(node, out) {
    if (Array.isArray(node)) node.forEach(n => names(n, out));
    else if (node && typeof node === 'object') {
      if (node.data && typeof node.data.name === 'string') out.add(node.data.name);
      for (const k in node) names(node[k], out);
    }
    return out;
  }
  const jobs = doc.figures.map(f => {
    const spec = Object.assign({}, f.spec, { datasets: {} });
    for (const n of names(f.spec, new Set())) spec.datasets[n] = doc.datasets[n];
    const actions = { export: true, source: false, compiled: false, editor: false };
    return vegaEmbed('#' + f.id, spec, { renderer: 'svg', actions: actions })
      .then(r => { saa.views[f.id] = r.view; })
      .catch(e => { saa.errors.push(f.id + ': ' + e); document.getElementById(f.id).textContent = 'cannot draw: ' + e; });
  });
  saa.ready = Promise.all(jobs).then(() => {
    saa.done = true;
    document.body.setAttribute('data-saa-ready', saa.errors.length ? 'error' : 'ok');
  });
})();
)";

// With export: each figure as SVG and PNG, base64 JSON in #saa-export for ExportFigures.
constexpr const char* kExporter = R"(
window.saa.ready.then(async () => {
  const out = { errors: window.saa.errors, figures: [] };
  for (const [id, view] of Object.entries(window.saa.views)) {
    try {
      out.figures.push({ id: id, svg: await view.toSVG(), png: await view.toImageURL('png', SAA_PNG_SCALE) });
    } catch (e) { out.errors.push(id + ': ' + e); }
  }
  const text = JSON.stringify(out);
  const bytes = new TextEncoder().encode(text);
  let binary = '';
  for (let i = 0; i < bytes.length; i += 0x8000) binary += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  document.getElementById('saa-export').setAttribute('data-result', btoa(binary));
});
)";

// JSON inside <script>: no "<" at all (so no "</script>" or "<!--"), as \u003c in strings,
// where alone JSON can hold it.
std::string ScriptSafe(const std::string& json_text) {
  std::string out;
  out.reserve(json_text.size());
  for (char c : json_text) {
    if (c == '<') out += "\\u003c";
    else out += c;
  }
  return out;
}

// A mark's "name" becomes its unit view's name, which Vega-Lite gives the drawn marks: the
// group of a view named N has class N_marks, for readers of the SVG and for tests.
void NameUnits(json& node) {
  if (node.is_array()) {
    for (json& n : node) NameUnits(n);
  } else if (node.is_object()) {
    if (node.contains("mark") && node["mark"].is_object() && node["mark"].contains("name")) {
      node["name"] = node["mark"]["name"];
      node["mark"].erase("name");
    }
    for (auto& [key, value] : node.items()) {
      if (key != "data" && key != "datasets") NameUnits(value);
    }
  }
}

// The spec without the marker of interactive-only layers; for a static figure, those layers
// keep only the first row of their data (`datasets` by name): they draw nothing either way, and
// one row keeps the view's layout, which their invisible marks take part in.
void StripInteractive(json& node, const json* datasets) {
  if (node.is_array()) {
    for (json& n : node) StripInteractive(n, datasets);
  } else if (node.is_object()) {
    if (node.value(kInteractiveOnly, false) && datasets && node.contains("data") && node["data"].contains("name")) {
      const std::string name = node["data"]["name"];
      if (datasets->contains(name) && !(*datasets)[name].empty()) {
        node["data"] = {{"values", json::array({(*datasets)[name][0]})}};
      }
    }
    node.erase(kInteractiveOnly);
    for (auto& [key, value] : node.items()) {
      if (key != "data" && key != "datasets") StripInteractive(value, datasets);
    }
  }
}

}  // namespace

std::string Escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Num(double v, int digits) {
  if (!std::isfinite(v)) return "–";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

Page::Page(std::string title, std::string subtitle_html) : title_(std::move(title)), subtitle_html_(std::move(subtitle_html)) {}

void Page::AddData(const json& datasets) {
  for (const auto& [name, rows] : datasets.items()) {
    if (datasets_.contains(name)) throw std::logic_error("page dataset " + name + " added twice");
    datasets_[name] = rows;
  }
}

std::string Page::Html(bool export_figures, double png_scale) const {
  std::string h = "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + Escape(title_) +
                  "</title>\n<meta name=\"generator\" content=\"saa " + runner::ToolVersion() + "\">\n<style>" + kStyle +
                  "</style>\n";
  std::string versions;
  const Library* libs = Libraries();
  for (int i = 0; i < kLibraries; ++i) {
    if (libs[i].script.find("</script") != std::string_view::npos) {
      throw std::logic_error(std::string(libs[i].name) + " holds </script and cannot be inlined");
    }
    h += "<script>/* " + std::string(libs[i].name) + " " + std::string(libs[i].version) + " (BSD-3-Clause) */\n";
    h += libs[i].script;
    h += "\n</script>\n";
    versions += (i ? ", " : "") + std::string(libs[i].name) + " " + std::string(libs[i].version);
  }
  h += "</head>\n<body>\n<h1>" + Escape(title_) + "</h1>\n<p class=\"subtitle\">" + subtitle_html_ + "</p>\n";
  json figures = json::array();
  for (const Section& s : sections_) {
    h += "<section>\n<h2>" + Escape(s.title) + "</h2>\n" + s.html;
    for (const Figure& f : s.figures) {
      h += "<figure><figcaption>" + Escape(f.title) + "</figcaption><div id=\"" + Escape(f.id) + "\" class=\"plot\"></div></figure>\n";
      json spec = f.spec;
      NameUnits(spec);
      StripInteractive(spec, export_figures ? &datasets_ : nullptr);
      figures.push_back({{"id", f.id}, {"spec", spec}});
    }
    h += s.html_after + "</section>\n";
  }
  h += "<footer>Written by saa " + Escape(runner::ToolVersion()) + " (" + Escape(runner::ToolCommit()) +
       "). Drawn by " + Escape(versions) + ", inlined: the page needs no network.</footer>\n";
  const json doc = {{"datasets", datasets_}, {"figures", figures}};
  h += "<script type=\"application/json\" id=\"saa-data\">" + ScriptSafe(doc.dump()) + "</script>\n";
  h += std::string("<script>") + kRunner + "</script>\n";
  if (export_figures) {
    std::string exporter = kExporter;
    const std::string key = "SAA_PNG_SCALE";
    exporter.replace(exporter.find(key), key.size(), Num(png_scale, 6));
    h += "<div id=\"saa-export\"></div>\n<script>" + exporter + "</script>\n";
  }
  h += "</body>\n</html>\n";
  return h;
}

}  // namespace saa::pages
