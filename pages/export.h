#pragma once

// Static figures for papers: every figure of a page as SVG and PNG, drawn by the same
// library in headless Chromium (Debian's chromium), so they match the page exactly.

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "pages/page.h"

namespace saa::pages {

struct ExportOptions {
  std::vector<std::string> formats = {"png", "svg"};  ///< any of png, svg
  double png_scale = 2.0;                             ///< pixels per CSS pixel
  double timeout_s = 300.0;
  /// When it reads true (a signal), the browser is stopped and ExportInterrupted thrown.
  const std::atomic<bool>* stop = nullptr;
};

/// ExportFigures stopped by ExportOptions::stop: the browser and its files are gone, no figure
/// was written.
class ExportInterrupted : public std::runtime_error {
 public:
  ExportInterrupted() : std::runtime_error("figure export stopped") {}
};

/// The browser ExportFigures runs: $SAA_CHROMIUM, else chromium or chromium-browser on PATH.
/// Throws std::runtime_error, saying how to install it, when there is none.
std::string FindChromium();

/// Renders `page` headless and writes DIR/FIGURE_ID.FORMAT for every figure and format, each
/// atomically; returns the paths written. Throws std::runtime_error when the browser fails, a
/// figure does not draw, or a file cannot be written. DIR must exist. The figures are drawn
/// as the page draws them, without the marks of hover read-outs (kInteractiveOnly). On every way
/// out (success, error, stop) the browser's processes are ended and its temporary profile
/// removed.
std::vector<std::string> ExportFigures(const Page& page, const std::string& dir, const ExportOptions& options = {});

}  // namespace saa::pages
