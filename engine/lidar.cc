#include "engine/lidar.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "engine/angles.h"
#include "engine/simd.h"
#include "engine/trig.h"

namespace saa::engine {

int LidarConfig::beams() const { return static_cast<int>(std::lround(fov_deg / resolution_deg)) + 1; }

Eigen::Matrix3d BodyToWorld(double roll_rad, double pitch_rad, double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Lidar::Lidar(const LidarConfig& c)
    : c_(c),
      beams_(c.beams()),
      first_rad_(-DegToRad(c.fov_deg) / 2.0),
      step_rad_(DegToRad(c.resolution_deg)),
      cos_(beams_),
      sin_(beams_),
      touched_(beams_, 0) {
  for (int k = 0; k < beams_; ++k) {
    cos_[k] = std::cos(first_rad_ + k * step_rad_);
    sin_[k] = std::sin(first_rad_ + k * step_rad_);
  }
}

LidarScan Lidar::MakeScan() const {
  LidarScan s;
  s.range_m.assign(beams_, std::numeric_limits<double>::infinity());
  s.object.assign(beams_, -1);
  s.point_m.assign(beams_, Eigen::Vector2d::Zero());
  s.hit_beams.reserve(beams_);
  s.first_angle_rad = first_rad_;
  s.step_rad = step_rad_;
  s.range_max_m = c_.range_max_m;
  return s;
}

void Lidar::Scan(const StateVector& x, std::span<const ObjectState> circles, std::uint64_t scan_index,
                 const CounterRng* noise, LidarScan& out) const {
  using namespace state;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  // Clear only what the previous scan touched.
  for (int k : out.hit_beams) out.range_m[k] = kInf, out.object[k] = -1;
  out.hit_beams.clear();

  const Eigen::Matrix3d r = BodyToWorld(x[kRoll], x[kPitch], x[kYaw]);
  out.origin_m = x.head<3>();
  out.axis_x = r.col(0);
  out.axis_y = r.col(1);
  const Eigen::Vector2d p(x[kX], x[kY]);
  // Horizontal projection of the scan plane, M (α1, α2) = α1 X_h + α2 Y_h. With tilt below 90°
  // it is invertible and keeps the order of directions, so the beams that can hit a circle form
  // one interval of scan angles: the preimage of the circle's bearing interval.
  Eigen::Matrix2d m;
  m.col(0) = out.axis_x.head<2>();
  m.col(1) = out.axis_y.head<2>();
  const double det = m.determinant();
  if (!(det > 1e-9)) return;  // scan plane (near) vertical: no returns modelled
  const Eigen::Matrix2d m_inv = m.inverse();
  // The scan angle of a horizontal direction, to kApproxAtan2MaxErrorRad: it only chooses beams.
  const auto scan_angle = [&](const Eigen::Vector2d& direction) {
    const Eigen::Vector2d alpha = m_inv * direction;
    return ApproxAtan2(alpha.y(), alpha.x());
  };
  const double last_rad = first_rad_ + (beams_ - 1) * step_rad_;
  int k_min = beams_, k_max = -1;

  for (std::size_t i = 0; i < circles.size(); ++i) {
    const ObjectState& c = circles[i];
    const Eigen::Vector2d w = c.center_m - p;
    const double dist = w.norm();
    if (dist - c.radius_m > c_.range_max_m) continue;  // slant range ≥ horizontal range
    double lo, hi;
    if (dist <= c.radius_m) {
      lo = -std::numbers::pi, hi = std::numbers::pi;  // inside the object: every beam hits
    } else {
      // The tangent directions: w/|w| turned by ± the half-angle h, sin h = λ/|w|. This interval
      // only chooses the beams to test; each is then tested exactly. It is padded by a beam on
      // each side and by ApproxAtan2's error bound, beyond the one-beam margin below, so it holds
      // every beam that the exact interval would have given.
      const double sin_h = c.radius_m / dist, cos_h = std::sqrt((1.0 - sin_h) * (1.0 + sin_h));
      const Eigen::Vector2d u = w / dist, n(-u.y(), u.x());
      const double mid = scan_angle(w);
      const double pad = step_rad_ + kApproxAtan2MaxErrorRad;
      lo = mid + WrapAngle(scan_angle(cos_h * u - sin_h * n) - mid) - pad;
      hi = mid + WrapAngle(scan_angle(cos_h * u + sin_h * n) - mid) + pad;
    }
    const Eigen::Vector2d f = -w;  // sensor relative to centre
    const double cc = f.squaredNorm() - c.radius_m * c.radius_m;
    for (double shift : {-2.0 * std::numbers::pi, 0.0, 2.0 * std::numbers::pi}) {
      const double a0 = std::max(lo + shift, first_rad_), a1 = std::min(hi + shift, last_rad);
      if (a0 > a1) continue;
      // One beam of margin each side; the exact test below decides.
      const int k0 = std::max(0, static_cast<int>(std::floor((a0 - first_rad_) / step_rad_)) - 1);
      const int k1 = std::min(beams_ - 1, static_cast<int>(std::ceil((a1 - first_rad_) / step_rad_)) + 1);
      // Ray p + s d: solve |d_h|² s² + 2 (d_h·f) s + |f|² − λ² = 0, nearest s ≥ 0. Two beams
      // at a time share each instruction (the same operations per beam, so the same bits).
      const auto record = [&](int k, double disc, double s_near, double s_far) {
        if (disc < 0.0) return;
        const double s = s_near < 0.0 ? s_far : s_near;
        if (s < c_.range_min_m || s > c_.range_max_m || s >= out.range_m[k]) return;
        out.range_m[k] = s;
        out.object[k] = static_cast<int>(i);
        touched_[k] = 1;
        k_min = std::min(k_min, k), k_max = std::max(k_max, k);
      };
      // Beams k and k_next in the two lanes (an odd count's last beam fills both).
      const auto solve_pair = [&](int k, int k_next) __attribute__((always_inline)) {
        const Double2 cos_k = {cos_[k], cos_[k_next]}, sin_k = {sin_[k], sin_[k_next]};
        const Double2 dx = cos_k * m(0, 0) + sin_k * m(0, 1), dy = cos_k * m(1, 0) + sin_k * m(1, 1);
        const Double2 aa = dx * dx + dy * dy, bb = dx * f.x() + dy * f.y();
        const Double2 disc = bb * bb - aa * cc;
        const Double2 root = Sqrt(disc);  // NaN in a lane that misses: record() drops it
        const Double2 s_near = (-bb - root) / aa, s_far = (-bb + root) / aa;
        record(k, disc[0], s_near[0], s_far[0]);
        if (k_next != k) record(k_next, disc[1], s_near[1], s_far[1]);
      };
      int k = k0;
      for (; k + 1 <= k1; k += 2) solve_pair(k, k + 1);
      if (k <= k1) solve_pair(k, k);
    }
  }
  // Hit beams in ascending order: one pass over the span the objects covered.
  for (int k = k_min; k <= k_max; ++k) {
    if (touched_[k]) out.hit_beams.push_back(k), touched_[k] = 0;
  }

  // Noise, then each return's world point: p + r d_h (d_h the beam's horizontal direction).
  constexpr std::uint64_t kNormalSlot = 0, kDropoutSlot = 1, kZigguratExtraSlot = 2;
  std::uint64_t block = std::numeric_limits<std::uint64_t>::max(), dropout_block = block;
  r123::Philox4x64::ctr_type words{}, dropout_words{};
  for (int k : out.hit_beams) {
    if (noise) {
      const auto beam = static_cast<std::uint64_t>(k);
      if (c_.dropout_probability > 0.0) {
        if (beam / 4 != dropout_block) dropout_block = beam / 4, dropout_words = noise->Words(scan_index, dropout_block, kDropoutSlot);
        if (UniformOpen01(dropout_words[beam % 4]) < c_.dropout_probability) {
          out.range_m[k] = kInf;  // stays in hit_beams so the next scan clears it
          continue;
        }
      }
      if (beam / 4 != block) block = beam / 4, words = noise->Words(scan_index, block, kNormalSlot);
      const double z = ZigguratNormal(words[beam % 4], *noise, scan_index, beam, kZigguratExtraSlot);
      const double sigma = out.range_m[k] < c_.noise_near_limit_m ? c_.noise_sigma_near_m : c_.noise_sigma_far_m;
      out.range_m[k] = std::max(0.0, out.range_m[k] + sigma * z);
    }
    out.point_m[k] = p + out.range_m[k] * (cos_[k] * m.col(0) + sin_[k] * m.col(1));
  }
}

}  // namespace saa::engine
