#pragma once

// A page for a sweep report (saa.sweep): each avoider's SOC curve (unnecessary interventions
// against risk ratio, the swept value at each point), any metric against each axis, a heat map
// over two axes, the Pareto front of the sweep's pair of metrics, and each point's campaign
// command.

#include <nlohmann/json.hpp>
#include <string>

#include "pages/page.h"

namespace saa::pages {

/// The page of the sweep document `doc`, read from `source`. Throws engine::InputError naming
/// the source and the field when a field the page draws is missing or malformed.
Page SweepPage(const nlohmann::json& doc, const std::string& source);

}  // namespace saa::pages
