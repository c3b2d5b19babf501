#include "avoiders/field.h"

#include <algorithm>
#include <cmath>

namespace saa::avoiders {

using engine::settings::Ge;
using engine::settings::Gt;

FieldConfig FieldFromJson(engine::settings::SettingsReader r) {
  FieldConfig c;
  r.Number("gain", c.gain, Ge(0.0), "Khatib's repulsive gain η, on each track's periphery distance");
  r.Number("influence_m", c.influence_m, Gt(0.0), "influence distance ρ₀: farther objects do not push");
  r.Number("closing_gain", c.closing_gain, Ge(0.0), "extra push k_c · max(0, −Ṙ) / R_d from objects that close");
  r.Number("min_separation_m", c.min_separation_m, Gt(0.0), "floor on the distance, so the field stays finite inside Ω");
  r.Number("tangential_ratio", c.tangential_ratio, Ge(0.0),
           "sideways share of each push, widening the miss on the side the UAV passes");
  r.Finish();
  return c;
}

nlohmann::ordered_json FieldToJson(const FieldConfig& c) {
  return {{"gain", c.gain},
          {"influence_m", c.influence_m},
          {"closing_gain", c.closing_gain},
          {"min_separation_m", c.min_separation_m},
          {"tangential_ratio", c.tangential_ratio}};
}

double FieldAvoider::Repulsion(double rd_m, double range_rate_mps) const {
  if (rd_m >= c_.influence_m) return 0.0;
  const double rd = std::max(rd_m, c_.min_separation_m);
  // −∇ of U = ½ η (1/R_d − 1/ρ₀)², Khatib's repulsive potential, plus the closing-speed term.
  return c_.gain * (1.0 / rd - 1.0 / c_.influence_m) / (rd * rd) + c_.closing_gain * std::max(0.0, -range_rate_mps) / rd;
}

AvoiderOutput FieldAvoider::Command(const AvoiderInput& in) {
  Eigen::Vector2d v = in.pilot_velocity_mps;
  for (const engine::Track& t : in.tracks) {
    if (!t.confirmed) continue;
    const Eigen::Vector2d away = in.uav_position_m - t.position_m;
    const double range = away.norm();
    if (range < 1e-9) continue;
    const double rd = range - t.radius_m;  // R_d + γ4: the field acts on the periphery distance
    const double range_rate = (t.velocity_mps - in.uav_velocity_mps).dot(-away / range);
    const Eigen::Vector2d n = away / range;
    // Tangential push: widen the miss on the side the UAV already passes on, i.e. along the part
    // of n̂ perpendicular to the UAV's motion relative to the object. In an exact head-on that part
    // vanishes; then turn right. In NED (x north, y east, headings clockwise) 90° right of the
    // line of sight d = −n̂ is (−d_y, d_x) = (n_y, −n_x): facing an object due north, east.
    const Eigen::Vector2d v_rel = in.uav_velocity_mps - t.velocity_mps;
    Eigen::Vector2d side = n;
    if (v_rel.norm() > 1e-6) side -= n.dot(v_rel.normalized()) * v_rel.normalized();
    const Eigen::Vector2d tangent = side.norm() > 0.05 ? Eigen::Vector2d(side.normalized()) : Eigen::Vector2d(n.y(), -n.x());
    v += Repulsion(rd, range_rate) * (n + c_.tangential_ratio * tangent);
  }
  AvoiderOutput out;
  out.velocity_mps = engine::ClipSpeed(v, in.r_max_mps);
  out.evaluations = static_cast<int>(in.tracks.size());
  return out;
}

}  // namespace saa::avoiders
