#include "python/python_avoider.h"

#include <pybind11/numpy.h>

#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>
#include <vector>

#include "avoiders/avoider.h"
#include "engine/json_input.h"

namespace saa::python {
namespace {

using namespace py::literals;

using Array = py::array_t<double>;

Array Vector(const Eigen::Vector2d& v) {
  Array a(2);
  a.mutable_at(0) = v.x(), a.mutable_at(1) = v.y();
  return a;
}

// n × 2 rows of get(i), n values of get(i) (doubles or ints).
template <class Get>
Array Rows(std::size_t n, Get get) {
  Array a({static_cast<py::ssize_t>(n), py::ssize_t{2}});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d v = get(i);
    w(i, 0) = v.x(), w(i, 1) = v.y();
  }
  return a;
}
template <class T, class Get>
py::array_t<T> Column(std::size_t n, Get get) {
  py::array_t<T> a(static_cast<py::ssize_t>(n));
  auto w = a.template mutable_unchecked<1>();
  for (std::size_t i = 0; i < n; ++i) w(i) = static_cast<T>(get(i));
  return a;
}

// The threats, the tracks and the scan as Python sees them: attributes holding arrays.
struct Threats {
  Array position_m, velocity_mps, radius_m, range_m, rd_m, los_rad, range_rate_mps, los_rate_radps, ttc_s;
  py::array_t<std::int64_t> track_id;
  py::array zone;
  std::size_t size = 0;
};
struct Tracks {
  Array position_m, velocity_mps, radius_m, time_s;
  py::array_t<std::int64_t> id;
  py::array_t<bool> confirmed;
  std::size_t size = 0;
};
struct Scan {
  Array range_m, angle_rad, point_m;
  double range_max_m = 0.0, time_s = 0.0;
};
struct Input {
  double t_s = 0.0, uav_yaw_rad = 0.0, yaw_at_onset_rad = 0.0, altitude_m = 0.0, r_max_mps = 0.0, uav_radius_m = 0.0;
  Array uav_position_m, uav_velocity_mps, pilot_velocity_mps;
  Threats threats;
  Tracks tracks;
  py::object scan = py::none();
};

py::array Zones(std::span<const engine::Threat> threats) {
  py::list names;
  for (const engine::Threat& t : threats) names.append(py::str(std::string(engine::ToString(t.engagement.zone))));
  return py::module_::import("numpy").attr("array")(names, "dtype"_a = "<U7");
}

// One Python avoider instance, made by calling its class.
class PythonAvoider final : public engine::Avoider {
 public:
  explicit PythonAvoider(const py::object& cls) {
    py::gil_scoped_acquire gil;
    object_ = cls();
    name_ = py::str(object_.attr("name"));
    command_ = object_.attr("command");
    if (py::hasattr(object_, "reset")) reset_ = object_.attr("reset");
  }
  ~PythonAvoider() override {
    py::gil_scoped_acquire gil;
    command_ = py::object(), reset_ = py::object(), object_ = py::object();
  }
  PythonAvoider(const PythonAvoider&) = delete;
  PythonAvoider& operator=(const PythonAvoider&) = delete;

  std::string_view name() const override { return name_; }

  void Reset() override {
    py::gil_scoped_acquire gil;
    if (!reset_) return;
    try {
      reset_();
    } catch (const py::error_already_set& e) {
      throw std::runtime_error(name_ + ".reset() raised " + e.what());
    }
  }

  engine::AvoiderOutput Command(const engine::AvoiderInput& in) override {
    py::gil_scoped_acquire gil;
    try {
      const py::object result = command_(InputToPython(in));
      const auto v = py::array_t<double, py::array::forcecast>::ensure(result);
      if (!v || v.ndim() != 1 || v.size() != 2) {
        throw std::runtime_error(name_ + ".command() returned " + std::string(py::repr(result)) +
                                 ", not a velocity (two numbers: vx, vy in m/s)");
      }
      engine::AvoiderOutput out;
      out.velocity_mps = Eigen::Vector2d(v.at(0), v.at(1));
      return out;
    } catch (const py::error_already_set& e) {
      throw std::runtime_error(name_ + ".command() raised " + e.what());
    }
  }

 private:
  py::object object_, command_, reset_;
  std::string name_;
};

struct NoSettings {};

}  // namespace

py::object InputToPython(const engine::AvoiderInput& in) {
  Input p;
  p.t_s = in.t_s, p.uav_yaw_rad = in.uav_yaw_rad, p.yaw_at_onset_rad = in.yaw_at_onset_rad, p.altitude_m = in.altitude_m;
  p.r_max_mps = in.r_max_mps, p.uav_radius_m = in.uav_radius_m;
  p.uav_position_m = Vector(in.uav_position_m), p.uav_velocity_mps = Vector(in.uav_velocity_mps);
  p.pilot_velocity_mps = Vector(in.pilot_velocity_mps);
  const std::span<const engine::Threat> th = in.threats;
  const std::size_t n = th.size();
  Threats& t = p.threats;
  t.size = n;
  t.position_m = Rows(n, [&](std::size_t i) { return th[i].position_m; });
  t.velocity_mps = Rows(n, [&](std::size_t i) { return th[i].velocity_mps; });
  t.radius_m = Column<double>(n, [&](std::size_t i) { return th[i].radius_m; });
  t.track_id = Column<std::int64_t>(n, [&](std::size_t i) { return th[i].track_id; });
  t.range_m = Column<double>(n, [&](std::size_t i) { return th[i].engagement.range_m; });
  t.rd_m = Column<double>(n, [&](std::size_t i) { return th[i].engagement.rd_m; });
  t.los_rad = Column<double>(n, [&](std::size_t i) { return th[i].engagement.los_rad; });
  t.range_rate_mps = Column<double>(n, [&](std::size_t i) { return th[i].engagement.range_rate_mps; });
  t.los_rate_radps = Column<double>(n, [&](std::size_t i) { return th[i].engagement.los_rate_radps; });
  t.ttc_s = Column<double>(n, [&](std::size_t i) { return th[i].engagement.ttc_s; });
  t.zone = Zones(th);
  const std::span<const engine::Track> tr = in.tracks;
  const std::size_t m = tr.size();
  Tracks& k = p.tracks;
  k.size = m;
  k.position_m = Rows(m, [&](std::size_t i) { return tr[i].position_m; });
  k.velocity_mps = Rows(m, [&](std::size_t i) { return tr[i].velocity_mps; });
  k.radius_m = Column<double>(m, [&](std::size_t i) { return tr[i].radius_m; });
  k.time_s = Column<double>(m, [&](std::size_t i) { return tr[i].time_s; });
  k.id = Column<std::int64_t>(m, [&](std::size_t i) { return tr[i].id; });
  k.confirmed = Column<bool>(m, [&](std::size_t i) { return tr[i].confirmed; });
  if (in.scan) {
    const engine::LidarScan& s = *in.scan;
    const std::size_t beams = s.range_m.size();
    Scan scan;
    scan.range_m = Column<double>(beams, [&](std::size_t i) { return s.range_m[i]; });
    scan.angle_rad =
        Column<double>(beams, [&](std::size_t i) { return s.first_angle_rad + static_cast<double>(i) * s.step_rad; });
    scan.point_m = Rows(beams, [&](std::size_t i) {
      return s.has_return(static_cast<int>(i)) ? s.point_m[i]
                                               : Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
    });
    scan.range_max_m = s.range_max_m, scan.time_s = s.time_s;
    p.scan = py::cast(std::move(scan));
  }
  return py::cast(std::move(p));
}

void BindAvoiderInput(py::module_& m) {
  py::class_<Threats>(m, "Threats", "The threats, one row each: the tracks the emergency evaluation found threatening")
      .def_readonly("position_m", &Threats::position_m, "n × 2 positions (m)")
      .def_readonly("velocity_mps", &Threats::velocity_mps, "n × 2 velocities (m/s)")
      .def_readonly("radius_m", &Threats::radius_m)
      .def_readonly("track_id", &Threats::track_id)
      .def_readonly("range_m", &Threats::range_m, "R, centre to centre")
      .def_readonly("rd_m", &Threats::rd_m, "R_d = R − γ4 − λ")
      .def_readonly("los_rad", &Threats::los_rad, "σ, the bearing from the UAV")
      .def_readonly("range_rate_mps", &Threats::range_rate_mps, "Ṙ")
      .def_readonly("los_rate_radps", &Threats::los_rate_radps, "σ̇")
      .def_readonly("ttc_s", &Threats::ttc_s, "time to collision (inf: none)")
      .def_readonly("zone", &Threats::zone, "omega, A, C, D or outside")
      .def("__len__", [](const Threats& t) { return t.size; });
  py::class_<Tracks>(m, "Tracks", "Every track, threatening or not, one row each")
      .def_readonly("position_m", &Tracks::position_m)
      .def_readonly("velocity_mps", &Tracks::velocity_mps)
      .def_readonly("radius_m", &Tracks::radius_m)
      .def_readonly("time_s", &Tracks::time_s, "time of the estimate")
      .def_readonly("id", &Tracks::id)
      .def_readonly("confirmed", &Tracks::confirmed)
      .def("__len__", [](const Tracks& t) { return t.size; });
  py::class_<Scan>(m, "Scan", "The last LIDAR scan, one entry per beam")
      .def_readonly("range_m", &Scan::range_m, "range of each beam's return (inf: none)")
      .def_readonly("angle_rad", &Scan::angle_rad, "each beam's angle in the scan plane")
      .def_readonly("point_m", &Scan::point_m, "beams × 2 world x–y points of the returns (NaN: none)")
      .def_readonly("range_max_m", &Scan::range_max_m)
      .def_readonly("time_s", &Scan::time_s);
  py::class_<Input>(m, "AvoiderInput", "Everything an avoider may use (docs/model.md, \"Avoiders\")")
      .def_readonly("t_s", &Input::t_s)
      .def_readonly("uav_position_m", &Input::uav_position_m)
      .def_readonly("uav_velocity_mps", &Input::uav_velocity_mps)
      .def_readonly("uav_yaw_rad", &Input::uav_yaw_rad)
      .def_readonly("yaw_at_onset_rad", &Input::yaw_at_onset_rad)
      .def_readonly("altitude_m", &Input::altitude_m)
      .def_readonly("pilot_velocity_mps", &Input::pilot_velocity_mps)
      .def_readonly("r_max_mps", &Input::r_max_mps)
      .def_readonly("uav_radius_m", &Input::uav_radius_m)
      .def_readonly("threats", &Input::threats)
      .def_readonly("tracks", &Input::tracks)
      .def_readonly("scan", &Input::scan, "the last scan, or None");
}

void RegisterPythonAvoider(const py::object& cls) {
  if (!py::hasattr(cls, "name") || !py::isinstance<py::str>(cls.attr("name"))) {
    throw engine::InputError(std::string(py::repr(cls)) + ": a Python avoider needs a class attribute `name` (a str)");
  }
  if (!py::hasattr(cls, "command")) {
    throw engine::InputError(std::string(py::repr(cls)) + ": a Python avoider needs a method command(input) -> velocity");
  }
  const std::string name = py::str(cls.attr("name"));
  std::string summary = "A Python avoider";
  if (py::hasattr(cls, "__doc__") && py::isinstance<py::str>(cls.attr("__doc__"))) {
    const std::string doc = py::str(cls.attr("__doc__"));
    const std::size_t start = doc.find_first_not_of(" \n\t");
    if (start != std::string::npos) summary = doc.substr(start, doc.find('\n', start) - start);
  }
  // Kept for the life of the process: the registry outlives the interpreter's objects, and a
  // class object must not be released after the interpreter has gone.
  const auto* kept = new py::object(cls);
  avoiders::AvoiderType<NoSettings> type;
  type.name = name;
  type.summary = summary;
  type.read = [](avoiders::SettingsReader r) {
    r.Finish();  // a Python avoider is configured in Python: its section must be empty
    return NoSettings{};
  };
  type.write = [](const NoSettings&) { return nlohmann::ordered_json::object(); };
  type.make = [kept](const NoSettings&) -> std::unique_ptr<engine::Avoider> { return std::make_unique<PythonAvoider>(*kept); };
  avoiders::RegisterAvoider(std::move(type));
}

}  // namespace saa::python
