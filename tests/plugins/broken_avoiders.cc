// Avoiders that each break exactly one property of the contract, for `saa check-avoider`'s
// tests: built from examples/avoider_plugin's brake_and_turn (which keeps them all), with one
// fault added. Which fault is chosen at compile time (one plugin per fault):
//   SAA_BROKEN_NAN    a NaN command with 5 or more threats          -> bounded
//   SAA_BROKEN_THROWS throws when an object overlaps the UAV         -> no_exceptions
//   SAA_BROKEN_RESET  smooths its commands and ignores Reset()       -> reset

#include <limits>
#include <memory>
#include <stdexcept>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

class Broken final : public saa::avoiders::Avoider {
 public:
  explicit Broken(const brake_and_turn::Settings& s) : inner_(s) {}
  std::string_view name() const override { return SAA_BROKEN_NAME; }
  saa::avoiders::AvoiderOutput Command(const saa::avoiders::AvoiderInput& in) override {
    saa::avoiders::AvoiderOutput out = inner_.Command(in);
#if defined(SAA_BROKEN_NAN)
    if (in.threats.size() >= 5) out.velocity_mps.setConstant(std::numeric_limits<double>::quiet_NaN());
#elif defined(SAA_BROKEN_THROWS)
    for (const saa::engine::Threat& t : in.threats) {
      if (t.engagement.rd_m < 0) throw std::domain_error("an object inside the UAV's radius");
    }
#elif defined(SAA_BROKEN_RESET)
    if (!in.threats.empty()) {
      if (has_last_) out.velocity_mps = saa::engine::ClipSpeed(0.5 * (out.velocity_mps + last_), in.r_max_mps);
      last_ = out.velocity_mps;
      has_last_ = true;
    }
#endif
    return out;
  }
  // No Reset() override: SAA_BROKEN_RESET's memory survives it.

 private:
  brake_and_turn::BrakeAndTurn inner_;
  Eigen::Vector2d last_ = Eigen::Vector2d::Zero();
  bool has_last_ = false;
};

void Register(saa::avoiders::Registrar& registrar) {
  registrar.Add(saa::avoiders::AvoiderType<brake_and_turn::Settings>{
      SAA_BROKEN_NAME, "brake_and_turn with one fault, for tests", brake_and_turn::Read, brake_and_turn::Write,
      [](const brake_and_turn::Settings& s) -> std::unique_ptr<saa::avoiders::Avoider> { return std::make_unique<Broken>(s); }});
}

}  // namespace

SAA_AVOIDER_PLUGIN(SAA_BROKEN_NAME, Register)
