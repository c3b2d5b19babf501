#include "engine/world.h"

#include <cmath>
#include <complex>

#include "engine/angles.h"

namespace saa::engine {

ObjectState ObjectAt(const ObjectConfig& o, double t_s) {
  if (o.turn_rate_deg_s == 0.0 && o.acceleration_mps2 == 0.0) {
    return {o.position_m + t_s * o.velocity_mps, o.velocity_mps, o.radius_m};  // the common case
  }
  using C = std::complex<double>;
  const double v0 = o.velocity_mps.norm(), a = o.acceleration_mps2, w = DegToRad(o.turn_rate_deg_s);
  const C heading0 = v0 > 0.0 ? C(o.velocity_mps.x(), o.velocity_mps.y()) / v0 : C(1.0, 0.0);
  // The speed v0 + a t stops at zero when decelerating; after that the object stands still.
  const double t = a < 0.0 ? std::min(t_s, v0 / -a) : t_s;
  const double v = v0 + a * t;
  C displacement;
  if (std::abs(w * t) < 1e-6) {
    // Straight-line limit (series to second order in ω t).
    displacement = heading0 * C(v0 * t + 0.5 * a * t * t, w * (0.5 * v0 * t * t + a * t * t * t / 3.0));
  } else {
    // ∫₀ᵗ (v0 + a τ) e^{i ω τ} dτ = [(v0 + a τ) e^{i ω τ} / (i ω)]₀ᵗ + a (e^{i ω t} − 1) / ω².
    const C i(0.0, 1.0), e = std::exp(i * (w * t));
    displacement = heading0 * (((v * e - v0) / (i * w)) + a * (e - 1.0) / (w * w));
  }
  const C velocity = heading0 * std::exp(C(0.0, w * t)) * (t_s > t ? 0.0 : v);
  return {o.position_m + Eigen::Vector2d(displacement.real(), displacement.imag()),
          {velocity.real(), velocity.imag()}, o.radius_m};
}

}  // namespace saa::engine
