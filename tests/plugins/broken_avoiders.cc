// Avoiders that each break exactly one property of the contract, for `saa check-avoider`'s
// tests: built from examples/avoider_plugin's brake_and_turn (which keeps them all), with one
// fault added. One plugin registers the three:
//   broken_nan     a NaN command with 5 or more threats          -> bounded
//   broken_throws  throws when an object overlaps the UAV         -> no_exceptions
//   broken_reset   smooths its commands and ignores Reset()       -> reset

#include <limits>
#include <memory>
#include <stdexcept>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

enum class Fault { kNan, kThrows, kIgnoresReset };

class Broken final : public saa::avoiders::Avoider {
 public:
  Broken(const brake_and_turn::Settings& s, Fault f, std::string name) : inner_(s), f_(f), name_(std::move(name)) {}
  std::string_view name() const override { return name_; }
  saa::avoiders::AvoiderOutput Command(const saa::avoiders::AvoiderInput& in) override {
    saa::avoiders::AvoiderOutput out = inner_.Command(in);
    switch (f_) {
      case Fault::kNan:
        if (in.threats.size() >= 5) out.velocity_mps.setConstant(std::numeric_limits<double>::quiet_NaN());
        break;
      case Fault::kThrows:
        for (const saa::engine::Threat& t : in.threats) {
          if (t.engagement.rd_m < 0) throw std::domain_error("an object inside the UAV's radius");
        }
        break;
      case Fault::kIgnoresReset:
        if (!in.threats.empty()) {
          if (has_last_) out.velocity_mps = saa::engine::ClipSpeed(0.5 * (out.velocity_mps + last_), in.r_max_mps);
          last_ = out.velocity_mps;
          has_last_ = true;
        }
        break;
    }
    return out;
  }
  // No Reset() override: kIgnoresReset's memory survives it.

 private:
  brake_and_turn::BrakeAndTurn inner_;
  Fault f_;
  std::string name_;
  Eigen::Vector2d last_ = Eigen::Vector2d::Zero();
  bool has_last_ = false;
};

void Register(saa::avoiders::Registrar& registrar) {
  for (const auto& [name, fault] : {std::pair{"broken_nan", Fault::kNan}, std::pair{"broken_throws", Fault::kThrows},
                                    std::pair{"broken_reset", Fault::kIgnoresReset}}) {
    registrar.Add(saa::avoiders::AvoiderType<brake_and_turn::Settings>{
        name, "brake_and_turn with one fault, for tests", brake_and_turn::Read, brake_and_turn::Write,
        [fault = fault, name = std::string(name)](const brake_and_turn::Settings& s) -> std::unique_ptr<saa::avoiders::Avoider> {
          return std::make_unique<Broken>(s, fault, name);
        }});
  }
}

}  // namespace

SAA_AVOIDER_PLUGIN("broken", Register)
