#include "engine/perception.h"

#include "engine/angles.h"

namespace saa::engine {

std::string_view ToString(PerceptionMode m) { return m == PerceptionMode::kLidar ? "lidar" : "ground_truth"; }

Perception::Perception(const PerceptionConfig& c, std::size_t objects, const CounterRng& noise)
    : mode_(c.mode),
      lidar_(c.lidar),
      detector_(c.detection, c.lidar.beams(), DegToRad(c.lidar.resolution_deg)),
      tracker_(c.tracking),
      noise_(noise),
      scan_(lidar_.MakeScan()) {
  detections_.reserve(static_cast<std::size_t>(c.lidar.beams()));
  truth_tracks_.resize(objects);
}

void Perception::Update(double t_s, const StateVector& x, std::span<const ObjectState> truth) {
  const std::uint64_t index = scan_index_++;
  // The scan runs in both modes: range-based avoiders read the sensor's returns even when the
  // tracks are ground truth.
  lidar_.Scan(x, truth, index, &noise_, scan_);
  scan_.time_s = t_s;
  if (mode_ == PerceptionMode::kGroundTruth) {
    for (std::size_t i = 0; i < truth.size() && i < truth_tracks_.size(); ++i) {
      Track& t = truth_tracks_[i];
      t.id = static_cast<int>(i) + 1;
      t.position_m = truth[i].center_m;
      t.velocity_mps = truth[i].velocity_mps;
      t.radius_m = truth[i].radius_m;
      t.covariance.setZero();
      t.confirmed = t.radius_fitted = true;
      t.time_s = t.last_update_s = t_s;
      t.truth_object = static_cast<int>(i);
    }
    return;
  }
  detector_.Detect(scan_, detections_);
  tracker_.Update(t_s, detections_);
}

}  // namespace saa::engine
