// The commands CI gates on: saa gate and saa compare.

#include "cli/cli.h"
#include "reports/verdict.h"

namespace saa::cli {
namespace {

int Print(const reports::Verdict& v) {
  Out(v.line + "\n" + v.details);
  return v.pass ? 0 : kExitVerdict;
}

}  // namespace

Command AddGate(CLI::App& app) {
  struct Args {
    std::string path, avoider;
    double max_rate = 0.0, confidence = 0.95;
    bool accept_unreliable = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("gate", "Exit 1 unless an avoider's collision rate is provably low enough");
  sub->add_option("REPORT", a->path, "Campaign report, or estimate report (gated on its 95% upper bound)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--avoider", a->avoider, "Avoider to gate")->required();
  sub->add_option("--max-collision-rate", a->max_rate, "Largest acceptable collision rate")
      ->required()
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--confidence", a->confidence, "One-sided confidence of the Clopper-Pearson bound (default 0.95)")
      ->check(CLI::Range(0.5, 0.999999));
  sub->add_flag("--accept-unreliable", a->accept_unreliable,
                "Let an estimate its own report marks unreliable pass on its bound (the verdict line says so)");
  Command c{sub, [a] {
              return Print(reports::Gate(reports::ReadAnyReport(a->path, "saa gate reads"), a->avoider, a->max_rate,
                                         a->confidence, a->accept_unreliable));
            }};
  c.plugins = false;
  c.exits =
      "0 when the rate's one-sided upper bound is at most `--max-collision-rate` (and an estimate is reliable, or "
      "`--accept-unreliable` is given), 1 when not";
  return c;
}

Command AddCompare(CLI::App& app) {
  struct Args {
    std::string base, fresh, avoider = "guidance", base_avoider;
    double alpha = 0.05;
    bool require_better = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("compare", "Exit 1 when NEW is significantly worse than BASE");
  sub->add_option("BASE", a->base, "Baseline report")->required()->check(CLI::ExistingFile);
  sub->add_option("NEW", a->fresh, "New report (may be the same file)")->required()->check(CLI::ExistingFile);
  sub->add_option("--avoider", a->avoider, "Avoider in NEW (default guidance)");
  sub->add_option("--base-avoider", a->base_avoider, "Avoider in BASE (default: the same)");
  sub->add_option("--alpha", a->alpha, "Significance level (default 0.05)")->check(CLI::Range(1e-9, 0.5));
  sub->add_flag("--require-better", a->require_better, "Also fail unless NEW is significantly better");
  Command c{sub, [a] {
              return Print(reports::Compare(reports::ReadCampaignReport(a->base), reports::ReadCampaignReport(a->fresh),
                                            a->avoider, a->base_avoider, a->alpha, a->require_better));
            }};
  c.plugins = false;
  c.exits = "1 when NEW is significantly worse than BASE (or, with `--require-better`, not significantly better)";
  return c;
}

}  // namespace saa::cli
