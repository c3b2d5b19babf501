// saa._saa: the C++ side of the Python package. Each function calls what the saa command's
// subcommand calls (runner, reports, avoiders), with the GIL released for the flight; the
// Python layer (saa/__init__.py) turns the JSON documents into dicts and the columns into
// NumPy structured arrays.

#include <omp.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <csignal>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "avoiders/plugins.h"
#include "engine/config.h"
#include "python/python_avoider.h"
#include "reports/campaign.h"
#include "reports/estimate.h"
#include "reports/falsify.h"
#include "reports/replay.h"
#include "reports/sweep.h"
#include "reports/verdict.h"
#include "runner/campaign.h"
#include "runner/journal.h"
#include "runner/output_file.h"
#include "runner/versions.h"
#include "sampler/estimate.h"
#include "sampler/falsify.h"
#include "sampler/sampler.h"

namespace saa::python {
namespace {

using json = nlohmann::ordered_json;

// Where a config comes from: a file, a JSON text (a Python dict, named `source` in messages),
// or neither (the built-in default).
struct Source {
  std::string path, text, name;
};

json ParseText(const Source& s) {
  try {
    return json::parse(s.text);
  } catch (const json::exception& e) {
    throw engine::InputError(s.name + ": " + e.what());
  }
}

sampler::CampaignConfig LoadCampaign(const Source& s, const runner::CampaignOverrides& o) {
  if (!s.path.empty()) return runner::ResolveCampaign(sampler::LoadCampaign(s.path), s.path, o);
  if (!s.text.empty()) return runner::ResolveCampaign(sampler::CampaignFromJson(ParseText(s), s.name), s.name, o);
  return runner::ResolveCampaign(sampler::DefaultCampaign(), "built-in default campaign", o);
}

// The scenario config of `s`, and the name messages give its source.
std::pair<engine::Config, std::string> ReadScenario(const Source& s) {
  if (!s.path.empty()) return {engine::LoadConfig(s.path), s.path};
  if (!s.text.empty()) return {engine::ConfigFromJson(ParseText(s), s.name), s.name};
  return {engine::Config{}, "built-in default"};
}

engine::Config LoadScenario(const Source& s, const std::string& avoider, const std::string& perception) {
  auto [config, source] = ReadScenario(s);
  return runner::ResolveScenario(std::move(config), source, avoider, perception);
}

runner::CampaignOverrides Overrides(std::uint64_t encounters, std::optional<std::uint64_t> first,
                                    std::optional<std::uint64_t> seed, std::vector<std::string> avoiders,
                                    std::string perception) {
  runner::CampaignOverrides o;
  o.encounters = encounters, o.first = first, o.seed = seed, o.avoiders = std::move(avoiders),
  o.perception = std::move(perception);
  return o;
}

// Ctrl-C while C++ runs with the GIL released: Python's own handler would only set a flag that
// nothing reads until the call returns, so for the call's duration SIGINT sets the runner's stop
// flag, as the saa command's first signal does. The previous handler comes back afterwards and
// the caller raises KeyboardInterrupt. Only the main thread (Python's signal thread) installs it.
std::atomic<bool> g_stop{false};
extern "C" void OnInterrupt(int) { g_stop.store(true); }

class InterruptScope {
 public:
  InterruptScope() {
    const py::object threading = py::module_::import("threading");
    active_ = threading.attr("current_thread")().is(threading.attr("main_thread")());
    if (!active_) return;
    g_stop.store(false);
    struct sigaction sa {};
    sa.sa_handler = OnInterrupt;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &previous_);
  }
  ~InterruptScope() {
    if (active_) sigaction(SIGINT, &previous_, nullptr);
  }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
  const std::atomic<bool>* flag() const { return active_ ? &g_stop : nullptr; }
  bool interrupted() const { return active_ && g_stop.load(); }

 private:
  bool active_ = false;
  struct sigaction previous_ {};
};

// Progress from the calling thread, with the GIL taken for the Python callback. The callbacks
// hold handles, not references: the runner copies its options with the GIL released, and the
// caller's arguments outlive the call.
std::function<void(std::uint64_t, std::uint64_t)> Progress(py::handle callback) {
  if (callback.is_none()) return nullptr;
  return [callback](std::uint64_t done, std::uint64_t total) {
    py::gil_scoped_acquire gil;
    callback(done, total);
  };
}

// UTF-8 to the code points of a fixed-width NumPy string (dtype "<U{width}").
std::vector<char32_t> CodePoints(const std::string& s) {
  std::vector<char32_t> out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const int len = c < 0x80 ? 1 : c < 0xE0 ? 2 : c < 0xF0 ? 3 : 4;
    char32_t cp = len == 1 ? c : len == 2 ? (c & 0x1F) : len == 3 ? (c & 0x0F) : (c & 0x07);
    for (int k = 1; k < len && i + static_cast<std::size_t>(k) < s.size(); ++k) {
      cp = (cp << 6) | (static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]) & 0x3F);
    }
    out.push_back(cp);
    i += static_cast<std::size_t>(len);
  }
  return out;
}

py::array Strings(const std::vector<std::string>& values) {
  std::vector<std::vector<char32_t>> cps;
  std::size_t width = 1;
  for (const std::string& v : values) {
    cps.push_back(CodePoints(v));
    width = std::max(width, cps.back().size());
  }
  const py::dtype dtype("<U" + std::to_string(width));
  py::array a(dtype, std::vector<py::ssize_t>{static_cast<py::ssize_t>(values.size())});
  auto* base = static_cast<char32_t*>(a.mutable_data());
  std::fill(base, base + values.size() * width, U'\0');
  for (std::size_t i = 0; i < cps.size(); ++i) std::copy(cps[i].begin(), cps[i].end(), base + i * width);
  return a;
}

template <class T, class Get>
py::array_t<T> Column(const std::vector<runner::EncounterRecord>& records, Get get) {
  py::array_t<T> a(static_cast<py::ssize_t>(records.size()));
  T* out = a.mutable_data();
  for (std::size_t i = 0; i < records.size(); ++i) out[i] = static_cast<T>(get(records[i]));
  return a;
}

// The records as columns named as the records file names its fields, in its order.
py::list RecordColumns(const std::vector<runner::EncounterRecord>& rs, const std::vector<std::string>& avoiders) {
  using R = runner::EncounterRecord;
  py::list cols;
  const auto add = [&](const char* name, py::array a) { cols.append(py::make_tuple(name, std::move(a))); };
  const auto number = [&](const char* name, double R::*field) {
    add(name, Column<double>(rs, [field](const R& r) { return r.*field; }));
  };
  const auto integer = [&](const char* name, std::int64_t R::*field) {
    add(name, Column<std::int64_t>(rs, [field](const R& r) { return r.*field; }));
  };
  const auto flag = [&](const char* name, bool R::*field) {
    add(name, Column<bool>(rs, [field](const R& r) { return r.*field; }));
  };
  const auto text = [&](const char* name, const std::function<std::string(const R&)>& get) {
    std::vector<std::string> v;
    v.reserve(rs.size());
    for (const R& r : rs) v.push_back(get(r));
    add(name, Strings(v));
  };
  add("encounter", Column<std::uint64_t>(rs, [](const R& r) { return r.encounter; }));
  text("avoider", [&](const R& r) { return avoiders.at(static_cast<std::size_t>(r.avoider)); });
  text("outcome", [](const R& r) { return std::string(runner::ToString(r.outcome)); });
  text("reason", [](const R& r) { return r.reason; });
  flag("collision", &R::collision);
  number("min_rd_m", &R::min_rd_m);
  number("first_collision_s", &R::first_collision_s);
  number("max_speed_in_avoid_mps", &R::max_speed_in_avoid_mps);
  number("time_in_avoid_s", &R::time_in_avoid_s);
  number("time_in_coast_s", &R::time_in_coast_s);
  number("path_deviation_m", &R::path_deviation_m);
  integer("interventions", &R::interventions);
  integer("mode_changes", &R::mode_changes);
  number("first_trigger_s", &R::first_trigger_s);
  integer("solves", &R::solves);
  integer("solver_failures", &R::solver_failures);
  integer("solver_stopped", &R::solver_stopped);
  text("solver_statuses", [](const R& r) { return runner::SolverStatusesJson(r.solver_statuses).dump(); });
  number("solve_time_mean_us", &R::solve_time_mean_us);
  number("solve_time_max_us", &R::solve_time_max_us);
  number("simulated_s", &R::simulated_s);
  add("object", Column<std::int64_t>(rs, [](const R& r) { return r.object; }));
  number("object_closest_s", &R::object_closest_s);
  number("first_in_range_s", &R::first_in_range_s);
  number("first_confirmed_s", &R::first_confirmed_s);
  number("first_threat_s", &R::first_threat_s);
  number("tracked_share", &R::tracked_share);
  number("warning_time_s", &R::warning_time_s);
  text("mode_at_contact", [](const R& r) { return r.mode_at_contact; });
  for (const runner::StringField& f : runner::kCauseStrings) text(f.name, [&f](const R& r) { return r.*f.member; });
  for (const runner::DoubleField& f : runner::kCauseDoubles) number(f.name, f.member);
  for (const runner::BoolField& f : runner::kCauseBools) flag(f.name, f.member);
  return cols;
}

py::dict Campaign(const Source& src, const runner::CampaignOverrides& o, int threads, const std::string& journal, bool resume,
                  bool allow_other_build, std::uint64_t stop_after, const std::string& shard, const std::string& records,
                  const py::object& progress, const py::object& warn) {
  const sampler::CampaignConfig c = LoadCampaign(src, o);
  runner::CheckDistinctOutputs({{"records", records}, {"journal", journal}});
  reports::RunOptions options;
  options.threads = threads;
  if (!shard.empty()) options.shard = runner::ParseShard(shard);
  options.journal = journal, options.resume = resume, options.allow_other_build = allow_other_build;
  options.stop_after = stop_after, options.records = records;
  options.progress = Progress(progress);
  options.warn = [w = py::handle(warn)](const std::string& text) {
    py::gil_scoped_acquire gil;
    w(text);
  };
  std::vector<runner::EncounterRecord> kept;
  options.keep = [&kept](const runner::EncounterRecord& r) { kept.push_back(r); };
  InterruptScope interrupt;
  options.cancel = interrupt.flag();
  reports::CampaignResult r;
  {
    py::gil_scoped_release release;
    r = reports::RunCampaign(c, options);
  }
  py::dict out;
  out["report"] = reports::CampaignReportJson(c, r).dump();
  out["records"] = RecordColumns(kept, c.avoiders);
  out["interrupted"] = r.interrupted || interrupt.interrupted();
  return out;
}

py::dict Sweep(const Source& src, int threads, const std::string& journal, bool resume, bool allow_other_build,
               const std::string& shard, const py::object& progress, const py::object& warn) {
  if (src.path.empty() && src.text.empty()) throw engine::InputError("sweep: give the sweep file (a path or a dict)");
  const sampler::SweepConfig s = !src.path.empty() ? runner::LoadSweep(src.path) : runner::ResolveSweep(ParseText(src), src.name);
  reports::SweepOptions o;
  o.fly.threads = threads;
  if (!shard.empty()) o.fly.shard = runner::ParseShard(shard);
  o.fly.journal = journal, o.fly.resume = resume, o.fly.allow_other_build = allow_other_build;
  o.fly.progress = Progress(progress);
  o.fly.warn = [w = py::handle(warn)](const std::string& text) {
    py::gil_scoped_acquire gil;
    w(text);
  };
  std::vector<runner::EncounterRecord> kept;
  std::vector<std::uint64_t> point_of;
  o.keep = [&](std::size_t point, const runner::EncounterRecord& r) { kept.push_back(r), point_of.push_back(point); };
  InterruptScope interrupt;
  o.fly.cancel = interrupt.flag();
  reports::SweepResult r;
  {
    py::gil_scoped_release release;
    r = reports::RunSweep(s, o);
  }
  py::dict out;
  out["report"] = reports::SweepReportJson(s, r).dump();
  py::list columns = RecordColumns(kept, s.points.front().campaign.avoiders);
  py::array_t<std::uint64_t> points(static_cast<py::ssize_t>(point_of.size()));
  std::copy(point_of.begin(), point_of.end(), points.mutable_data());
  columns.insert(0, py::make_tuple("point", points));
  out["records"] = columns;
  out["interrupted"] = r.interrupted || interrupt.interrupted();
  return out;
}

py::dict Estimate(const Source& src, const runner::CampaignOverrides& o, const std::string& avoider, const std::string& method,
                  sampler::EstimateOptions options, int threads, const std::string& journal_path, bool resume,
                  bool allow_other_build, const py::object& progress, const py::object& warn) {
  reports::CheckEstimateOptions(avoider, options);
  options.method = sampler::EstimateMethodFromName(method);
  runner::CampaignOverrides one = o;
  one.avoiders = {avoider};
  const sampler::CampaignConfig c = LoadCampaign(src, one);
  options.seed = c.seed;  // one seed: the model's noise and the estimator's draws
  const auto warn_cb = [w = py::handle(warn)](const std::string& text) {
    py::gil_scoped_acquire gil;
    w(text);
  };
  const std::unique_ptr<runner::EstimateJournal> journal =
      journal_path.empty() ? nullptr
                           : reports::OpenEstimateJournal(journal_path, c, avoider, options, resume, allow_other_build, warn_cb);
  if (!progress.is_none()) {
    options.progress = [p = py::handle(progress)](const std::string& line) {
      py::gil_scoped_acquire gil;
      p(line);
    };
  }
  reports::EstimateRunOptions run;
  run.threads = threads;
  run.journal = journal.get();
  InterruptScope interrupt;
  run.cancel = interrupt.flag();
  reports::EncounterEstimate r;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    try {
      r = reports::EstimateCollisionRate(c, avoider, options, run);
    } catch (const reports::EstimateInterrupted&) {
      interrupted = true;
    }
  }
  py::dict out;
  out["interrupted"] = interrupted;
  if (!interrupted) out["report"] = reports::EstimateReportJson(c, avoider, options, r).dump();
  return out;
}

// `names`: the avoider, or differential's two split at the comma (by the Python layer).
std::string Falsify(const Source& src, const runner::CampaignOverrides& o, const std::string& avoider,
                    const std::string& differential, const std::vector<std::string>& names, const std::string& method,
                    sampler::FalsifyOptions options, int threads) {
  reports::FalsifySearch search;
  search.differential = !differential.empty();
  search.avoiders = names;
  search.options = options;
  reports::CheckFalsifySearch(search, avoider, differential);
  search.options.method = sampler::FalsifyMethodFromName(method);
  runner::CampaignOverrides with = o;
  with.avoiders = names;
  const sampler::CampaignConfig c = LoadCampaign(src, with);
  search.options.seed = c.seed;
  search.threads = threads;
  reports::EncounterFalsification r;
  {
    py::gil_scoped_release release;
    r = reports::FalsifyEncounters(c, search);
  }
  return reports::FalsifyReportJson(c, search, r).dump();
}

py::dict Replay(const Source& src, const std::string& avoider, const std::string& perception) {
  const engine::Config config = LoadScenario(src, avoider, perception);
  reports::TraceRecorder trace(config);
  engine::RunMetrics m;
  {
    py::gil_scoped_release release;
    m = reports::RunReplay(config, &trace);
  }
  py::dict out;
  out["summary"] = reports::ReplaySummaryJson(config, m).dump();
  out["text"] = reports::ReplaySummaryText(config, m);
  py::list columns;
  for (const reports::TraceColumn& col : trace.columns()) {
    static constexpr const char* kKinds[] = {"number", "optional", "integer", "flag", "mode", "zone"};
    columns.append(py::make_tuple(col.name, kKinds[static_cast<int>(col.kind)]));
  }
  out["trace_columns"] = columns;
  py::array_t<double> values({static_cast<py::ssize_t>(trace.rows()), static_cast<py::ssize_t>(trace.columns().size())});
  std::copy(trace.values().begin(), trace.values().end(), values.mutable_data());
  out["trace_values"] = values;
  return out;
}

std::string Sample(const Source& src, const runner::CampaignOverrides& o, std::uint64_t k) {
  return reports::SampledEncounterJson(LoadCampaign(src, o), k).dump();
}

// The contract check, as `saa check-avoider NAME --json` reports it, with each counterexample
// itself where the command writes it to a file. `other_process` (when not None) feeds lists of
// calls to a fresh process and returns its outputs (saa/_feed.py).
std::string CheckAvoider(const std::string& name, const Source& src, std::uint64_t seed, int cases, int shrink_budget,
                         const py::object& other_process) {
  const auto [read, source] = ReadScenario(src);
  const engine::Config config = reports::CheckAvoiderConfig(read, source, name);
  avoiders::CheckOptions options;
  options.seed = seed, options.cases = cases, options.shrink_budget = shrink_budget;
  if (!other_process.is_none()) {
    options.other_process = [feed = py::handle(other_process)](const json& lists) {
      py::gil_scoped_acquire gil;
      return json::parse(py::str(feed(lists.dump())).cast<std::string>());
    };
  }
  avoiders::Conformance c;
  {
    py::gil_scoped_release release;
    c = avoiders::CheckAvoider(name, config, options);
  }
  return reports::CheckAvoiderJson(c, cases).dump();
}

// Python exceptions for the engine's errors: ConfigError carries the file, the JSON pointer
// and the rule apart (None when the error is not at one key).
PyObject* g_input_error = nullptr;
PyObject* g_config_error = nullptr;
PyObject* g_output_error = nullptr;

void Raise(PyObject* type, const char* what, const engine::ConfigError* e) {
  py::object exc = py::reinterpret_borrow<py::object>(type)(what);
  const auto field = [](const std::string& s) { return s.empty() ? py::object(py::none()) : py::object(py::str(s)); };
  exc.attr("file") = e ? field(e->file) : py::none();
  exc.attr("pointer") = e ? field(e->pointer) : py::none();
  exc.attr("rule") = e ? field(e->rule) : py::none();
  PyErr_SetObject(type, exc.ptr());
}

}  // namespace
}  // namespace saa::python

PYBIND11_MODULE(_saa, m) {
  namespace py = pybind11;
  using namespace saa::python;
  using saa::python::Source;
  m.doc() = "The C++ side of the saa package: use `import saa`.";
  g_input_error = PyErr_NewException("saa.InputError", PyExc_ValueError, nullptr);
  g_config_error = PyErr_NewException("saa.ConfigError", g_input_error, nullptr);
  g_output_error = PyErr_NewException("saa.OutputError", PyExc_OSError, nullptr);
  m.attr("InputError") = py::handle(g_input_error);
  m.attr("ConfigError") = py::handle(g_config_error);
  m.attr("OutputError") = py::handle(g_output_error);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const saa::engine::ConfigError& e) {
      Raise(g_config_error, e.what(), &e);
    } catch (const saa::engine::InputError& e) {
      Raise(g_input_error, e.what(), nullptr);
    } catch (const saa::runner::OutputError& e) {
      PyErr_SetString(g_output_error, e.what());
    }
  });

  py::class_<Source>(m, "Source")
      .def(py::init([](std::string path, std::string text, std::string name) {
             return Source{std::move(path), std::move(text), std::move(name)};
           }),
           py::arg("path"), py::arg("text"), py::arg("name"));
  py::class_<saa::runner::CampaignOverrides>(m, "Overrides")
      .def(py::init(&Overrides), py::arg("encounters"), py::arg("first"), py::arg("seed"), py::arg("avoiders"),
           py::arg("perception"));
  py::class_<saa::sampler::EstimateOptions>(m, "EstimateOptions")
      .def(py::init<>())
      .def_readwrite("relative_error", &saa::sampler::EstimateOptions::relative_error)
      .def_readwrite("max_runs", &saa::sampler::EstimateOptions::max_runs)
      .def_readwrite("keep_worst", &saa::sampler::EstimateOptions::keep_worst)
      .def_readwrite("ce_samples", &saa::sampler::EstimateOptions::ce_samples)
      .def_readwrite("ams_particles", &saa::sampler::EstimateOptions::ams_particles)
      .def_readwrite("ams_kill", &saa::sampler::EstimateOptions::ams_kill)
      .def_readwrite("ams_moves", &saa::sampler::EstimateOptions::ams_moves)
      .def_readwrite("mixture_samples", &saa::sampler::EstimateOptions::mixture_samples)
      .def_readwrite("mixture_defensive", &saa::sampler::EstimateOptions::mixture_defensive)
      .def_readwrite("mixture_min_elites", &saa::sampler::EstimateOptions::mixture_min_elites)
      .def_readwrite("mixture_max_components", &saa::sampler::EstimateOptions::mixture_max_components);
  py::class_<saa::sampler::FalsifyOptions>(m, "FalsifyOptions")
      .def(py::init<>())
      .def_readwrite("budget", &saa::sampler::FalsifyOptions::budget)
      .def_readwrite("starts", &saa::sampler::FalsifyOptions::starts)
      .def_readwrite("keep", &saa::sampler::FalsifyOptions::keep)
      .def_readwrite("min_log_density", &saa::sampler::FalsifyOptions::min_log_density)
      .def_readwrite("density_penalty", &saa::sampler::FalsifyOptions::density_penalty);
  BindAvoiderInput(m);

  m.def("load_campaign", [](const Source& s, const saa::runner::CampaignOverrides& o) {
    return saa::sampler::CampaignToJson(LoadCampaign(s, o)).dump();
  });
  m.def("load_scenario", [](const Source& s, const std::string& avoider, const std::string& perception) {
    return saa::engine::ConfigToJson(LoadScenario(s, avoider, perception)).dump();
  });
  m.def("sample", &Sample);
  m.def("replay", &Replay);
  m.def("campaign", &Campaign);
  m.def("sweep", &Sweep);
  m.def("estimate", &Estimate);
  m.def("falsify", &Falsify);
  m.def("check_avoider", &CheckAvoider);
  m.def("outputs_of", [](const std::string& name, const std::string& lists) {
    return saa::avoiders::OutputsOf(name, saa::engine::Config{}, nlohmann::json::parse(lists)).dump();
  });
  m.def("register_avoider", &RegisterPythonAvoider);
  m.def("avoiders", &saa::avoiders::AvoiderNames);
  m.def("load_plugin", [](const std::string& path) {
    const saa::avoiders::PluginInfo info = saa::avoiders::LoadPlugin(path);
    return info.avoiders;
  });
  m.def("plugin_paths", [] {
    std::vector<std::string> paths;
    for (const saa::avoiders::PluginInfo& p : saa::avoiders::LoadedPlugins()) paths.push_back(p.path);
    return paths;
  });
  m.def("version", &saa::runner::ToolVersion);
  m.def("max_threads", [] { return omp_get_max_threads(); });
  m.def("mode_names", [] {
    std::vector<std::string> names;
    for (auto mode : {saa::engine::Mode::kPilot, saa::engine::Mode::kAvoid, saa::engine::Mode::kCoast}) {
      names.emplace_back(saa::engine::ToString(mode));
    }
    return names;
  });
  m.def("zone_names", [] {
    std::vector<std::string> names;
    for (int z = 0; z <= static_cast<int>(saa::engine::Zone::kOutside); ++z) {
      names.emplace_back(saa::engine::ToString(static_cast<saa::engine::Zone>(z)));
    }
    return names;
  });
}
