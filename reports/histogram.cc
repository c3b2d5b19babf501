#include "reports/histogram.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace saa::reports {

using json = nlohmann::ordered_json;

void Histogram::Add(double x, double weight) {
  if (std::isnan(x)) return;
  if (weight != 1.0 && !weighted) {
    weighted = true;  // the mass so far is the count so far
    mass.assign(counts.begin(), counts.end());
    underflow_mass = static_cast<double>(underflow), overflow_mass = static_cast<double>(overflow);
  }
  if (log10) x = x > 0.0 ? std::log10(x) : -std::numeric_limits<double>::infinity();
  const double pos = (x - lo) / width;
  if (pos < 0.0) {
    ++underflow;
    if (weighted) underflow_mass += weight;
  } else if (pos >= static_cast<double>(counts.size())) {
    ++overflow;
    if (weighted) overflow_mass += weight;
  } else {
    ++counts[static_cast<std::size_t>(pos)];
    if (weighted) mass[static_cast<std::size_t>(pos)] += weight;
  }
}

std::int64_t Histogram::total() const {
  std::int64_t n = underflow + overflow;
  for (std::int64_t c : counts) n += c;
  return n;
}

double Histogram::total_mass() const {
  if (!weighted) return static_cast<double>(total());
  double m = underflow_mass + overflow_mass;
  for (double v : mass) m += v;
  return m;
}

double Histogram::Quantile(double q, double normaliser) const {
  const double n = normaliser > 0.0 ? normaliser : total_mass();
  if (!(n > 0.0) || total() == 0) return std::numeric_limits<double>::quiet_NaN();
  const double target = q * n;
  double seen = weighted ? underflow_mass : static_cast<double>(underflow);
  const auto unlog = [&](double v) { return log10 ? std::pow(10.0, v) : v; };
  if (target <= seen) return unlog(lo);
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double c = weighted ? mass[i] : static_cast<double>(counts[i]);
    if (c > 0 && seen + c >= target) return unlog(lo + width * (static_cast<double>(i) + (target - seen) / c));
    seen += c;
  }
  if (normaliser > 0.0 && seen + (weighted ? overflow_mass : static_cast<double>(overflow)) < target) {
    return std::numeric_limits<double>::quiet_NaN();  // the weights never reach q of the normaliser
  }
  return unlog(lo + width * static_cast<double>(counts.size()));
}

json Histogram::ToJson() const {
  json j = {{"lo", lo}, {"width", width}, {"log10", log10}, {"counts", counts}, {"underflow", underflow}, {"overflow", overflow}};
  if (weighted) j["mass"] = mass, j["underflow_mass"] = underflow_mass, j["overflow_mass"] = overflow_mass;
  return j;
}

void Histogram::Merge(const Histogram& o) {
  if (o.lo != lo || o.width != width || o.log10 != log10 || o.counts.size() != counts.size()) {
    throw std::invalid_argument("histograms with different bins do not merge");
  }
  if (o.weighted && !weighted) {
    weighted = true;
    mass.assign(counts.begin(), counts.end());
    underflow_mass = static_cast<double>(underflow), overflow_mass = static_cast<double>(overflow);
  }
  for (std::size_t i = 0; i < counts.size(); ++i) {
    counts[i] += o.counts[i];
    if (weighted) mass[i] += o.weighted ? o.mass[i] : static_cast<double>(o.counts[i]);
  }
  underflow += o.underflow, overflow += o.overflow;
  if (weighted) {
    underflow_mass += o.weighted ? o.underflow_mass : static_cast<double>(o.underflow);
    overflow_mass += o.weighted ? o.overflow_mass : static_cast<double>(o.overflow);
  }
}

Histogram Histogram::FromJson(const nlohmann::json& j, const Histogram& like) {
  if (!j.is_object()) throw std::runtime_error("must be a histogram object");
  if (j.contains("mass")) throw std::runtime_error("a weighted histogram does not merge");
  const auto number = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number()) throw std::runtime_error(std::string("/") + key + ": must be a number");
    return j[key].get<double>();
  };
  const auto count = [&](const nlohmann::json& v, const std::string& at) {
    if (!v.is_number_unsigned() ||
        v.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      throw std::runtime_error(at + ": must be a count");
    }
    return v.get<std::int64_t>();
  };
  if (number("lo") != like.lo || number("width") != like.width || !j.contains("log10") || j["log10"] != like.log10 ||
      !j.contains("counts") || !j["counts"].is_array() || j["counts"].size() != like.counts.size()) {
    throw std::runtime_error("has other bins than this saa's (" + std::to_string(like.counts.size()) + " from " +
                             std::to_string(like.lo) + " by " + std::to_string(like.width) + ")");
  }
  Histogram h = like;
  for (std::size_t i = 0; i < h.counts.size(); ++i) h.counts[i] = count(j["counts"][i], "/counts/" + std::to_string(i));
  h.underflow = count(j.value("underflow", nlohmann::json()), "/underflow");
  h.overflow = count(j.value("overflow", nlohmann::json()), "/overflow");
  return h;
}

}  // namespace saa::reports
