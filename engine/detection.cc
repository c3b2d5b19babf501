#include "engine/detection.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Core>

#include "engine/angles.h"
#include "engine/simd.h"

namespace saa::engine {
namespace {

// The inverse of the symmetric 3×3 matrix [[a, b, c], [b, d, e], [c, e, f]] by its cofactors.
struct SymmetricInverse3 {
  SymmetricInverse3() = default;
  SymmetricInverse3(double a, double b, double c, double d, double e, double f) {
    const double c00 = d * f - e * e, c01 = c * e - b * f, c02 = b * e - c * d;
    const double inv_det = 1.0 / (a * c00 + b * c01 + c * c02);
    m00 = c00 * inv_det, m01 = c01 * inv_det, m02 = c02 * inv_det;
    m11 = (a * f - c * c) * inv_det, m12 = (b * c - a * e) * inv_det, m22 = (a * d - b * b) * inv_det;
  }
  Eigen::Vector3d Times(double x, double y, double z) const {
    return {m00 * x + m01 * y + m02 * z, m01 * x + m11 * y + m12 * z, m02 * x + m12 * y + m22 * z};
  }
  Eigen::Matrix2d TopLeft() const { return (Eigen::Matrix2d() << m00, m01, m01, m11).finished(); }

  double m00 = 0, m01 = 0, m02 = 0, m11 = 0, m12 = 0, m22 = 0;
};

}  // namespace

bool FitCircle(const Eigen::Vector2d* pts, int n, double sigma_floor_m, CircleFit& fit) {
  if (n < 3) return false;
  // Taubin fit, centred on the mean for conditioning.
  // The sums of x and of y terms share two-lane instructions (x in one lane, y in the other);
  // each sum still adds its terms in point order, so the bits are those of one sum at a time.
  const auto load = [&](int i) { return Double2{pts[i].x(), pts[i].y()}; };
  Double2 sum = {0.0, 0.0};
  for (int i = 0; i < n; ++i) sum += load(i);
  const Double2 mean2 = sum / static_cast<double>(n);
  const Eigen::Vector2d mean(mean2[0], mean2[1]);
  Double2 m_xx_yy = {0.0, 0.0}, m_xz_yz = {0.0, 0.0};
  double mxy = 0, mzz = 0;
  for (int i = 0; i < n; ++i) {
    const Double2 d = load(i) - mean2, sq = d * d;
    const double zi = sq[0] + sq[1];
    mxy += d[0] * d[1], m_xx_yy += sq, m_xz_yz += d * zi, mzz += zi * zi;
  }
  double mxx = m_xx_yy[0], myy = m_xx_yy[1], mxz = m_xz_yz[0], myz = m_xz_yz[1];
  mxx /= n, myy /= n, mxy /= n, mxz /= n, myz /= n, mzz /= n;
  const double mz = mxx + myy, cov_xy = mxx * myy - mxy * mxy, var_z = mzz - mz * mz;
  const double a3 = 4 * mz, a2 = -3 * mz * mz - mzz;
  const double a1 = var_z * mz + 4 * cov_xy * mz - mxz * mxz - myz * myz;
  const double a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov_xy;
  double x = 0.0, y = a0;
  for (int iter = 0; iter < 99; ++iter) {  // Newton from x = 0 finds the root Taubin needs
    const double dy = a1 + x * (2 * a2 + 3 * a3 * x);
    const double x_new = x - y / dy;
    if (x_new == x || !std::isfinite(x_new)) break;
    const double y_new = a0 + x_new * (a1 + x_new * (a2 + x_new * a3));
    if (std::abs(y_new) >= std::abs(y)) break;
    x = x_new, y = y_new;
  }
  const double det = x * x - x * mz + cov_xy;
  if (!(std::abs(det) > 1e-300)) return false;
  Eigen::Vector2d c((mxz * (myy - x) - myz * mxy) / det / 2, (myz * (mxx - x) - mxz * mxy) / det / 2);
  double r = std::sqrt(c.squaredNorm() + mz);
  c += mean;
  if (!std::isfinite(r) || !c.allFinite()) return false;

  // Gauss–Newton on Σ (‖p_i − c‖ − r)²: the geometric fit, less biased under noise. The Jacobian
  // row of point i is (−u_x, −u_y, −1) with u the unit vector from the centre, so JᵀJ and Jᵀr
  // are six and three running sums. From Taubin's estimate two or three iterations reach the
  // micrometre.
  // JᵀJ = [[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, n]] is symmetric positive definite for
  // points on an arc; its inverse by cofactors (the 3×3 closed form) gives the step and, at
  // the end, the covariance.
  SymmetricInverse3 inv;
  double sse = 0.0;
  for (int iter = 0; iter < 6; ++iter) {
    Double2 s_xx_yy = {0.0, 0.0}, s_x_y = {0.0, 0.0}, r_x_y = {0.0, 0.0};
    double sxy = 0, rr = 0;
    int used = 0;
    sse = 0.0;
    const Double2 c2 = {c.x(), c.y()};
    const auto accumulate = [&](Double2 d, double dist, double inv_dist) {
      if (dist < 1e-12) return;
      const double e = dist - r;
      const Double2 u = d * inv_dist;
      s_xx_yy += u * u, sxy += u[0] * u[1], s_x_y += u;
      r_x_y += u * e, rr += e;
      sse += e * e;
      ++used;
    };
    // Two points share one square root and one division (sqrtpd, divpd: each lane correctly
    // rounded, as the scalar instruction); the sums still take the points one at a time, in
    // order. The divider is what a point costs most of. An odd count's last point fills both.
    for (int i = 0; i < n; i += 2) {
      const int next = std::min(i + 1, n - 1);
      const Double2 d0 = load(i) - c2, d1 = load(next) - c2, sq0 = d0 * d0, sq1 = d1 * d1;
      const Double2 dist = Sqrt(Double2{sq0[0], sq1[0]} + Double2{sq0[1], sq1[1]});
      const Double2 inv_dist = 1.0 / dist;
      accumulate(d0, dist[0], inv_dist[0]);
      if (next != i) accumulate(d1, dist[1], inv_dist[1]);
    }
    inv = SymmetricInverse3(s_xx_yy[0], sxy, s_x_y[0], s_xx_yy[1], s_x_y[1], used);
    const double rx = r_x_y[0], ry = r_x_y[1];
    // Gauss–Newton: step = −(JᵀJ)⁻¹ Jᵀr with Jᵀr = −(rx, ry, rr).
    const Eigen::Vector3d step = inv.Times(rx, ry, rr);
    if (!step.allFinite()) break;
    c += step.head<2>();
    r += step[2];
    if (step.norm() < 1e-6) break;  // a micrometre: far below the range noise
  }
  if (!std::isfinite(r) || r <= 0.0 || !c.allFinite()) return false;
  const double rms = std::sqrt(sse / n);
  const double sigma = std::max(sigma_floor_m, n > 3 ? rms * std::sqrt(double(n) / (n - 3)) : sigma_floor_m);
  const Eigen::Matrix2d cov = sigma * sigma * inv.TopLeft();
  if (!cov.allFinite()) return false;
  fit.center_m = c;
  fit.radius_m = r;
  fit.center_covariance = cov;
  fit.rms_residual_m = rms;
  return true;
}

Detector::Detector(const DetectionConfig& c, int beams, double step_rad) : c_(c) {
  const double lambda = DegToRad(c.breakpoint_lambda_deg);
  for (int g = 0; g <= c.max_gap_beams + 1; ++g) {
    const double dphi = g * step_rad;
    breakpoint_factor_.push_back(dphi < lambda ? std::sin(dphi) / std::sin(lambda - dphi) : 0.0);
  }
  points_.reserve(beams);
  beams_.reserve(beams);
}

void Detector::Emit(const LidarScan& scan, std::vector<Detection>& out) {
  const int count = static_cast<int>(points_.size());
  if (count < c_.min_points) return;
  Detection d;
  d.points = count;
  d.truth_object = scan.object[beams_[count / 2]];
  const Eigen::Vector2d sensor = scan.origin_m.head<2>();
  d.surface_m = points_[count / 2];
  d.los = (d.surface_m - sensor).normalized();
  d.chord_m = (points_[count - 1] - points_[0]).norm();
  // Truncated: at a field-of-view edge, or a neighbouring beam returns nearer (occlusion).
  const int k_first = beams_.front(), k_last = beams_.back();
  const int n_beams = static_cast<int>(scan.range_m.size());
  const auto nearer = [&](int k, int neighbour) {
    return neighbour >= 0 && neighbour < n_beams && scan.range_m[neighbour] < scan.range_m[k];
  };
  d.truncated = k_first == 0 || k_last == n_beams - 1 || nearer(k_first, k_first - 1) || nearer(k_last, k_last + 1);

  CircleFit fit;
  bool ok = count >= c_.min_fit_points && FitCircle(points_.data(), count, c_.fit_sigma_floor_m, fit);
  // A fit must be a plausible object: bounded radius, and the arc must face the sensor (the
  // centre lies beyond the points, not in front of them).
  ok = ok && fit.radius_m <= c_.max_radius_m && (fit.center_m - sensor).norm() > (d.surface_m - sensor).norm();
  if (ok) {
    d.fitted = true;
    d.center_m = fit.center_m;
    d.radius_m = fit.radius_m;
    d.covariance = fit.center_covariance;
  } else {
    d.fitted = false;
    d.radius_m = std::max(c_.default_radius_m, 0.5 * d.chord_m);
    d.center_m = d.surface_m + d.radius_m * d.los;
    d.covariance = UnfittedCovariance(d, d.los, d.radius_m, d.radius_m);
  }
  out.push_back(d);
}

Eigen::Matrix2d UnfittedCovariance(const Detection& d, const Eigen::Vector2d& dir, double radius_m,
                                   double radius_sigma_m) {
  // Along dir the radius is the uncertainty; across it, where on the object the visible sliver
  // lies: anywhere within the radius when truncated, else within half the chord.
  const double along = radius_sigma_m;
  const double across = d.truncated ? radius_m : std::max(0.5 * d.chord_m, 0.05);
  const Eigen::Vector2d perp(-dir.y(), dir.x());
  return along * along * dir * dir.transpose() + across * across * perp * perp.transpose();
}

void Detector::Detect(const LidarScan& scan, std::vector<Detection>& out) {
  out.clear();
  points_.clear();
  beams_.clear();
  int last = -1;  // beam of the previous return in the current cluster
  for (int k : scan.hit_beams) {
    if (!scan.has_return(k)) continue;
    const Eigen::Vector2d& p = scan.Point(k);
    if (last >= 0) {
      const int gap = k - last;
      const bool far_apart =
          gap > c_.max_gap_beams + 1 ||
          (p - points_.back()).norm() > scan.range_m[last] * breakpoint_factor_[gap] + 3.0 * c_.breakpoint_sigma_m;
      if (far_apart) {
        Emit(scan, out);
        points_.clear();
        beams_.clear();
      }
    }
    points_.push_back(p);
    beams_.push_back(k);
    last = k;
  }
  if (!points_.empty()) Emit(scan, out);
}

}  // namespace saa::engine
