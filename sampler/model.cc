#include "sampler/model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <boost/math/distributions/normal.hpp>

#include "engine/config.h"
#include "engine/settings.h"
#include "engine/json_input.h"

namespace saa::sampler {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
const boost::math::normal kStandard;

// The truncated distribution's location and scale in the space it is normal in.
struct NormalSpace {
  double mean, sd, lo, hi;  // lo, hi: the support mapped to that space
};
NormalSpace Space(const Dist& d) {
  if (d.kind == Dist::Kind::kLognormal) {
    return {std::log(d.a), d.b, d.lo > 0.0 ? std::log(d.lo) : -kInf, std::log(d.hi)};
  }
  return {d.a, d.b, d.lo, d.hi};
}
}  // namespace

double NormalCdf(double z) {
  if (z == -kInf) return 0.0;
  if (z == kInf) return 1.0;
  return boost::math::cdf(kStandard, z);
}

double NormalQuantile(double u) {
  if (u <= 0.0) return -kInf;
  if (u >= 1.0) return kInf;
  return boost::math::quantile(kStandard, u);
}

double Dist::Quantile(double u) const {
  if (kind == Kind::kUniform || fixed()) return lo + (hi - lo) * u;
  const NormalSpace s = Space(*this);
  const double a0 = NormalCdf((s.lo - s.mean) / s.sd), a1 = NormalCdf((s.hi - s.mean) / s.sd);
  double y = s.mean + s.sd * NormalQuantile(a0 + u * (a1 - a0));
  y = std::clamp(y, s.lo, s.hi);
  const double x = kind == Kind::kLognormal ? std::exp(y) : y;
  return std::clamp(x, lo, hi);
}

double Dist::Cdf(double x) const {
  if (x < lo) return 0.0;
  if (x >= hi) return 1.0;
  if (kind == Kind::kUniform) return (x - lo) / (hi - lo);
  const NormalSpace s = Space(*this);
  const double y = kind == Kind::kLognormal ? std::log(x) : x;
  const double a0 = NormalCdf((s.lo - s.mean) / s.sd), a1 = NormalCdf((s.hi - s.mean) / s.sd);
  return (NormalCdf((y - s.mean) / s.sd) - a0) / (a1 - a0);
}

double Dist::LogPdf(double x) const {
  if (!(x >= lo && x <= hi)) return -kInf;
  if (fixed()) return 0.0;
  if (kind == Kind::kUniform) return -std::log(hi - lo);
  const NormalSpace s = Space(*this);
  const double y = kind == Kind::kLognormal ? std::log(x) : x;
  const double mass = NormalCdf((s.hi - s.mean) / s.sd) - NormalCdf((s.lo - s.mean) / s.sd);
  const double t = (y - s.mean) / s.sd;
  double lp = -0.5 * t * t - std::log(s.sd) - 0.5 * std::log(2.0 * std::numbers::pi) - std::log(mass);
  if (kind == Kind::kLognormal) lp -= y;  // the Jacobian of y = log x
  return lp;
}

int Layout::Index(const std::string& name) const {
  for (std::size_t i = 0; i < components.size(); ++i) {
    if (components[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

nlohmann::ordered_json ParametersToJson(const Layout& layout, const ParameterVector& x) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < layout.components.size(); ++i) {
    const Component& c = layout.components[i];
    if (c.type == Component::Type::kDiscrete) {
      j[c.name] = nlohmann::ordered_json::parse(c.labels.at(static_cast<std::size_t>(x.values[i])).dump());
    } else {
      j[c.name] = x.values[i];
    }
  }
  return j;
}

std::vector<double> ParametersFromJson(const Layout& layout, const nlohmann::json& j, const std::string& file,
                                       const std::string& pointer) {
  using engine::settings::FailAt;
  if (!j.is_object()) FailAt(file, pointer, j, "must be an object {component: value} (saa sample prints one)");
  std::vector<double> values(layout.components.size(), 0.0);
  for (const auto& [key, value] : j.items()) {
    if (layout.Index(key) < 0) {
      std::string nearest;
      std::size_t best = 4;  // suggest only a near miss
      for (const Component& c : layout.components) {
        if (const std::size_t d = engine::EditDistance(key, c.name); d < best) best = d, nearest = c.name;
      }
      FailAt(file, engine::AppendPointerToken(pointer, key), value,
             "is not a component of this encounter model" + (nearest.empty() ? "" : "; did you mean \"" + nearest + "\"?"));
    }
  }
  for (std::size_t i = 0; i < layout.components.size(); ++i) {
    const Component& c = layout.components[i];
    const std::string at = engine::AppendPointerToken(pointer, c.name);
    const auto it = j.find(c.name);
    if (it == j.end()) FailAt(file, at, nlohmann::json(nullptr), "is missing: x must give every component of the model");
    if (c.type == Component::Type::kDiscrete) {
      const auto label = std::find(c.labels.begin(), c.labels.end(), *it);
      if (label == c.labels.end()) {
        std::string valid;
        for (const nlohmann::json& l : c.labels) valid += (valid.empty() ? "" : ", ") + l.dump();
        FailAt(file, at, *it, "must be one of " + valid);
      }
      values[i] = static_cast<double>(label - c.labels.begin());
    } else {
      if (!it->is_number()) FailAt(file, at, *it, "must be a number");
      values[i] = it->get<double>();
    }
  }
  return values;
}

}  // namespace saa::sampler
