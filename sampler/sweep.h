#pragma once

// A sweep file: a base campaign, the avoiders, and axes, each a JSON pointer into the
// campaign's config with the values it takes; the design is their grid or a Latin hypercube
// over them. Each point is the base campaign with its axes' values set, read and validated as
// a campaign file is, and every point keeps the base's encounters, seed and avoiders, so every
// point flies the same encounters with the same noise (docs/sweeps.md).

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sampler/sampler.h"

namespace saa::sampler {

/// One axis: where it points, and the values it takes (lists as given; ranges expanded).
struct SweepAxis {
  std::string name;     ///< how reports label it (default: the pointer's last token)
  std::string pointer;  ///< into the campaign config as `saa defaults` writes it, e.g. /zones/gamma2_m
  /// The values, in order: a list's, or a range's `count` points from `from` to `to`.
  std::vector<nlohmann::json> values;
  bool range = false;  ///< given as a range: a Latin hypercube draws anywhere within it
  double from = 0.0, to = 0.0;
  bool log = false;      ///< the range is spaced (and drawn) evenly in log
  bool integer = false;  ///< a range of whole numbers: values are rounded
};

enum class SweepDesign { kGrid, kLatinHypercube };

/// One point of the design: its axes' values and the campaign it flies.
struct SweepPoint {
  std::vector<nlohmann::json> values;  ///< one per axis
  /// Grid points: the index of each axis's value (neighbours differ by one in one axis);
  /// empty for a Latin hypercube.
  std::vector<std::size_t> grid;
  CampaignConfig campaign;
};

struct SweepConfig {
  std::string file;  ///< where it was read from, for messages
  std::string description;
  std::string campaign_file;  ///< the base campaign's file; empty: the built-in default
  CampaignConfig base;        ///< the base campaign, with the sweep's avoiders and encounters
  std::vector<SweepAxis> axes;
  SweepDesign design = SweepDesign::kGrid;
  std::uint64_t design_points = 0;  ///< Latin hypercube: how many
  std::uint64_t design_seed = 1;    ///< Latin hypercube: its draws are keyed by this
  /// The pair of point metrics whose Pareto front the report lists: x, then y; both minimised.
  std::string pareto_x = "unnecessary_intervention_rate", pareto_y = "collision_rate";
  std::vector<SweepPoint> points;
};

/// The metrics a point reports per avoider, and so the names a Pareto pair may use.
const std::vector<std::string>& SweepMetricNames();

/// The most points a sweep may have (each is a full campaign).
inline constexpr std::uint64_t kMaxSweepPoints = 10000;

/// Reads a sweep file: its "sweep" section (and "description"). The base campaign is read
/// from its file (relative to the sweep file) or is the built-in default; every point's
/// config is built and validated here, before any run. Errors are engine::ConfigError naming
/// the file and JSON pointer; a bad point names its axis, its value and the rule it breaks.
/// `resolve`, when given, finishes each point's campaign as it will fly (registered avoiders,
/// their sections) and throws engine::ConfigError for one that cannot; `source` names the point.
using PointResolver = std::function<void(CampaignConfig& c, const std::string& source)>;
/// `avoider_defaults` ({name: section}, the registry's) makes every avoider's settings
/// sweepable where the base campaign leaves them at their defaults.
SweepConfig SweepFromJson(const nlohmann::json& j, const std::string& file, const PointResolver& resolve = {},
                          const nlohmann::ordered_json& avoider_defaults = nlohmann::ordered_json::object());

/// The sweep file as saa reads it (the design's values written out), for reports.
nlohmann::ordered_json SweepToJson(const SweepConfig& s);

/// Point i's overrides: [{"axis", "pointer", "value"}], one per axis.
nlohmann::ordered_json PointOverrides(const SweepConfig& s, std::size_t i);

/// Point i's campaign as a campaign file (`saa campaign FILE` flies it): its description says
/// which point of which sweep it is.
nlohmann::ordered_json PointCampaignJson(const SweepConfig& s, std::size_t i);

}  // namespace saa::sampler
