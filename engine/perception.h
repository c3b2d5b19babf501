#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "engine/detection.h"
#include "engine/lidar.h"
#include "engine/rng.h"
#include "engine/tracker.h"

namespace saa::engine {

enum class PerceptionMode {
  kLidar,        ///< scans → detections → tracks: what the onboard stack really knows
  kGroundTruth,  ///< exact object states as confirmed tracks (validation; docs/model.md, "Sensing"); the LIDAR still
                 ///< scans, for avoiders that read its returns
};
std::string_view ToString(PerceptionMode m);

struct PerceptionConfig {
  PerceptionMode mode = PerceptionMode::kLidar;
  LidarConfig lidar;
  DetectionConfig detection;
  TrackingConfig tracking;

  bool operator==(const PerceptionConfig&) const = default;
};

/// What the onboard stack knows about the objects. Evaluation and avoiders see only tracks();
/// metrics use ground truth. Update() runs at the LIDAR rate and does not allocate.
class Perception {
 public:
  /// `noise`: the encounter's LIDAR-noise stream (copied).
  Perception(const PerceptionConfig& c, std::size_t objects, const CounterRng& noise);

  /// One perception cycle at t_s from the UAV state among the objects' true footprints.
  void Update(double t_s, const StateVector& x, std::span<const ObjectState> truth);

  const std::vector<Track>& tracks() const { return mode_ == PerceptionMode::kLidar ? tracker_.tracks() : truth_tracks_; }
  const LidarScan& scan() const { return scan_; }
  const std::vector<Detection>& detections() const { return detections_; }
  PerceptionMode mode() const { return mode_; }
  std::uint64_t scans() const { return scan_index_; }

 private:
  PerceptionMode mode_;
  Lidar lidar_;
  Detector detector_;
  Tracker tracker_;
  CounterRng noise_;
  LidarScan scan_;
  std::vector<Detection> detections_;
  std::vector<Track> truth_tracks_;
  std::uint64_t scan_index_ = 0;
};

}  // namespace saa::engine
