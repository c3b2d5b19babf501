#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "engine/detection.h"

namespace saa::engine {

/// Multi-object tracking (paper Section V-A; docs/model.md, "Sensing"): one constant-velocity Kalman filter per
/// object in the inertial frame.
///
/// Process noise: continuous white-noise acceleration of spectral density q per axis, so over
/// a step Δt, Q = q [Δt³/3, Δt²/2; Δt²/2, Δt] for each axis' (position, velocity). Measurement:
/// the detected centre with the detection's own covariance plus measurement_sigma_m² I (model
/// error: objects are not perfect circles, fits of short arcs are optimistic). For a detection
/// too small to fit, a track that already knows its radius re-places the centre that far behind
/// the visible surface (σ along the line of sight: radius_sigma_ratio · radius).
struct TrackingConfig {
  double process_noise_psd_m2ps3 = 0.5;   ///< q
  double measurement_sigma_m = 0.03;
  double radius_sigma_ratio = 0.1;
  double init_velocity_sigma_mps = 4.0;   ///< a new track's velocity is 0 ± this
  double gate_chi2 = 13.8;                ///< Mahalanobis gate: χ²(2) at 99.9 %
  int confirm_hits = 3;                   ///< M of …
  int confirm_window = 5;                 ///< … N scans confirm a track
  double memory_s = 2.0;                  ///< blind-zone memory: a confirmed track without
                                          ///< detections is predicted this long, then deleted
  double radius_smoothing = 0.2;          ///< exponential smoothing weight of a new radius
  int max_tracks = 64;

  bool operator==(const TrackingConfig&) const = default;
};

/// One tracked object.
struct Track {
  int id = 0;  ///< unique within a run, from 1
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();  ///< over (x, y, vx, vy)
  double radius_m = 0.0;
  bool confirmed = false;
  bool radius_fitted = false;   ///< radius_m comes from at least one fitted circle
  double time_s = 0.0;          ///< time of the estimate
  double last_update_s = 0.0;   ///< time of the last associated detection
  std::uint32_t history = 0;    ///< bit 0: hit in the latest scan, bit 1 the one before, …
  int scans = 0;                ///< scans since the track was opened, that one included
  int truth_object = -1;        ///< ground-truth object of the last associated detection (metrics)
};

/// Gated global-nearest-neighbour tracker: candidate (track, detection) pairs inside the gate
/// are assigned in order of increasing Mahalanobis distance. Update() does not allocate.
class Tracker {
 public:
  explicit Tracker(const TrackingConfig& c);
  /// Predicts every track to t_s, associates `detections`, updates, confirms, deletes, and
  /// opens tentative tracks for unassigned detections.
  void Update(double t_s, std::span<const Detection> detections);
  const std::vector<Track>& tracks() const { return tracks_; }

 private:
  struct Pair {
    float distance2;
    std::int16_t track, detection;
  };
  void Predict(Track& t, double t_s) const;
  /// The measurement a detection gives a track: centre z and its covariance r.
  void Measure(const Track& t, const Detection& d, Eigen::Vector2d& z, Eigen::Matrix2d& r) const;

  TrackingConfig c_;
  std::vector<Track> tracks_;
  std::vector<Pair> pairs_;
  std::vector<std::uint8_t> detection_used_, track_hit_;
  int next_id_ = 1;
};

}  // namespace saa::engine
