#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/config.h"
#include "sampler/model.h"

namespace saa::sampler {

/// A class of moving object (people, cyclists, drones …): its share and its speed and radius.
struct ObjectClass {
  std::string name;
  double weight = 1.0;
  Dist speed_mps{1.0, 1.0};
  Dist radius_m{0.3, 0.3};
  bool operator==(const ObjectClass&) const = default;
};

/// A scenario family's varied object: its speed and direction of travel, drawn; the rest of
/// the base scenario stays as it is.
struct ObjectVariation {
  int object = 0;  ///< index into the base scenario's objects
  Dist speed_mps{1.0, 1.0};
  Dist heading_deg{0.0, 0.0};  ///< direction of travel, clockwise seen from above, from north (+x) towards east (+y)
  bool operator==(const ObjectVariation&) const = default;
};

/// Weights of the pilot models (normalised when drawn).
struct PilotMix {
  double constant = 0.5;         ///< one command for the whole flight
  double heading_changes = 0.3;  ///< turns by a random angle at random times
  double careless = 0.2;         ///< steers straight at a static obstacle (constant if none)
  bool operator==(const PilotMix&) const = default;
};

/// The distribution encounters are drawn from (docs/model.md, "Encounters"). The UAV starts at the origin flying
/// north at its pilot's speed; moving objects are placed from their closest-point-of-approach
/// geometry relative to the pilot's intended straight path, as aviation encounter models do.
/// Every draw is a component of the parameter vector x (sampler/model.h); see ModelLayout.
struct EncounterDistribution {
  double duration_s = 30.0;
  Dist uav_speed_mps{1.0, 1.5};
  CountDist moving_objects{1, 3};           ///< count, integers
  Dist time_to_cpa_s{6.0, 14.0};
  Dist miss_distance_m{0.0, 3.0};      ///< centre-to-centre at CPA, for threatening objects
  Dist approach_bearing_deg{-150.0, 150.0};  ///< where the object comes from, 0 = dead ahead
  Dist object_speed_mps{0.5, 3.5};
  Dist radius_m{0.3, 2.0};
  /// When not empty, each moving object is first given a class, whose speed and radius replace
  /// object_speed_mps and radius_m.
  std::vector<ObjectClass> object_classes;
  double non_threatening_share = 0.2;   ///< objects whose miss distance is drawn from non_threatening_miss_m
  Dist non_threatening_miss_m{12.0, 30.0};
  double maneuvering_share = 0.2;       ///< moving objects that turn and change speed (their CPA
                                        ///< is then only where they would pass flying straight)
  Dist turn_rate_deg_s{-8.0, 8.0};
  Dist acceleration_mps2{-0.2, 0.2};
  CountDist static_obstacles{0, 2};         ///< count, integers
  Dist static_radius_m{0.2, 1.0};
  double static_corridor_length_m = 45.0;   ///< obstacles lie ahead along the intended path …
  double static_corridor_half_width_m = 6.0;  ///< … within this distance of it
  double clear_start_m = 8.0;               ///< and no closer than this to the start
  PilotMix pilot;
  Dist heading_change_interval_s{4.0, 10.0};
  Dist heading_change_deg{-60.0, 60.0};
  Dist lidar_noise_scale{1.0, 1.0};    ///< multiplies the base config's LIDAR σ
  /// When not empty, the model is a scenario family instead: the base config's scenario with
  /// only these objects' speeds and headings drawn (every other key here is then unused).
  std::vector<ObjectVariation> family;

  bool operator==(const EncounterDistribution&) const = default;
};

/// A run that stays clear by less than this is a near miss, unless a campaign says otherwise.
inline constexpr double kDefaultNearMissM = 0.5;

/// Bounds on a campaign's size (engine/config.h bounds each encounter).
inline constexpr std::uint64_t kMaxEncounters = 1'000'000'000;  ///< per run; split larger ones with --first
inline constexpr int kMaxBlockSize = 65536;  ///< encounters per block: bounds one journal line

/// A campaign: which encounters, which avoiders, on which base config.
struct CampaignConfig {
  std::uint64_t encounters = 1000;
  std::uint64_t first = 0;       ///< first encounter index: any range [first, first + encounters) runs alone
  std::uint64_t seed = 1;
  /// The cheap baselines fly by default; mpc (≈ 4 s of solver time per encounter) is opt-in.
  std::vector<std::string> avoiders = {"none", "guidance", "field", "velocity_limit", "vo"};
  int block_size = 64;           ///< encounters per block (journal and reduction unit)
  /// A run that stays clear by less than this (0 <= min R_d < near_miss_m) is a near miss.
  double near_miss_m = kDefaultNearMissM;
  EncounterDistribution distribution;
  std::vector<std::uint64_t> inject_divergence;  ///< encounter indices forced to diverge (testing)
  /// When not empty, every encounter is built from these parameter values (ModelLayout order)
  /// instead of drawing them: replays a sampled or proposed encounter under any noise seed.
  std::vector<double> x;
  engine::Config base;           ///< everything not drawn: vehicle, control, perception, zones, …

  bool operator==(const CampaignConfig&) const = default;
};

/// Reads a campaign file: a "campaign" section plus any engine sections (the base config).
/// Errors are engine::ConfigError naming the file and JSON pointer.
CampaignConfig CampaignFromJson(const nlohmann::json& j, const std::string& file);
CampaignConfig LoadCampaign(const std::string& path);
nlohmann::ordered_json CampaignToJson(const CampaignConfig& c);

/// The built-in default campaign (also configs/campaign_default.json).
CampaignConfig DefaultCampaign();

/// Encounter k as a complete, replayable engine config. A pure function of (config, k): the
/// geometry comes from the stream (seed, k, kGeometry), the pilot from (seed, k, kPilot).
engine::Config SampleEncounter(const CampaignConfig& c, std::uint64_t k);

/// The most heading changes a turning pilot can make within duration_s (the pilot's slots in x).
inline constexpr int kMaxHeadingChanges = 100000;
int MaxHeadingChanges(const EncounterDistribution& d);

/// The components of x for a distribution: its slots are sized by the largest counts.
Layout ModelLayout(const EncounterDistribution& d);

/// An encounter and the parameter vector it was built from.
struct Encounter {
  engine::Config config;
  ParameterVector x;
};
/// Encounter k drawn from the model (or from c.x when given): SampleEncounter with its x.
Encounter DrawEncounter(const CampaignConfig& c, std::uint64_t k);
/// Encounter k built from given physical values of x (ModelLayout order). Throws
/// engine::ConfigError, naming `file` and x/<component>, for a value outside its support.
Encounter EncounterFromValues(const CampaignConfig& c, std::uint64_t k, const std::vector<double>& values,
                              const std::string& file = "x");
/// Encounter k at a point in standard coordinates (the estimators' space).
Encounter EncounterAt(const CampaignConfig& c, std::uint64_t k, const StandardPoint& s);

/// What the sampler intended for moving object i of an encounter (for tests of the geometry).
struct IntendedCpa {
  double time_s = 0.0;
  double miss_m = 0.0;
};
std::vector<IntendedCpa> IntendedGeometry(const CampaignConfig& c, std::uint64_t k);

}  // namespace saa::sampler
