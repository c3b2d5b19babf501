#pragma once

#include "avoiders/avoider.h"
#include "engine/settings.h"

namespace saa::avoiders {

/// Settings of the repulsive potential field (Khatib 1986).
struct FieldConfig {
  double gain = 4.0;                 ///< η of the repulsive potential [m³/s]
  double influence_m = 8.0;          ///< ρ₀: no repulsion beyond this separation R_d
  double closing_gain = 1.5;         ///< weight of the closing-speed term [m]
  double min_separation_m = 0.05;    ///< R_d is floored here so the field stays finite inside Ω
  /// Tangential share of each repulsion: it widens the miss on the side the UAV already passes
  /// on (to the right in an exact head-on, as the rules of the air say). A purely radial field
  /// only pushes the UAV straight back into a head-on chase it cannot win.
  double tangential_ratio = 0.6;

  bool operator==(const FieldConfig&) const = default;
};

FieldConfig FieldFromJson(engine::settings::SettingsReader r);
nlohmann::ordered_json FieldToJson(const FieldConfig& c);

/// A repulsive potential field on the separation R_d of every track (threatening or not):
/// v = v_pilot + Σ [η (1/R_d − 1/ρ₀) / R_d² + k_c max(0, −Ṙ) / R_d] (n̂ + τ t̂) for R_d < ρ₀, with
/// n̂ the unit vector from the object to the UAV and t̂ the side the UAV passes on (τ =
/// tangential_ratio), then clipped to r_max. The closing-speed term lets a
/// moving object push harder the faster it closes. Memoryless.
class FieldAvoider final : public Avoider {
 public:
  explicit FieldAvoider(const FieldConfig& c) : c_(c) {}
  std::string_view name() const override { return "field"; }
  AvoiderOutput Command(const AvoiderInput& in) override;
  /// The repulsion from one object at separation rd_m, closing at −range_rate (m/s): its magnitude.
  double Repulsion(double rd_m, double range_rate_mps) const;

 private:
  FieldConfig c_;
};

}  // namespace saa::avoiders
