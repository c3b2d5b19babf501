#pragma once

#include <array>

#include "avoiders/avoider.h"
#include "engine/settings.h"

namespace saa::avoiders {

/// Settings of the velocity-obstacle avoider.
struct VoConfig {
  double time_horizon_s = 5.0;          ///< τ: velocities that collide within τ are excluded
  double margin_m = 0.5;                ///< added to γ4 + λ_i
  double recovery_time_s = 0.25;        ///< already inside γ4 + λ_i + margin: get out within this time
  bool operator==(const VoConfig&) const = default;
};

VoConfig VoFromJson(engine::settings::SettingsReader r);
nlohmann::ordered_json VoToJson(const VoConfig& c);

/// Optimal reciprocal collision avoidance (van den Berg et al. 2011) against moving circles, with
/// the UAV taking full responsibility (objects do not cooperate): each confirmed track within
/// reach contributes the ORCA half-plane {v : (v − (v_uav + u)) · n ≥ 0}, u being the smallest
/// change of the relative velocity that leaves the truncated velocity obstacle VO^τ. The
/// command is the admissible velocity nearest the pilot's within ‖v‖ ≤ r_max, from an incremental
/// 2-D linear program (Seidel's scheme, as in RVO2, in a fixed nearest-first order so the answer
/// is deterministic). Objects that cannot reach the UAV within τ are skipped. When no velocity is
/// admissible, it returns the velocity that minimises the largest violation of any half-plane
/// (status kFallback, counted as "infeasible_least_violation"). No allocation per call.
class VoAvoider final : public Avoider {
 public:
  static constexpr int kMaxObjects = 64;  ///< nearest first beyond this many tracks in reach

  struct Line {
    Eigen::Vector2d point = Eigen::Vector2d::Zero();
    Eigen::Vector2d direction = Eigen::Vector2d::UnitX();  ///< admissible side: det(direction, v − point) ≥ 0
  };

  explicit VoAvoider(const VoConfig& c) : c_(c) {}
  std::string_view name() const override { return "vo"; }
  void Reset() override;
  AvoiderOutput Command(const AvoiderInput& in) override;
  std::span<const engine::SolverStatusCount> solver_statuses() const override { return statuses_; }

  /// The ORCA line of one object relative to the UAV (positions, velocities, combined radius).
  Line OrcaLine(const Eigen::Vector2d& relative_position, const Eigen::Vector2d& uav_velocity,
                const Eigen::Vector2d& object_velocity, double combined_radius) const;
  /// The velocity nearest `preferred` within `radius` satisfying every line, or (when none
  /// does) the one minimising the largest violation. Returns true if every line holds.
  static bool Solve(std::span<const Line> lines, double radius, const Eigen::Vector2d& preferred,
                    Eigen::Vector2d& result);

 private:
  VoConfig c_;
  std::array<Line, kMaxObjects> lines_{};
  std::array<std::pair<double, int>, kMaxObjects> order_{};
  std::array<engine::SolverStatusCount, 2> statuses_{{{"optimal", 0}, {"infeasible_least_violation", 0}}};
};

}  // namespace saa::avoiders
