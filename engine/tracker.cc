#include "engine/tracker.h"

#include <algorithm>
#include <bit>

#include <Eigen/Dense>

namespace saa::engine {

namespace {
constexpr int kMaxDetectionsPerScan = 1024;
}

Tracker::Tracker(const TrackingConfig& c) : c_(c) {
  tracks_.reserve(c.max_tracks);
  pairs_.reserve(static_cast<std::size_t>(c.max_tracks) * kMaxDetectionsPerScan / 8);
  detection_used_.reserve(kMaxDetectionsPerScan);
  track_hit_.reserve(c.max_tracks);
}

void Tracker::Measure(const Track& t, const Detection& d, Eigen::Vector2d& z, Eigen::Matrix2d& r) const {
  const Eigen::Matrix2d floor = c_.measurement_sigma_m * c_.measurement_sigma_m * Eigen::Matrix2d::Identity();
  if (d.fitted || !t.radius_fitted) {
    z = d.center_m;
    r = d.covariance + floor;
    return;
  }
  // Too small to fit, but the track knows the object's size: the centre lies one radius from
  // the visible surface. A whole small object shows its near side, so behind it along the line
  // of sight; a truncated sliver may be any part of the rim, so towards the prediction.
  Eigen::Vector2d dir = d.los;
  if (d.truncated) {
    const Eigen::Vector2d to_track = t.position_m - d.surface_m;
    if (to_track.norm() > 1e-6) dir = to_track.normalized();
  }
  z = d.surface_m + t.radius_m * dir;
  r = UnfittedCovariance(d, dir, t.radius_m, c_.radius_sigma_ratio * t.radius_m) + floor;
}

void Tracker::Predict(Track& t, double t_s) const {
  const double dt = t_s - t.time_s;
  if (dt <= 0.0) return;
  Eigen::Matrix4d f = Eigen::Matrix4d::Identity();
  f(0, 2) = f(1, 3) = dt;
  const double q = c_.process_noise_psd_m2ps3;
  Eigen::Matrix4d qm = Eigen::Matrix4d::Zero();
  qm(0, 0) = qm(1, 1) = q * dt * dt * dt / 3.0;
  qm(0, 2) = qm(2, 0) = qm(1, 3) = qm(3, 1) = q * dt * dt / 2.0;
  qm(2, 2) = qm(3, 3) = q * dt;
  t.position_m += dt * t.velocity_mps;
  t.covariance = f * t.covariance * f.transpose() + qm;
  t.time_s = t_s;
}

void Tracker::Update(double t_s, std::span<const Detection> detections) {
  const std::size_t n_det = std::min<std::size_t>(detections.size(), kMaxDetectionsPerScan);
  for (Track& t : tracks_) Predict(t, t_s);

  // Candidate pairs inside the gate.
  pairs_.clear();
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    for (std::size_t j = 0; j < n_det; ++j) {
      Eigen::Vector2d z;
      Eigen::Matrix2d r;
      Measure(t, detections[j], z, r);
      const Eigen::Vector2d nu = z - t.position_m;
      const double d2 = nu.dot((t.covariance.topLeftCorner<2, 2>() + r).inverse() * nu);
      if (d2 <= c_.gate_chi2 && pairs_.size() < pairs_.capacity()) {
        pairs_.push_back({static_cast<float>(d2), static_cast<std::int16_t>(i), static_cast<std::int16_t>(j)});
      }
    }
  }
  std::sort(pairs_.begin(), pairs_.end(), [](const Pair& a, const Pair& b) {
    return a.distance2 != b.distance2 ? a.distance2 < b.distance2
                                      : (a.track != b.track ? a.track < b.track : a.detection < b.detection);
  });
  detection_used_.assign(n_det, 0);
  track_hit_.assign(tracks_.size(), 0);

  // Greedy global nearest neighbour, then the Kalman update of each assigned track.
  for (const Pair& p : pairs_) {
    if (track_hit_[p.track] || detection_used_[p.detection]) continue;
    track_hit_[p.track] = detection_used_[p.detection] = 1;
    Track& t = tracks_[p.track];
    const Detection& d = detections[p.detection];
    Eigen::Vector2d z;
    Eigen::Matrix2d r;
    Measure(t, d, z, r);
    const Eigen::Matrix2d s = t.covariance.topLeftCorner<2, 2>() + r;
    const Eigen::Matrix<double, 4, 2> k = t.covariance.leftCols<2>() * s.inverse();
    const Eigen::Vector2d nu = z - t.position_m;
    t.position_m += k.topRows<2>() * nu;
    t.velocity_mps += k.bottomRows<2>() * nu;
    // Joseph form keeps the covariance symmetric positive definite.
    Eigen::Matrix4d ikh = Eigen::Matrix4d::Identity();
    ikh.leftCols<2>() -= k;
    t.covariance = ikh * t.covariance * ikh.transpose() + k * r * k.transpose();
    if (d.fitted) {
      t.radius_m = t.radius_fitted ? (1 - c_.radius_smoothing) * t.radius_m + c_.radius_smoothing * d.radius_m : d.radius_m;
      t.radius_fitted = true;
    } else if (!t.radius_fitted) {
      t.radius_m = std::max(t.radius_m, d.radius_m);
    }
    t.last_update_s = t_s;
    t.truth_object = d.truth_object;
  }

  // History, confirmation (M of N) and deletion.
  const std::uint32_t window = (1u << c_.confirm_window) - 1u;
  for (std::size_t i = 0; i < tracks_.size(); ++i) {
    Track& t = tracks_[i];
    t.history = (t.history << 1) | static_cast<std::uint32_t>(track_hit_[i]);
    ++t.scans;
    if (!t.confirmed && std::popcount(t.history & window) >= c_.confirm_hits) t.confirmed = true;
  }
  std::erase_if(tracks_, [&](const Track& t) {
    if (t.confirmed) return t_s - t.last_update_s > c_.memory_s;
    // Tentative: dropped once its hits plus the scans left in its first N cannot reach M.
    const int hits = std::popcount(t.history & window);
    return hits + std::max(0, c_.confirm_window - t.scans) < c_.confirm_hits;
  });

  // New tentative tracks for unassigned detections.
  for (std::size_t j = 0; j < n_det; ++j) {
    if (detection_used_[j] || static_cast<int>(tracks_.size()) >= c_.max_tracks) continue;
    const Detection& d = detections[j];
    // A sliver cut off by the field of view or an occluder says too little to start a track;
    // an object coming into view is fitted a few scans later.
    if (d.truncated && !d.fitted) continue;
    Track t;
    t.id = next_id_++;
    t.position_m = d.center_m;
    t.radius_m = d.radius_m;
    t.radius_fitted = d.fitted;
    t.covariance = Eigen::Matrix4d::Zero();
    t.covariance.topLeftCorner<2, 2>() =
        d.covariance + c_.measurement_sigma_m * c_.measurement_sigma_m * Eigen::Matrix2d::Identity();
    t.covariance(2, 2) = t.covariance(3, 3) = c_.init_velocity_sigma_mps * c_.init_velocity_sigma_mps;
    t.time_s = t.last_update_s = t_s;
    t.history = 1;
    t.scans = 1;
    t.truth_object = d.truth_object;
    t.confirmed = c_.confirm_hits <= 1;
    tracks_.push_back(t);
  }
}

}  // namespace saa::engine
