#pragma once

#include <cmath>
#include <numbers>

namespace saa::engine {

/// Wraps an angle to (-pi, pi]. Every yaw error goes through this (docs/model.md, "Frames and state").
inline double WrapAngle(double angle_rad) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  // Within [−π, π] remainder() returns its argument (the quotient rounds to 0, ties to even), so
  // the usual case skips the libm call with bit-identical results. For π < |a| ≤ 9 (< 3π) the
  // quotient rounds to ±1 and remainder() is ±(|a| − 2π), which the subtraction gives exactly
  // (Sterbenz: |a| is within a factor of two of 2π), a zero taking a's sign as remainder()'s
  // does; so that case, a yaw that has turned past ±π, skips the call too.
  const double mag = std::abs(angle_rad);
  double a = mag <= std::numbers::pi ? angle_rad
             : mag <= 9.0            ? (angle_rad > 0.0 ? mag - kTwoPi : -(mag - kTwoPi))
                                     : std::remainder(angle_rad, kTwoPi);
  if (a <= -std::numbers::pi) a += kTwoPi;
  return a;
}

inline constexpr double DegToRad(double deg) { return deg * std::numbers::pi / 180.0; }
inline constexpr double RadToDeg(double rad) { return rad * 180.0 / std::numbers::pi; }

}  // namespace saa::engine
