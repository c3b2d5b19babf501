#pragma once

#include <vector>

#include <Eigen/Core>

#include "engine/lidar.h"

namespace saa::engine {

/// Segmentation and circle fitting of LIDAR scans (docs/model.md, "Sensing").
struct DetectionConfig {
  /// Adaptive breakpoint detector (Borges & Aldon 2004): consecutive returns belong together
  /// while |p_k − p_{k−1}| ≤ r_{k−1} sin Δφ / sin(λ − Δφ) + 3 σ_r.
  double breakpoint_lambda_deg = 10.0;
  double breakpoint_sigma_m = 0.03;
  int max_gap_beams = 2;       ///< beams without return a cluster may bridge (dropouts)
  int min_points = 2;          ///< smaller clusters are dropped as noise
  int min_fit_points = 5;      ///< below this a circle is not fitted (see Detection::fitted)
  double max_radius_m = 10.0;  ///< fits beyond this are rejected as degenerate (a wall-like arc)
  double default_radius_m = 0.5;  ///< radius assumed for clusters too small to fit
  double fit_sigma_floor_m = 0.01;  ///< lower bound of the σ behind a fit's covariance

  bool operator==(const DetectionConfig&) const = default;
};

/// One detected object: a circle in the world x–y plane.
struct Detection {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Identity();  ///< of center_m [m²]
  double radius_m = 0.0;
  int points = 0;
  /// True when the circle was fitted to the points; covariance is then the fit's own,
  /// σ² (JᵀJ)⁻¹ with σ from the residuals (at least the configured floor). False for clusters
  /// too small (or arcs too flat) to fit: the centre is placed radius_m behind the cluster's
  /// middle point along the line of sight, radius_m = max(default_radius_m, chord / 2), and the
  /// tracker may redo that with a better radius (see surface_m, los).
  bool fitted = false;
  /// The cluster ends at the edge of the field of view or next to a nearer return: part of the
  /// object may be hidden, so the cluster's middle need not face the sensor.
  bool truncated = false;
  Eigen::Vector2d surface_m = Eigen::Vector2d::Zero();  ///< the cluster's middle point
  Eigen::Vector2d los = Eigen::Vector2d::UnitX();       ///< unit line of sight to surface_m
  double chord_m = 0.0;                                 ///< first-to-last point distance
  int truth_object = -1;  ///< ground-truth object of the cluster's middle beam, for metrics only
};

/// A fitted circle with the covariance of its centre.
struct CircleFit {
  Eigen::Vector2d center_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  Eigen::Matrix2d center_covariance = Eigen::Matrix2d::Zero();  ///< σ² (JᵀJ)⁻¹, centre block
  double rms_residual_m = 0.0;
};

/// Least-squares circle through points: Taubin's algebraic fit (Newton on its characteristic
/// polynomial, as in Chernov's reference code), refined by Gauss–Newton on the geometric
/// distances. σ for the covariance is max(sigma_floor_m, residual RMS · √(n / (n − 3))).
/// Returns false when fewer than 3 points or degenerate (collinear).
bool FitCircle(const Eigen::Vector2d* points, int n, double sigma_floor_m, CircleFit& fit);

/// Covariance of an unfitted detection's centre placed radius_m from surface_m in direction
/// `dir` (unit): σ along dir = radius_sigma_m; across it, radius_m if the cluster is truncated
/// (which part of the object shows is unknown), else half the chord.
Eigen::Matrix2d UnfittedCovariance(const Detection& d, const Eigen::Vector2d& dir, double radius_m,
                                   double radius_sigma_m);

/// Turns scans into detections. Detect() does not allocate after construction.
class Detector {
 public:
  /// `step_rad`: the LIDAR's angular step between beams.
  Detector(const DetectionConfig& c, int beams, double step_rad);
  /// Replaces `out` with the detections of `scan` (out's capacity is reused).
  void Detect(const LidarScan& scan, std::vector<Detection>& out);

 private:
  void Emit(const LidarScan& scan, std::vector<Detection>& out);  // the current cluster

  DetectionConfig c_;
  std::vector<double> breakpoint_factor_;  // per beam gap g: sin(g Δφ) / sin(λ − g Δφ), 0 if g Δφ ≥ λ
  std::vector<Eigen::Vector2d> points_;  // the current cluster's world points
  std::vector<int> beams_;               // their beam indices
};

}  // namespace saa::engine
