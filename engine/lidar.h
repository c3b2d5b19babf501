#pragma once

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "engine/rng.h"
#include "engine/vehicle.h"
#include "engine/world.h"

namespace saa::engine {

/// A 2D scanning LIDAR modelled on the Hokuyo UTM-30LX (docs/model.md, "Sensing"): 270° field of view centred on
/// the nose, 0.25° steps (1081 beams), 0.1–30 m, 40 Hz. Datasheet accuracy: ±30 mm below 10 m,
/// ±50 mm to 30 m. Default noise: σ = 0.01 m below 10 m (±30 mm as 3σ) and 0.03 m beyond (a
/// deliberately pessimistic reading of ±50 mm).
struct LidarConfig {
  double fov_deg = 270.0;
  double resolution_deg = 0.25;
  double range_min_m = 0.1;
  double range_max_m = 30.0;
  double rate_hz = 40.0;                 ///< must divide the dynamics rate
  double noise_sigma_near_m = 0.01;      ///< Gaussian σ below noise_near_limit_m
  double noise_sigma_far_m = 0.03;       ///< Gaussian σ from noise_near_limit_m on
  double noise_near_limit_m = 10.0;
  double dropout_probability = 0.0;      ///< chance that a beam with a hit returns nothing

  bool operator==(const LidarConfig&) const = default;
  int beams() const;
};

/// One scan. Beam k points at body angle first_angle_rad + k · step_rad (positive to the right,
/// like yaw), in the body x–y plane; axis_x/axis_y are that plane's axes in the world frame.
struct LidarScan {
  std::vector<double> range_m;  ///< +inf: no return
  std::vector<int> object;      ///< index of the object hit (ground truth, for metrics), −1 none
  std::vector<int> hit_beams;   ///< beams that hit an object, ascending (a dropout keeps range +inf)
  std::vector<Eigen::Vector2d> point_m;  ///< world x–y point of each return (valid where has_return)
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_x = Eigen::Vector3d::UnitX();
  Eigen::Vector3d axis_y = Eigen::Vector3d::UnitY();
  double first_angle_rad = 0.0;
  double step_rad = 0.0;
  double range_max_m = 30.0;  ///< no return: nothing within this range
  double time_s = 0.0;

  bool has_return(int k) const { return range_m[k] < std::numeric_limits<double>::infinity(); }
  /// World-frame x–y point of beam k's return.
  const Eigen::Vector2d& Point(int k) const { return point_m[k]; }
};

/// Body → inertial rotation R(φ, θ, ψ) = R_z(ψ) R_y(θ) R_x(φ), as in Eq. 1 and 4.
Eigen::Matrix3d BodyToWorld(double roll_rad, double pitch_rad, double yaw_rad);

/// The LIDAR simulator. Work per scan grows with objects plus beams that hit: each circle's
/// bearing interval is mapped into the (tilted) scan plane and only the beams inside it are
/// intersected. Scan() does not allocate after construction.
class Lidar {
 public:
  explicit Lidar(const LidarConfig& c);

  /// Scans from the UAV state x among `circles`. Range noise and dropout come from `noise`:
  /// beam k's normal (ziggurat) from word k % 4 of block (scan_index, k / 4, slot 0), its
  /// dropout uniform from the same word of slot 1, and the rare extra words the ziggurat needs
  /// from (scan_index, k, slot ≥ 3). Every beam's draw depends only on (seed, encounter, scan,
  /// beam), never on the scene. Pass nullptr for a noiseless scan.
  void Scan(const StateVector& x, std::span<const ObjectState> circles, std::uint64_t scan_index,
            const CounterRng* noise, LidarScan& out) const;

  const LidarConfig& config() const { return c_; }
  LidarScan MakeScan() const;

 private:
  LidarConfig c_;
  int beams_;
  double first_rad_, step_rad_;
  std::vector<double> cos_, sin_;  // per beam, body frame
  mutable std::vector<std::uint8_t> touched_;  // per beam: hit by some object in this scan
};

}  // namespace saa::engine
