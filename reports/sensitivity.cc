#include "reports/sensitivity.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "runner/record.h"

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::NumberOrNull;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

void Moments::Add(double value, double w) {
  ++runs;
  weight.Add(w), z.Add(w * value), z2.Add(w * value * value);
}

void Moments::Merge(const Moments& o) {
  runs += o.runs;
  weight.Add(o.weight), z.Add(o.z), z2.Add(o.z2);
}

double Moments::Mean() const {
  const double w = weight.Value();
  return w > 0.0 ? z.Value() / w : kNaN;
}

double Moments::Sd() const {
  const double w = weight.Value(), mean = Mean();
  if (!(w > 0.0) || runs < 2) return kNaN;
  return std::sqrt(std::max(0.0, z2.Value() / w - mean * mean));
}

void ComponentSensitivity::Merge(const ComponentSensitivity& o) {
  all.Merge(o.all), failed.Merge(o.failed);
  const auto grow = [](auto& v, std::size_t n) {
    if (v.size() < n) v.resize(n);
  };
  grow(runs_in, o.runs_in.size()), grow(failed_in, o.failed_in.size());
  grow(weight_in, o.weight_in.size()), grow(failed_weight_in, o.failed_weight_in.size());
  for (std::size_t i = 0; i < o.runs_in.size(); ++i) runs_in[i] += o.runs_in[i];
  for (std::size_t i = 0; i < o.failed_in.size(); ++i) failed_in[i] += o.failed_in[i];
  for (std::size_t i = 0; i < o.weight_in.size(); ++i) weight_in[i].Add(o.weight_in[i]);
  for (std::size_t i = 0; i < o.failed_weight_in.size(); ++i) failed_weight_in[i].Add(o.failed_weight_in[i]);
}

double ComponentSensitivity::Distance() const {
  if (failed.runs < kMinFailingRuns) return kNaN;
  if (discrete) {
    double all_total = 0.0, failed_total = 0.0;
    for (const ExactSum& w : weight_in) all_total += w.Value();
    for (const ExactSum& w : failed_weight_in) failed_total += w.Value();
    if (!(all_total > 0.0) || !(failed_total > 0.0)) return kNaN;
    // KL(failures' category shares ‖ every run's): a category with failures has runs.
    double kl = 0.0;
    for (std::size_t i = 0; i < weight_in.size() && i < failed_weight_in.size(); ++i) {
      const double f = failed_weight_in[i].Value() / failed_total, a = weight_in[i].Value() / all_total;
      if (f > 0.0) kl += f * std::log(f / a);
    }
    return std::max(0.0, kl);
  }
  const double sa = all.Sd(), sf = failed.Sd(), shift = failed.Mean() - all.Mean();
  if (!(sa > 0.0)) return kNaN;
  if (!(sf > 0.0)) return std::numeric_limits<double>::infinity();  // every failure at one value
  // KL(N(μf, σf²) ‖ N(μa, σa²)).
  return std::log(sa / sf) + (sf * sf + shift * shift) / (2.0 * sa * sa) - 0.5;
}

void SensitivityAggregate::Add(const sampler::Layout& layout, const sampler::ParameterVector& x, bool counted, double weight) {
  for (std::size_t i = 0; i < layout.components.size(); ++i) {
    if (i >= x.active.size() || !x.active[i]) continue;
    const sampler::Component& c = layout.components[i];
    ComponentSensitivity& s = components[c.name];
    if (c.type == sampler::Component::Type::kDiscrete) {
      s.discrete = true;
      const auto category = static_cast<std::size_t>(x.values[i]);
      const std::size_t n = std::max(c.prior.size(), category + 1);
      if (s.runs_in.size() < n) s.runs_in.resize(n), s.failed_in.resize(n), s.weight_in.resize(n), s.failed_weight_in.resize(n);
      ++s.runs_in[category], s.weight_in[category].Add(weight);
      ++s.all.runs;
      if (counted) ++s.failed_in[category], s.failed_weight_in[category].Add(weight), ++s.failed.runs;
      continue;
    }
    const double z = i < x.z.size() ? x.z[i] : kNaN;
    if (!std::isfinite(z)) continue;  // a fixed value: nothing to rank
    s.all.Add(z, weight);
    if (counted) s.failed.Add(z, weight);
  }
}

void SensitivityAggregate::Merge(const SensitivityAggregate& o) {
  for (const auto& [name, c] : o.components) {
    ComponentSensitivity& mine = components[name];
    mine.discrete = c.discrete;
    mine.Merge(c);
  }
}

json SensitivityJson(const SensitivityAggregate& s, std::size_t top) {
  std::vector<std::pair<double, std::string>> order;
  for (const auto& [name, c] : s.components) {
    const double d = c.Distance();
    if (!std::isnan(d)) order.emplace_back(d, name);
  }
  std::sort(order.begin(), order.end(),
            [](const auto& a, const auto& b) { return a.first > b.first || (a.first == b.first && a.second < b.second); });
  json ranking = json::array();
  for (std::size_t i = 0; i < order.size() && i < top; ++i) {
    const ComponentSensitivity& c = s.components.at(order[i].second);
    json entry = {{"component", order[i].second},
                  {"kind", c.discrete ? "discrete" : "continuous"},
                  {"runs", c.all.runs},
                  {"collisions", c.failed.runs},
                  {"distance", NumberOrNull(order[i].first)}};
    if (c.discrete) {
      double all_total = 0.0, failed_total = 0.0;
      for (const ExactSum& w : c.weight_in) all_total += w.Value();
      for (const ExactSum& w : c.failed_weight_in) failed_total += w.Value();
      json shares = json::object();
      for (std::size_t k = 0; k < c.weight_in.size(); ++k) {
        shares[std::to_string(k)] = {{"all", c.weight_in[k].Value() / all_total},
                                     {"collisions", c.failed_weight_in[k].Value() / failed_total}};
      }
      entry["shares"] = shares;
    } else {
      entry["shift"] = NumberOrNull(c.failed.Mean() - c.all.Mean());
      entry["sd_ratio"] = NumberOrNull(c.failed.Sd() / c.all.Sd());
    }
    ranking.push_back(entry);
  }
  json sums = json::object();
  for (const auto& [name, c] : s.components) {
    if (c.discrete) {
      sums[name] = {{"runs_in", c.runs_in}, {"failed_in", c.failed_in}};
    } else {
      const auto moments = [](const Moments& m) {
        return json{{"runs", m.runs}, {"z", m.z.Canonical()}, {"z2", m.z2.Canonical()}};
      };
      sums[name] = {{"all", moments(c.all)}, {"failed", moments(c.failed)}};
    }
  }
  return {{"ranking", ranking}, {"sums", sums}};
}

SensitivityAggregate SensitivityFromJson(const nlohmann::json& j, const std::string& at) {
  const auto fail = [&](const std::string& where, const std::string& why) { return std::runtime_error(at + where + ": " + why); };
  if (!j.is_object() || !j.contains("sums") || !j["sums"].is_object()) {
    throw fail("/sums", "missing (a report of saa before 0.4.0, without the sensitivity ranking?)");
  }
  const auto counts = [&](const nlohmann::json& v, const std::string& where) {
    if (!v.is_array()) throw fail(where, "must be an array of counts");
    std::vector<std::uint64_t> out;
    for (const nlohmann::json& n : v) {
      if (!n.is_number_unsigned()) throw fail(where, "must be an array of counts");
      out.push_back(n.get<std::uint64_t>());
    }
    return out;
  };
  const auto terms = [&](const nlohmann::json& v, const std::string& where) {
    if (!v.is_array()) throw fail(where, "must be an array of numbers");
    std::vector<double> out;
    for (const nlohmann::json& t : v) {
      if (!t.is_number() || !std::isfinite(t.get<double>())) throw fail(where, "must be an array of numbers");
      out.push_back(t.get<double>());
    }
    return ExactSum::FromTerms(out);
  };
  SensitivityAggregate s;
  for (const auto& [name, c] : j["sums"].items()) {
    const std::string where = "/sums/" + name;
    ComponentSensitivity cs;
    if (c.contains("runs_in")) {
      cs.discrete = true;
      cs.runs_in = counts(c["runs_in"], where + "/runs_in");
      cs.failed_in = counts(c.value("failed_in", nlohmann::json()), where + "/failed_in");
      if (cs.failed_in.size() != cs.runs_in.size()) throw fail(where, "runs_in and failed_in must have one count per category");
      for (std::size_t k = 0; k < cs.runs_in.size(); ++k) {
        if (cs.failed_in[k] > cs.runs_in[k]) throw fail(where, "holds more failing runs than runs in a category");
        cs.all.runs += cs.runs_in[k], cs.failed.runs += cs.failed_in[k];
        cs.weight_in.push_back(ExactSum::FromTerms({static_cast<double>(cs.runs_in[k])}));
        cs.failed_weight_in.push_back(ExactSum::FromTerms({static_cast<double>(cs.failed_in[k])}));
      }
    } else {
      for (const auto& [key, m] : {std::pair{"all", &cs.all}, std::pair{"failed", &cs.failed}}) {
        const std::string w = where + "/" + key;
        if (!c.contains(key) || !c[key].is_object() || !c[key].contains("runs") || !c[key]["runs"].is_number_unsigned()) {
          throw fail(w, "must hold runs, z and z2");
        }
        m->runs = c[key]["runs"].get<std::uint64_t>();
        m->weight = ExactSum::FromTerms({static_cast<double>(m->runs)});  // a campaign's: every weight 1
        m->z = terms(c[key].value("z", nlohmann::json()), w + "/z");
        m->z2 = terms(c[key].value("z2", nlohmann::json()), w + "/z2");
      }
      if (cs.failed.runs > cs.all.runs) throw fail(where, "holds more failing runs than runs");
    }
    s.components[name] = std::move(cs);
  }
  return s;
}

}  // namespace saa::reports
