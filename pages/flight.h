#pragma once

// One encounter as pictures: the paper's Fig. 6 (the flight seen from above, with the safety
// zones around the UAV) and Fig. 7 (R_d, TTC, speed, heading and the supervisor's mode over
// time), as Vega-Lite specs with the recorded data inline.

#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/config.h"
#include "engine/simulation.h"
#include "pages/page.h"

namespace saa::pages {

/// One object at one recorded instant.
struct ObjectSample {
  double x_m = 0.0, y_m = 0.0;  ///< truth centre
  double rd_m = 0.0;            ///< truth R_d, as the metrics see it
  bool tracked = false;         ///< a confirmed track holds it: ttc_s and threat are perception's
  double ttc_s = 0.0;           ///< +inf: no contact ahead
  bool threat = false;
  bool has_track = false;       ///< the track's estimate: track_x_m, track_y_m
  double track_x_m = 0.0, track_y_m = 0.0;
};

/// The UAV and every object at one recorded instant.
struct FlightSample {
  double t_s = 0.0;
  double x_m = 0.0, y_m = 0.0, vx_mps = 0.0, vy_mps = 0.0, yaw_rad = 0.0;
  double cmd_vx_mps = 0.0, cmd_vy_mps = 0.0;
  engine::Mode mode = engine::Mode::kPilot;
  std::vector<ObjectSample> objects;
};

/// A flown encounter: its config, its metrics and the recorded samples, in time order.
struct Flight {
  engine::Config config;
  engine::RunMetrics metrics;
  std::vector<FlightSample> samples;
};

/// The critical object's perception milestones and contact ({t, label}, in time order): the
/// dotted rules of the time series' mode strip.
nlohmann::ordered_json FlightMilestones(const Flight& f);

/// Flies `config` (its avoider from the registry) and records a sample every 1/sample_rate_hz
/// (rounded to whole steps), at the start and the end, at every step that logs an event, and at
/// each object's closest approach: so the plotted minimum of R_d is the reported min R_d, and
/// every event's instant is a sample.
/// `also`, when given, observes the same flight (at the start and after every step), e.g. a
/// trace recorder, so that one flight serves both.
Flight FlyAndRecord(const engine::Config& config, double sample_rate_hz,
                    const std::function<void(const engine::Simulation&)>& also = {});

/// The instants the top-down view shows the zones at: the first threat of each object, each
/// mode change (the first few), each closest approach and each first collision, in time order.
struct Instant {
  double t_s = 0.0;
  std::string label;
};
std::vector<Instant> FlightInstants(const Flight& f, std::size_t max_mode_changes = 6);

/// The datasets behind the figures, named `id` + "_" + name: uav, path, objects, modes,
/// threats, instants, rings, markers (docs/pages.md lists their fields).
nlohmann::ordered_json FlightDatasets(const Flight& f, const std::string& id);

/// Fig. 6 ("ID_flight") and Fig. 7 ("ID_timeseries"), reading the datasets of FlightDatasets.
std::vector<Figure> FlightFigures(const Flight& f, const std::string& id);

/// The event timeline and the summary numbers, as HTML tables.
std::string FlightTablesHtml(const Flight& f);

/// The flight as a page section: a caption, the figures and the tables.
Section FlightSection(const Flight& f, const std::string& id, const std::string& title, const std::string& caption_html);

}  // namespace saa::pages
