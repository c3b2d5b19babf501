#pragma once

// A self-contained HTML page of Vega-Lite figures: the C++ side gives data and declarative
// specs, the inlined library draws them. The page needs no network.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace saa::pages {

/// Marks a layer of a spec (a JSON object in a "layer" list) as interactive only: hover
/// read-outs, invisible until the pointer comes near, with a mark per row of their data. In a
/// static figure (Page::Html with export_figures) such a layer keeps only its data's first row,
/// so the figure is drawn as the page draws it (the invisible marks take part in the layout)
/// without thousands of invisible marks; the page's own figures keep every row.
inline constexpr const char* kInteractiveOnly = "saa_interactive_only";

/// One plot: a Vega-Lite spec (its data in the page's datasets, by name).
struct Figure {
  std::string id;     ///< unique in the page: the element id, the view's key, the export's file name
  std::string title;  ///< for the reader, above the plot
  nlohmann::ordered_json spec;
};

/// A part of the page: a heading, HTML (captions, tables) and figures.
struct Section {
  std::string title;
  std::string html;  ///< shown above the figures; already escaped
  std::vector<Figure> figures;
  std::string html_after;  ///< shown below the figures
};

class Page {
 public:
  Page(std::string title, std::string subtitle_html);
  void Add(Section s) { sections_.push_back(std::move(s)); }
  /// Adds datasets (name → rows); names must be new.
  void AddData(const nlohmann::ordered_json& datasets);
  const std::vector<Section>& sections() const { return sections_; }
  const nlohmann::ordered_json& datasets() const { return datasets_; }

  /// The whole page. With `export_figures`, the page also renders every figure to SVG and PNG
  /// (at `png_scale`) and puts the results in the DOM for ExportFigures to read; the
  /// figures' interactive-only layers (kInteractiveOnly) then keep one row.
  std::string Html(bool export_figures = false, double png_scale = 2.0) const;

 private:
  std::string title_, subtitle_html_;
  std::vector<Section> sections_;
  nlohmann::ordered_json datasets_ = nlohmann::ordered_json::object();
};

/// `text` with &, <, >, " and ' escaped for HTML.
std::string Escape(const std::string& text);

/// A number for a table cell: `digits` significant digits, or "–" when not finite.
std::string Num(double v, int digits = 4);

}  // namespace saa::pages
