#pragma once

#include "avoiders/avoider.h"

namespace saa::avoiders {

/// The pilot alone: in AVOID the pilot's command still passes through. Every campaign can fly
/// it on the same encounters, so that an avoider's benefit is measured, not assumed.
class NoneAvoider final : public Avoider {
 public:
  std::string_view name() const override { return "none"; }
  AvoiderOutput Command(const AvoiderInput& in) override {
    AvoiderOutput out;
    out.velocity_mps = in.pilot_velocity_mps;
    return out;
  }
};

}  // namespace saa::avoiders
