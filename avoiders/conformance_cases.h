#pragma once

// The inputs `saa check-avoider` feeds an avoider: a case is a description of what the avoider
// sees (the UAV, the pilot, r_max and the objects), from which the AvoiderInput is built the way
// the stack builds it (each threat's engagement from its geometry, confirmed tracks, a LIDAR scan
// of every object). Cases are drawn at random over the documented domain of AvoiderInput, evolve
// into sequences, round-trip through JSON exactly (a counterexample replays bit for bit), and
// shrink to a minimal one that still fails.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "engine/avoidance.h"
#include "engine/rng.h"

namespace saa::avoiders::conformance {

/// One object: a threat, a confirmed track, both, or only a LIDAR target.
struct CaseObject {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  double radius_m = 0.5;
  int track_id = 1;
  bool threat = true;   ///< in AvoiderInput::threats
  bool tracked = true;  ///< in AvoiderInput::tracks (as a confirmed track)
  bool operator==(const CaseObject&) const = default;
};

/// What one Command() call sees.
struct CaseInput {
  double t_s = 0.0;
  Eigen::Vector2d uav_position_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d uav_velocity_mps = Eigen::Vector2d::Zero();
  double uav_yaw_rad = 0.0;
  double yaw_at_onset_rad = 0.0;
  double altitude_m = 2.0;
  Eigen::Vector2d pilot_velocity_mps = Eigen::Vector2d::Zero();
  double r_max_mps = 1.5;
  double uav_radius_m = 1.5;
  std::vector<CaseObject> objects;
  bool scan = true;   ///< a LIDAR scan of every object is passed (else AvoiderInput::scan is null)
  std::string label;  ///< where it came from, for messages; not part of the input
  bool operator==(const CaseInput& o) const;

  int threats() const;
};

/// An AvoiderInput with the storage it points into. `padding` puts that many unused entries in
/// front of the threats and tracks, so that the same case can be handed over from other
/// addresses.
class Materialized {
 public:
  explicit Materialized(const CaseInput& c, int padding = 0);
  Materialized(const Materialized&) = delete;
  Materialized& operator=(const Materialized&) = delete;
  const engine::AvoiderInput& input() const { return input_; }

 private:
  std::vector<engine::Threat> threats_;
  std::vector<engine::Track> tracks_;
  engine::LidarScan scan_;
  engine::AvoiderInput input_;
};

/// Draws from one stream: uniforms on a range, chances, integers, vectors.
struct Draw {
  engine::UniformSequence& u;
  double operator()(double lo, double hi) { return lo + (hi - lo) * u.Uniform(); }
  bool Chance(double p) { return u.Uniform() < p; }
  int Int(int lo, int hi) { return std::min(hi, lo + static_cast<int>(u.Uniform() * (hi - lo + 1))); }  ///< in [lo, hi]
  Eigen::Vector2d Polar(double r, double angle) { return r * Eigen::Vector2d(std::cos(angle), std::sin(angle)); }
  double Angle() { return (*this)(-3.141592653589793, 3.141592653589793); }
};

/// A case drawn over the whole domain: 0 to 64 objects at any distance (coincident with the UAV
/// or each other, inside Ω, near, far, 10 km), at rest, moving with the UAV or at up to 60 m/s;
/// radii 0 to 10 m; the UAV anywhere within 100 km, at rest or moving; r_max 5 mm/s to 20 m/s;
/// pilot commands at rest, within r_max or well beyond it; any time, yaw, altitude and track
/// id; a scan or none. Every real number has full precision. A pure function of `u`'s stream.
CaseInput RandomCase(engine::UniformSequence& u);

/// `length` calls of one encounter, evaluated at 40 Hz: the objects keep their velocity, the UAV
/// follows the pilot (whose command is constant or turning), each object is a threat when the
/// emergency evaluation's rule says so, and its track keeps its id. Up to `max_objects` objects.
std::vector<CaseInput> RandomSequence(engine::UniformSequence& u, int length, int max_objects);

/// The case reflected across the UAV's x axis (y → −y, angles → −angles).
CaseInput Mirrored(const CaseInput& c);

/// The scripted scenes: 1–10 threats at 2.5–20 m in 200 sets, and 14 degenerate scenes
/// (objects at the UAV's centre, overlapping it, on top of each other, at zero radius, with no
/// relative motion, 10 km away, at 50 m/s; threats without tracks or scan; r_max 1 cm/s; a pilot
/// at 10 m/s; the UAV 100 km from the origin).
std::vector<CaseInput> ScriptedScenes();
std::vector<CaseInput> DegenerateScenes();

nlohmann::ordered_json ToJson(const CaseInput& c);
/// Throws engine::InputError naming `where` and the key on a malformed case.
CaseInput CaseFromJson(const nlohmann::json& j, const std::string& where);

/// An output as exact bits, for comparisons across processes: {"velocity_mps": ["0x…", "0x…"],
/// "altitude_m": "0x…", "status": "ok"}; null for a call that threw.
nlohmann::ordered_json OutputBits(const engine::AvoiderOutput* out);
bool SameOutput(const engine::AvoiderOutput& a, const engine::AvoiderOutput& b);

/// A counterexample's inputs: one or more lists of calls (what each list means is the
/// property's). Size, for shrinking: calls, then objects, then digits.
using Lists = std::vector<std::vector<CaseInput>>;
struct CaseSize {
  std::size_t calls = 0, objects = 0, flags = 0, digits = 0;
  auto operator<=>(const CaseSize&) const = default;
};
CaseSize SizeOf(const Lists& lists);

/// What a shrink may do with the lists: all but the last `fixed_lists` may be dropped whole (a
/// reset case's earlier segments may; the segment compared after Reset() may not).
struct ShrinkShape {
  std::size_t fixed_lists = 1;
};

/// Greedily shrinks `lists`, which fail (`fails` returns a nonempty reason), to lists that still
/// fail and are smaller by SizeOf at every accepted step: fewer lists and calls, then fewer
/// objects, then flags cleared (no scan, untracked), then simpler numbers (0, integers, fewer
/// decimals) and track ids. Stops at a fixed point or after `budget` evaluations of `fails`.
/// Returns the reason the shrunk lists fail.
std::string Shrink(Lists& lists, const ShrinkShape& shape, const std::function<std::string(const Lists&)>& fails, int budget);

}  // namespace saa::avoiders::conformance
