#include "engine/world.h"

#include <cmath>
#include <limits>

#include "engine/angles.h"
#include "engine/trig.h"

namespace saa::engine {

ObjectState ObjectAt(const ObjectConfig& o, double t_s) { return ObjectPath(o).At(t_s); }

ObjectPath::ObjectPath(const ObjectConfig& o)
    : o_(o), straight_(o.turn_rate_deg_s == 0.0 && o.acceleration_mps2 == 0.0) {
  if (straight_) return;
  v0_ = o.velocity_mps.norm(), a_ = o.acceleration_mps2, w_ = DegToRad(o.turn_rate_deg_s);
  if (v0_ > 0.0) hx_ = o.velocity_mps.x() / v0_, hy_ = o.velocity_mps.y() / v0_;
  t_stop_ = a_ < 0.0 ? v0_ / -a_ : std::numeric_limits<double>::infinity();
  if (w_ != 0.0) inv_w_ = 1.0 / w_, a_over_w2_ = a_ / (w_ * w_);
}

ObjectState ObjectPath::AtOnCurve(double t_s) const {
  // In complex numbers, with h the initial heading and e = e^{iωt}: the speed v0 + a t stops at
  // zero when decelerating (after that the object stands still), and the displacement is
  // h ∫₀ᵗ (v0 + a τ) e^{iωτ} dτ = h [(v e − v0) / (iω) + a (e − 1) / ω²],
  // or its series to second order in ωt on a nearly straight path. Written out in reals.
  const double t = std::min(t_s, t_stop_);
  const double v = v0_ + a_ * t;
  const SinCos e = FastSinCos(w_ * t);
  double re, im;  // displacement / h
  if (std::abs(w_ * t) < 1e-6) {
    re = v0_ * t + 0.5 * a_ * t * t, im = w_ * (0.5 * v0_ * t * t + a_ * t * t * t / 3.0);
  } else {
    // (v e − v0) / (i ω) + a (e − 1) / ω²
    re = v * e.sin * inv_w_ + a_over_w2_ * (e.cos - 1.0);
    im = -(v * e.cos - v0_) * inv_w_ + a_over_w2_ * e.sin;
  }
  const double speed = t_s > t ? 0.0 : v;
  return {o_.position_m + Eigen::Vector2d(hx_ * re - hy_ * im, hx_ * im + hy_ * re),
          {speed * (hx_ * e.cos - hy_ * e.sin), speed * (hx_ * e.sin + hy_ * e.cos)}, o_.radius_m};
}

}  // namespace saa::engine
