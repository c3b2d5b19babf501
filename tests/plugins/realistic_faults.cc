// Avoiders with the faults real avoiders have, for `saa check-avoider`'s tests: each is
// examples/avoider_plugin's brake_and_turn (which keeps the whole contract) with one ordinary
// bug of the kind code review misses, and each must fail exactly the property it breaks:
//   fault_polar_pilot     keeps the pilot's command as speed and heading and rebuilds it, so
//                         it is off in the last bits (lost precision)            -> pilot
//   fault_float_direction normalises the command's direction in float, so its speed can
//                         exceed r_max by a few parts in 10⁸ (lost precision)     -> bounded
//   fault_static_object   leaves an object at rest to the pilot, whose command may be faster
//                         than r_max (a limit broken only in some scenes)        -> bounded
//   fault_side_latch      commits to a side after 2 s of avoiding; Reset() clears the timer
//                         but not the side (state kept across encounters)        -> reset
//   fault_first_input     a function-local static "constant" computed from the first input
//                         the process sees (behaviour that depends on something
//                         other than the input)                                  -> deterministic
//   fault_threat_buffer   copies the threats into a std::array of 16 with .at()
//                         (a fixed-size buffer)                                  -> no_exceptions
//   fault_track_table     remembers tracks in a table of 64 indexed by track id
//                         (a fixed-size buffer)                                  -> no_exceptions

#include <array>
#include <cmath>
#include <memory>
#include <utility>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

using saa::avoiders::AvoiderInput;
using saa::avoiders::AvoiderOutput;

enum class Fault { kPolarPilot, kFloatDirection, kStaticObject, kSideLatch, kFirstInput, kThreatBuffer, kTrackTable };

class Faulty final : public saa::avoiders::Avoider {
 public:
  Faulty(const brake_and_turn::Settings& s, Fault f, std::string name) : inner_(s), f_(f), name_(std::move(name)) {}
  std::string_view name() const override { return name_; }
  void Reset() override {
    avoiding_calls_ = 0;  // kSideLatch: side_ is forgotten here
    seen_.fill(Eigen::Vector2d::Zero());
  }

  AvoiderOutput Command(const AvoiderInput& in) override {
    AvoiderOutput out = inner_.Command(in);
    switch (f_) {
      case Fault::kPolarPilot:
        if (in.threats.empty()) {
          const double speed = in.pilot_velocity_mps.norm(), heading = std::atan2(in.pilot_velocity_mps.y(), in.pilot_velocity_mps.x());
          out.velocity_mps = speed * Eigen::Vector2d(std::cos(heading), std::sin(heading));
        }
        break;
      case Fault::kFloatDirection:
        if (!in.threats.empty() && out.velocity_mps.norm() > 0) {
          const Eigen::Vector2f direction = out.velocity_mps.cast<float>().normalized();
          out.velocity_mps = out.velocity_mps.norm() * direction.cast<double>();
        }
        break;
      case Fault::kStaticObject:
        if (in.threats.size() == 1 && in.threats[0].velocity_mps.isZero()) out.velocity_mps = in.pilot_velocity_mps;
        break;
      case Fault::kSideLatch:
        if (!in.threats.empty()) {
          const Eigen::Vector2d away = in.uav_position_m - in.threats[0].position_m;
          const double lateral = away.x() * out.velocity_mps.y() - away.y() * out.velocity_mps.x();
          if (++avoiding_calls_ == 80 && side_ == 0) side_ = lateral >= 0 ? 1 : -1;  // 2 s at 40 Hz
          if (side_ != 0 && lateral * side_ < 0) out.velocity_mps = -out.velocity_mps;
        }
        break;
      case Fault::kFirstInput: {
        static const double kTurnGain = std::clamp(1.0 / in.r_max_mps, 0.25, 4.0);  // "a constant"
        if (!in.threats.empty()) out.velocity_mps = saa::engine::ClipSpeed(kTurnGain * out.velocity_mps, in.r_max_mps);
        break;
      }
      case Fault::kThreatBuffer: {
        std::array<Eigen::Vector2d, 16> relative;
        for (std::size_t i = 0; i < in.threats.size(); ++i) relative.at(i) = in.threats[i].position_m - in.uav_position_m;
        break;
      }
      case Fault::kTrackTable:
        for (const saa::engine::Track& t : in.tracks) seen_.at(static_cast<std::size_t>(t.id)) = t.position_m;
        break;
    }
    return out;
  }

 private:
  brake_and_turn::BrakeAndTurn inner_;
  Fault f_;
  std::string name_;
  int avoiding_calls_ = 0;
  int side_ = 0;
  std::array<Eigen::Vector2d, 64> seen_{};
};

void Register(saa::avoiders::Registrar& registrar) {
  const std::pair<const char*, Fault> faults[] = {
      {"fault_polar_pilot", Fault::kPolarPilot},     {"fault_float_direction", Fault::kFloatDirection},
      {"fault_static_object", Fault::kStaticObject}, {"fault_side_latch", Fault::kSideLatch},
      {"fault_first_input", Fault::kFirstInput},     {"fault_threat_buffer", Fault::kThreatBuffer},
      {"fault_track_table", Fault::kTrackTable}};
  for (const auto& [name, fault] : faults) {
    registrar.Add(saa::avoiders::AvoiderType<brake_and_turn::Settings>{
        name, "brake_and_turn with one realistic fault, for tests", brake_and_turn::Read, brake_and_turn::Write,
        [fault = fault, name = std::string(name)](const brake_and_turn::Settings& s) -> std::unique_ptr<saa::avoiders::Avoider> {
          return std::make_unique<Faulty>(s, fault, name);
        }});
  }
}

}  // namespace

SAA_AVOIDER_PLUGIN("faults", Register)
