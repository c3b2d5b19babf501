#pragma once

#include <cmath>
#include <numbers>

namespace saa::engine {

/// Wraps an angle to (-pi, pi]. Every yaw error goes through this (SPEC §1).
inline double WrapAngle(double angle_rad) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  // Within [−π, π] remainder() returns its argument (the quotient rounds to 0, ties to even), so
  // the usual case skips the libm call with bit-identical results.
  double a = std::abs(angle_rad) <= std::numbers::pi ? angle_rad : std::remainder(angle_rad, kTwoPi);
  if (a <= -std::numbers::pi) a += kTwoPi;
  return a;
}

inline constexpr double DegToRad(double deg) { return deg * std::numbers::pi / 180.0; }
inline constexpr double RadToDeg(double rad) { return rad * 180.0 / std::numbers::pi; }

}  // namespace saa::engine
