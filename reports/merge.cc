#include "reports/merge.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>

#include "engine/json_input.h"
#include "reports/aggregate.h"
#include "reports/report.h"
#include "runner/record.h"

namespace saa::reports {
namespace {

using engine::InputError;
using ojson = nlohmann::ordered_json;
using runner::AddRange;
using runner::DescribeRanges;
using runner::Ranges;
using runner::RangesCount;

struct Part {
  std::string path;
  ojson report;                 // as written, in its key order
  Ranges covered;
  std::vector<AvoiderAggregate> aggregates;
};

// The file's text, for a regular file within the report limit.
std::string ReadText(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path + ": not a regular file");
  }
  if (static_cast<std::uint64_t>(st.st_size) > engine::kReportLimits.max_bytes) {
    ::close(fd);
    throw InputError(path + ": larger than the " + std::to_string(engine::kReportLimits.max_bytes >> 20) + " MiB limit for a report");
  }
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::read(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      throw InputError(path + ": read failed" + (n < 0 ? std::string(": ") + std::strerror(errno) : std::string(" (the file shrank)")));
    }
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  return text;
}

std::uint64_t Unsigned(const ojson& j, const char* key, const std::string& path) {
  if (!j.contains(key) || !j[key].is_number_unsigned()) throw InputError(path + ": /" + key + ": must be an integer >= 0");
  return j[key].get<std::uint64_t>();
}

// Where a JSON patch first changes its document ("" when nowhere).
std::string FirstChange(const nlohmann::json& from, const nlohmann::json& to) {
  const nlohmann::json patch = nlohmann::json::diff(from, to);
  if (patch.empty() || !patch[0].is_object()) return "";
  const auto it = patch[0].find("path");
  return it != patch[0].end() && it->is_string() ? it->get<std::string>() : "";
}

Part ReadPart(const ReportPart& part) {
  const std::string& path = part.where;
  const nlohmann::json strict = nlohmann::json(part.report);
  // The fields every reader needs, checked; covered_ranges among them, each a range that starts
  // after the one before it ends.
  const CampaignReport checked = ParseCampaignReport(strict, path);
  Part p;
  p.path = path;
  p.report = part.report;
  const ojson& r = p.report;
  if (!r.contains("covered_ranges")) {
    throw InputError(path + ": /covered_ranges: missing: a report written by a saa without merge data (rerun it with this saa)");
  }
  const std::uint64_t first = checked.first_encounter, requested = Unsigned(r, "encounters_requested", path);
  for (std::size_t i = 0; i < checked.covered.size(); ++i) {
    const auto [lo, hi] = checked.covered[i];
    if (lo >= hi || lo < first || hi - first > requested) {
      throw InputError(path + ": /covered_ranges/" + std::to_string(i) + ": [" + std::to_string(lo) + ", " + std::to_string(hi) +
                       ") is empty or outside the campaign's [" + std::to_string(first) + ", " +
                       std::to_string(first + requested) + ")");
    }
    AddRange(p.covered, lo, hi);
  }
  if (RangesCount(p.covered) != checked.encounters) {
    throw InputError(path + ": /covered_ranges: covers " + std::to_string(RangesCount(p.covered)) + " encounters, /encounters says " +
                     std::to_string(checked.encounters));
  }
  for (const auto& [name, entry] : strict["avoiders"].items()) {
    try {
      p.aggregates.push_back(AvoiderAggregateFromJson(entry, name));
    } catch (const std::runtime_error& e) {
      throw InputError(path + ": " + e.what());
    }
    if (p.aggregates.back().runs != RangesCount(p.covered)) {
      throw InputError(path + ": /avoiders/" + name + "/runs: " + std::to_string(p.aggregates.back().runs) + " runs for " +
                       std::to_string(RangesCount(p.covered)) + " encounters");
    }
  }
  // The order of the avoiders is the campaign's (the part's own key order).
  std::vector<AvoiderAggregate> ordered;
  for (const auto& [name, entry] : r["avoiders"].items()) {
    for (const AvoiderAggregate& a : p.aggregates) {
      if (a.name == name) ordered.push_back(a);
    }
  }
  p.aggregates = std::move(ordered);
  // Every derived number must be what its own data gives: a hand-edited or damaged entry is
  // refused, not merged.
  const nlohmann::json rebuilt = nlohmann::json::parse(AvoidersReportJson(p.aggregates).dump());
  if (rebuilt != strict["avoiders"]) {
    const std::string where = FirstChange(strict["avoiders"], rebuilt);
    throw InputError(path + ": /avoiders" + where + ": disagrees with the part's own counts, histograms and sums (a damaged or edited report)");
  }
  return p;
}

// A range of encounters and the part that holds it.
struct Owned {
  std::uint64_t lo, hi;
  std::size_t part;
};

// Every part's ranges, sorted by their first encounter.
std::vector<Owned> InEncounterOrder(const std::vector<Ranges>& part_ranges) {
  std::vector<Owned> all;
  for (std::size_t i = 0; i < part_ranges.size(); ++i) {
    for (const auto& [lo, hi] : part_ranges[i]) all.push_back({lo, hi, i});
  }
  std::sort(all.begin(), all.end(), [](const Owned& x, const Owned& y) { return x.lo < y.lo; });
  return all;
}

// The campaign a part belongs to: every field that must agree, with why.
void CheckSameCampaign(const Part& a, const Part& b) {
  const auto differ = [&](const std::string& what, const ojson& x, const ojson& y) {
    throw InputError(b.path + ": not a part of the campaign of " + a.path + ": " + what + " differ (" + x.dump() + " vs " + y.dump() +
                     ")");
  };
  for (const char* key : {"schema", "version", "tool_version", "tool_commit", "campaign_hash", "seed", "first_encounter",
                          "encounters_requested"}) {
    const ojson x = a.report.value(key, ojson()), y = b.report.value(key, ojson());
    if (x != y) differ(std::string("their ") + key + "s", x, y);
  }
  ojson names_a = ojson::array(), names_b = ojson::array();
  for (const auto& [name, e] : a.report["avoiders"].items()) names_a.push_back(name);
  for (const auto& [name, e] : b.report["avoiders"].items()) names_b.push_back(name);
  if (names_a != names_b) differ("their avoiders", names_a, names_b);
  if (a.report.value("config", ojson()) != b.report.value("config", ojson())) {
    throw InputError(b.path + ": not a part of the campaign of " + a.path + ": their configs differ at /config" +
                     FirstChange(nlohmann::json::parse(a.report.value("config", ojson()).dump()),
                                 nlohmann::json::parse(b.report.value("config", ojson()).dump())));
  }
  // Plugins: the same code (name and SHA-256); where each file lay may differ.
  const auto plugins = [](const ojson& r) {
    ojson out = ojson::array();
    for (const ojson& p : r.value("plugins", ojson::array())) {
      out.push_back({{"name", p.value("name", ojson())}, {"sha256", p.value("sha256", ojson())}, {"avoiders", p.value("avoiders", ojson())}});
    }
    return out;
  };
  if (plugins(a.report) != plugins(b.report)) differ("their plugins", plugins(a.report), plugins(b.report));
}

}  // namespace

ReportPart ReadReportPart(const std::string& path) {
  const std::string text = ReadText(path);
  (void)engine::ParseJsonStrictly(text, path, engine::kReportLimits);  // size, depth, duplicate keys
  return {path, ojson::parse(text)};
}

MergeResult MergeReports(const std::vector<std::string>& paths, bool allow_partial) {
  std::vector<ReportPart> parts;
  for (const std::string& path : paths) parts.push_back(ReadReportPart(path));
  return MergeReportParts(parts, allow_partial);
}

MergeResult MergeReportParts(const std::vector<ReportPart>& given, bool allow_partial) {
  if (given.empty()) throw InputError("merge: give the reports to merge");
  std::vector<Part> parts;
  parts.reserve(given.size());
  for (const ReportPart& part : given) {
    parts.push_back(ReadPart(part));
    if (parts.size() > 1) CheckSameCampaign(parts.front(), parts.back());
  }
  // No encounter twice: sort every part's ranges and look at neighbours.
  std::vector<Ranges> part_ranges;
  for (const Part& p : parts) part_ranges.push_back(p.covered);
  const std::vector<Owned> all = InEncounterOrder(part_ranges);
  for (std::size_t i = 1; i < all.size(); ++i) {
    const Owned &prev = all[i - 1], &cur = all[i];
    if (cur.lo < prev.hi) {
      throw InputError(parts[cur.part].path + " and " + parts[prev.part].path + " overlap: both hold encounters [" +
                       std::to_string(cur.lo) + ", " + std::to_string(std::min(prev.hi, cur.hi)) + ")" +
                       (cur.part == prev.part ? "" : " (the same part given twice, or parts of two splits)"));
    }
  }
  MergeResult out;
  for (const Owned& o : all) AddRange(out.covered, o.lo, o.hi);
  out.part_ranges = std::move(part_ranges);
  for (const AvoiderAggregate& a : parts.front().aggregates) out.avoiders.push_back(a.name);
  const ojson& head = parts.front().report;
  const std::uint64_t first = head["first_encounter"].get<std::uint64_t>();
  const std::uint64_t requested = head["encounters_requested"].get<std::uint64_t>();
  std::uint64_t at = first;
  for (const auto& [lo, hi] : out.covered) {
    if (lo > at) out.missing.emplace_back(at, lo);
    at = hi;
  }
  if (at < first + requested) out.missing.emplace_back(at, first + requested);
  if (!out.missing.empty() && !allow_partial) {
    throw InputError("merge: " + std::to_string(RangesCount(out.missing)) + " of the campaign's " + std::to_string(requested) +
                     " encounters are in no part: " + DescribeRanges(out.missing) +
                     " (run the missing shards, or merge with --allow-partial)");
  }

  // Merge in any order: the aggregates' parts are exact, so the result does not depend on it.
  std::vector<AvoiderAggregate> merged = parts.front().aggregates;
  bool interrupted = false;
  int threads = 0;
  double wall = 0.0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) {
      for (std::size_t a = 0; a < merged.size(); ++a) merged[a].Merge(parts[i].aggregates[a]);
    }
    interrupted = interrupted || parts[i].report.value("interrupted", false);
    threads = std::max(threads, parts[i].report.value("threads", 0));
    wall += parts[i].report.value("wall_time_s", 0.0);
  }
  const std::uint64_t done = RangesCount(out.covered);
  ojson ranges = ojson::array();
  for (const auto& [lo, hi] : out.covered) ranges.push_back({lo, hi});
  double simulated = 0.0;
  for (const AvoiderAggregate& a : merged) simulated += a.simulated_s.Value();

  ojson report = head;  // its identity, in its key order: what a single run writes
  report["encounters"] = done;
  report["complete"] = done == requested;
  report["encounters_covered"] =
      out.covered.size() > 1 ? ojson(nullptr) : out.covered.empty() ? ojson{first, first} : ranges[0];
  report["covered_ranges"] = ranges;
  report["interrupted"] = interrupted && done < requested;
  report["threads"] = threads;
  report["wall_time_s"] = wall;  // the parts' wall times added: what the campaign cost
  report["simulated_s"] = simulated;
  report["avoiders"] = AvoidersReportJson(merged);
  report.erase("shard");
  // The builds whose results the parts hold (each part's "builds", or its own build): named
  // when there is more than one, as a single run that resumed another build's journal does.
  ojson builds = ojson::array();
  for (const Part& p : parts) {
    const ojson own = {{"tool_version", p.report.value("tool_version", ojson())}, {"tool_commit", p.report.value("tool_commit", ojson())}};
    for (const ojson& b : p.report.contains("builds") ? p.report["builds"] : ojson::array({own})) {
      if (std::find(builds.begin(), builds.end(), b) == builds.end()) builds.push_back(b);
    }
  }
  if (builds.size() > 1) {
    report["builds"] = builds;
  } else {
    report.erase("builds");
  }
  out.report = std::move(report);
  return out;
}

namespace {

// One part's records file, read line by line as the merge asks for its encounters in order.
class PartRecords {
 public:
  PartRecords(std::string path, std::string part) : path_(std::move(path)), part_(std::move(part)), in_(path_) {
    if (!in_) throw InputError(path_ + ": cannot open the records of " + part_ + ": " + std::strerror(errno));
  }

  // Copies the lines of encounter k, one per avoider in the campaign's order, to `out`.
  void Copy(std::uint64_t k, const std::vector<std::string>& avoiders, runner::OutputFile& out) {
    for (const std::string& avoider : avoiders) {
      if (!std::getline(in_, line_)) {
        Fail("ends before the record of encounter " + std::to_string(k) + " for " + avoider);
      }
      ++line_number_;
      runner::EncounterRecord r;
      try {
        r = runner::RecordFromJson(nlohmann::json::parse(line_), avoiders);
      } catch (const std::exception& e) {
        Fail(std::string("not a record: ") + e.what());
      }
      if (r.encounter != k || avoiders[static_cast<std::size_t>(r.avoider)] != avoider) {
        Fail("the record of encounter " + std::to_string(r.encounter) + " for " + avoiders[static_cast<std::size_t>(r.avoider)] +
             " where " + part_ + " has encounter " + std::to_string(k) + " for " + avoider + " next");
      }
      out.Write(line_);
      out.Write("\n");
    }
  }

  // Every line read: nothing may follow the part's last encounter.
  void Finish() {
    if (std::getline(in_, line_)) {
      ++line_number_;
      Fail("a line after the records of every encounter " + part_ + " holds");
    }
    if (in_.bad()) Fail("read failed");
  }

 private:
  [[noreturn]] void Fail(const std::string& why) const {
    throw InputError(path_ + ":" + std::to_string(line_number_) + ": " + why + ": not the records of " + part_);
  }

  std::string path_, part_;
  std::ifstream in_;
  std::string line_;
  std::size_t line_number_ = 0;
};

}  // namespace

void MergeRecords(const MergeResult& m, const std::vector<std::string>& parts, const std::vector<std::string>& records,
                  runner::OutputFile& out) {
  if (parts.size() != records.size() || parts.size() != m.part_ranges.size()) {
    throw InputError("merge: " + std::to_string(records.size()) + " records files for " + std::to_string(parts.size()) +
                     " parts: give one per part, in the parts' order");
  }
  std::vector<PartRecords> files;
  files.reserve(parts.size());
  for (std::size_t i = 0; i < parts.size(); ++i) files.emplace_back(records[i], parts[i]);
  // The parts' ranges in encounter order; each part's own come in its file's order.
  for (const Owned& o : InEncounterOrder(m.part_ranges)) {
    for (std::uint64_t k = o.lo; k < o.hi; ++k) files[o.part].Copy(k, m.avoiders, out);
  }
  for (PartRecords& f : files) f.Finish();
}

std::string RecordsBeside(const std::string& part) {
  const std::string json = ".json";
  if (part.size() > json.size() && part.compare(part.size() - json.size(), json.size(), json) == 0) {
    return part.substr(0, part.size() - json.size()) + ".jsonl";
  }
  return part + ".jsonl";
}

}  // namespace saa::reports
