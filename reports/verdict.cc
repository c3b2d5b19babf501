#include "reports/verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "engine/config.h"
#include "reports/campaign.h"
#include "reports/statistics.h"
#include "reports/text.h"
#include "runner/campaign.h"
#include "runner/versions.h"

namespace saa::reports {
namespace {

// How many of `a` are not in `b` (both as sets of encounter indices).
std::uint64_t OnlyIn(std::vector<std::uint64_t> a, std::vector<std::uint64_t> b) {
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  std::vector<std::uint64_t> only;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(only));
  return only.size();
}

}  // namespace

Verdict GateCampaign(const CampaignReport& report, const std::string& avoider, double max_rate, double confidence) {
  const AvoiderCounts& a = report.Avoider(avoider);
  const double upper = ClopperPearsonUpper(a.counted(), a.runs, confidence);
  Verdict v;
  v.pass = upper <= max_rate;
  const std::string failed =
      a.failed ? Format(" (and %llu diverged or failed run(s), counted as collisions)", static_cast<unsigned long long>(a.failed))
               : "";
  v.line = Format("gate %s: %s: %llu collision(s)%s in %llu runs, one-sided %.0f%% upper bound %.5f %s %.5f",
                  v.pass ? "PASS" : "FAIL", avoider.c_str(), static_cast<unsigned long long>(a.collisions), failed.c_str(),
                  static_cast<unsigned long long>(a.runs), 100 * confidence, upper, v.pass ? "<=" : ">", max_rate);
  return v;
}

Verdict GateEstimate(const EstimateReport& report, const std::string& avoider, double max_rate, double confidence,
                     bool accept_unreliable) {
  if (confidence != 0.95) throw engine::InputError("--confidence: an estimate report carries its 95 % bound only");
  if (report.avoider != avoider) {
    throw engine::InputError(report.source + ": an estimate for \"" + report.avoider + "\", not \"" + avoider + "\"");
  }
  const double upper = report.upper95;
  const bool bounded = upper <= max_rate && report.p.has_value();
  Verdict v;
  v.pass = bounded && (report.reliable || accept_unreliable);
  std::string trust;
  if (!report.reliable) {
    const std::string more = report.warnings.size() > 1 ? Format(" (and %zu more)", report.warnings.size() - 1) : "";
    trust = (accept_unreliable ? "; passed although the estimate warns (--accept-unreliable): "
                               : "; the estimate is unreliable, so the gate fails (--accept-unreliable passes it): ") +
            (report.warnings.empty() ? std::string("reliable: false") : report.warnings.front()) + more;
  }
  v.line = Format("gate %s: %s: p = %.4g by %s in %llu runs, one-sided 95%% upper bound %.5g %s %.5g", v.pass ? "PASS" : "FAIL",
                  avoider.c_str(), report.p.value_or(NAN), std::string(sampler::ToString(report.method)).c_str(),
                  static_cast<unsigned long long>(report.runs), upper, upper <= max_rate ? "<=" : ">", max_rate) +
           trust;
  return v;
}

Verdict Gate(const AnyReport& report, const std::string& avoider, double max_rate, double confidence, bool accept_unreliable) {
  if (const auto* estimate = std::get_if<EstimateReport>(&report))
    return GateEstimate(*estimate, avoider, max_rate, confidence, accept_unreliable);
  if (accept_unreliable) throw engine::InputError("--accept-unreliable: only an estimate report can be unreliable");
  return GateCampaign(std::get<CampaignReport>(report), avoider, max_rate, confidence);
}

Comparison CompareCollisions(const CampaignReport& base, const AvoiderCounts& a0, const CampaignReport& fresh,
                             const AvoiderCounts& a1) {
  Comparison c;
  // Paired: the same encounters (two shards of one campaign hold as many encounters, not the same).
  c.paired = base.campaign_hash == fresh.campaign_hash && base.seed == fresh.seed &&
             base.first_encounter == fresh.first_encounter && base.encounters == fresh.encounters &&
             base.covered == fresh.covered;
  if (c.paired) {
    c.only_base = OnlyIn(a0.CountedEncounters(), a1.CountedEncounters());
    c.only_new = OnlyIn(a1.CountedEncounters(), a0.CountedEncounters());
    c.p_worse = McNemarOneSidedP(c.only_base, c.only_new);
    c.p_better = McNemarOneSidedP(c.only_new, c.only_base);
    c.how = "paired, exact McNemar: " + std::to_string(c.only_base) + " encounter(s) collide only in BASE, " +
            std::to_string(c.only_new) + " only in NEW";
  } else {
    c.p_worse = TwoProportionOneSidedP(a0.counted(), a0.runs, a1.counted(), a1.runs);
    c.p_better = TwoProportionOneSidedP(a1.counted(), a1.runs, a0.counted(), a0.runs);
    c.how = "unpaired, two-proportion z-test: " + std::to_string(a0.counted()) + "/" + std::to_string(a0.runs) + " vs " +
            std::to_string(a1.counted()) + "/" + std::to_string(a1.runs);
  }
  return c;
}

Verdict Compare(const CampaignReport& base, const CampaignReport& fresh, const std::string& avoider, std::string base_avoider,
                double alpha, bool require_better) {
  if (base_avoider.empty()) base_avoider = avoider;
  const Comparison c = CompareCollisions(base, base.Avoider(base_avoider), fresh, fresh.Avoider(avoider));
  const bool worse = c.p_worse < alpha, better = c.p_better < alpha;
  Verdict v;
  v.pass = !(worse || (require_better && !better));
  v.line = Format("compare %s: %s (BASE %s) vs %s (NEW %s); %s; p(NEW worse) = %.4g, p(NEW better) = %.4g, alpha %.3g",
                  v.pass ? "PASS" : "FAIL", base_avoider.c_str(), base.source.c_str(), avoider.c_str(), fresh.source.c_str(),
                  c.how.c_str(), c.p_worse, c.p_better, alpha);
  const auto entry = [](const CampaignReport& r, const std::string& name) {
    const nlohmann::json& avoiders = r.document.at("avoiders");
    return avoiders.contains(name) ? avoiders.at(name) : nlohmann::json::object();
  };
  v.details = CauseTable({{"BASE " + base_avoider, entry(base, base_avoider)}, {"NEW " + avoider, entry(fresh, avoider)}});
  return v;
}

engine::Config CheckAvoiderConfig(const engine::Config& config, const std::string& source, const std::string& name) {
  if (!avoiders::FindAvoider(name)) {
    throw engine::ConfigError("check-avoider " + name + ": unknown avoider; registered: " + runner::AvoiderNamesText() +
                              " (load a plugin's with --plugin LIB.so)");
  }
  engine::Config named = config;  // its section checked before any work, errors naming the file
  named.avoider.name = name;
  avoiders::ValidateAvoiderConfig(named, source);
  return config;
}

nlohmann::ordered_json CheckAvoiderJson(const avoiders::Conformance& c, int cases) {
  nlohmann::ordered_json properties = nlohmann::ordered_json::array();
  for (const avoiders::PropertyVerdict& p : c.properties) {
    properties.push_back({{"property", p.property},
                          {"claim", p.claim},
                          {"pass", p.pass},
                          {"detail", p.detail},
                          {"cases", p.cases},
                          {"sequences", p.sequences},
                          {"counterexample", p.counterexample},
                          {"reproduce", nullptr}});
  }
  return {{"schema", "saa.check_avoider"},
          {"version", 2},
          {"tool_version", runner::ToolVersion()},
          {"avoider", c.avoider},
          {"seed", c.seed},
          {"cases", cases},
          {"passed", c.passed()},
          {"properties", properties},
          {"plugins", runner::PluginsJson({c.avoider})}};
}

}  // namespace saa::reports
