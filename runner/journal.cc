#include "runner/journal.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

#include "engine/json_input.h"
#include "runner/campaign.h"
#include "runner/output_file.h"
#include "runner/ranges.h"

namespace saa::runner {
namespace {

using engine::InputError;
using nlohmann::json;

constexpr int kJournalVersion = 1;

// Reads lines from `fd` one at a time, each at most `max` bytes.
class LineReader {
 public:
  LineReader(int fd, const std::string& path, std::size_t max) : fd_(fd), path_(path), max_(max) {}
  /// The next line (without '\n'); false at the end. `complete`: it ended with '\n'.
  bool Next(std::string& line, bool& complete, std::int64_t& offset) {
    line.clear();
    offset = consumed_;
    for (;;) {
      const auto nl = std::find(buf_.begin() + static_cast<std::ptrdiff_t>(pos_), buf_.end(), '\n');
      line.append(buf_.begin() + static_cast<std::ptrdiff_t>(pos_), nl);
      const std::size_t took = static_cast<std::size_t>(nl - buf_.begin()) - pos_;
      consumed_ += static_cast<std::int64_t>(took);
      if (line.size() > max_) {
        throw InputError(path_ + ": line " + std::to_string(lines_ + 1) + " is longer than the " + std::to_string(max_ >> 20) +
                         " MiB limit for a journal line");
      }
      if (nl != buf_.end()) {
        pos_ += took + 1;
        ++consumed_;
        ++lines_;
        complete = true;
        return true;
      }
      buf_.resize(1 << 20);
      pos_ = 0;
      ssize_t n;
      do n = ::read(fd_, buf_.data(), buf_.size());
      while (n < 0 && errno == EINTR);
      if (n < 0) throw OutputError(path_ + ": read failed: " + std::strerror(errno));
      buf_.resize(static_cast<std::size_t>(n));
      if (n == 0) {
        complete = false;
        if (line.empty()) return false;
        ++lines_;
        return true;
      }
    }
  }
  std::uint64_t lines() const { return lines_; }

 private:
  int fd_;
  const std::string& path_;
  std::size_t max_;
  std::string buf_;
  std::size_t pos_ = 0;
  std::int64_t consumed_ = 0;
  std::uint64_t lines_ = 0;
};

// The next line of a journal after its header, parsed: false at the end, or at a torn last
// line (a write cut by a kill), which goes into `warnings` as dropped. Any other line that is
// not JSON is a damaged journal.
bool NextJournalLine(LineReader& lines, const std::string& path, json& j, std::int64_t& offset, std::int64_t& length,
                     std::string& where, std::vector<std::string>& warnings, const char* what_runs_again) {
  std::string line;
  bool complete = false;
  if (!lines.Next(line, complete, offset)) return false;
  where = path + ": line " + std::to_string(lines.lines());
  if (!complete) {
    warnings.push_back(where + ": dropped a torn last line (" + std::to_string(line.size()) +
                       " bytes, cut by an interruption); its " + what_runs_again + " runs again");
    return false;
  }
  try {
    j = engine::ParseJsonStrictly(line, where, engine::kJournalLineLimits);
  } catch (const InputError& e) {
    throw InputError(std::string(e.what()) + " (only a last line may be torn; this journal is damaged)");
  }
  length = static_cast<std::int64_t>(line.size());
  return true;
}

// Opens a journal for appending: a regular file, never one with content unless resuming.
// Returns the descriptor and the file's size.
int OpenJournal(const std::string& path, bool resume, std::int64_t& size) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  if (fd < 0) throw OutputError(path + ": cannot open the journal: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int e = errno;
    ::close(fd);
    throw OutputError(path + ": cannot inspect the journal: " + std::strerror(e));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path + ": a journal must be a regular file");
  }
  if (!resume && st.st_size > 0) {
    ::close(fd);
    throw InputError(path + ": a journal is already there (" + std::to_string(st.st_size) +
                     " bytes): add --resume to continue it, or remove it to start over");
  }
  size = st.st_size;
  return fd;
}

// Bytes [offset, offset + length) of an open journal.
std::string ReadJournalLine(int fd, std::int64_t offset, std::int64_t length, const std::string& what) {
  std::string line(static_cast<std::size_t>(length), '\0');
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::pread(fd, line.data() + done, line.size() - done, offset + static_cast<off_t>(done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw OutputError(what + ": cannot read it back: " + std::strerror(n < 0 ? errno : EIO));
    done += static_cast<std::size_t>(n);
  }
  return line;
}

// The build a header or resumed_by object names: both strings, or neither (a journal begun
// before journals named their build).
Build BuildOf(const json& j, const std::string& where) {
  const bool has_version = j.is_object() && j.contains("tool_version"), has_commit = j.is_object() && j.contains("tool_commit");
  if (!has_version && !has_commit) return {};
  if (!has_version || !has_commit || !j["tool_version"].is_string() || !j["tool_commit"].is_string() ||
      j["tool_version"].get_ref<const std::string&>().empty()) {
    throw InputError(where + ": tool_version and tool_commit must both be non-empty strings");
  }
  return {j["tool_version"].get<std::string>(), j["tool_commit"].get<std::string>()};
}

// The header without the build's fields, which JournalFile checks: what a format compares.
json WithoutBuild(json h) {
  if (h.is_object()) h.erase("tool_version"), h.erase("tool_commit");
  return h;
}

}  // namespace

JournalScan ScanJournalFile(int fd, const std::string& path, const JournalFormat& format) {
  JournalScan scan;
  LineReader lines(fd, path, engine::kJournalLineLimits.max_bytes);
  std::string line;
  bool complete = false;
  std::int64_t offset = 0;
  if (!lines.Next(line, complete, offset)) {
    scan.warnings.push_back(path + ": the journal is empty: starting the " + format.kind + " from the beginning");
    return scan;
  }
  if (!complete) {
    // A kill while the header was written leaves a prefix of this run's header; anything else
    // is some other file, and is left alone.
    if (format.header.rfind(line, 0) != 0) {
      throw InputError(path + ": not a saa " + format.kind + " journal (one unterminated line that is not a journal header)");
    }
    scan.warnings.push_back(path + ": the journal holds only a torn header (" + std::to_string(line.size()) +
                            " bytes): starting the " + format.kind + " from the beginning");
    return scan;
  }
  json header;
  try {
    header = engine::ParseJsonStrictly(line, path + ": line 1", engine::kJournalLineLimits);
  } catch (const InputError&) {
    throw InputError(path + ": not a saa " + format.kind + " journal (its first line is not JSON)");
  }
  if (const std::string why = format.check_header(header); !why.empty()) throw InputError(path + ": " + why);
  scan.header_ok = true;
  scan.good_bytes = static_cast<std::int64_t>(line.size()) + 1;
  scan.builds.push_back(BuildOf(header, path + ": line 1"));
  scan.last_build = scan.builds.back();
  JournalLine entry;
  while (NextJournalLine(lines, path, entry.value, entry.offset, entry.length, entry.where, scan.warnings, format.unit.c_str())) {
    if (entry.value.is_object() && entry.value.contains("resumed_by")) {
      // A build that resumed the journal from here on.
      if (entry.value.size() != 1) throw InputError(entry.where + ": a resumed_by line holds the build alone");
      const Build b = BuildOf(entry.value["resumed_by"], entry.where + ": /resumed_by");
      if (b.tool_version.empty()) throw InputError(entry.where + ": /resumed_by: must name a build");
      if (std::find(scan.builds.begin(), scan.builds.end(), b) == scan.builds.end()) scan.builds.push_back(b);
      scan.last_build = b;
    } else {
      format.entry(entry);
    }
    scan.good_bytes = entry.offset + entry.length + 1;
  }
  return scan;
}

JournalFile::JournalFile(const std::string& path, const JournalFormat& format, bool resume, bool allow_other_build)
    : path_(path) {
  std::int64_t size = 0;
  fd_ = OpenJournal(path, resume, size);
  try {
    JournalScan scan;
    if (resume && size > 0) {
      scan = ScanJournalFile(fd_, path, format);
    } else if (resume) {
      scan.warnings.push_back(path + ": no journal yet: starting the " + format.kind + " from the beginning");
    }
    warnings_ = std::move(scan.warnings);
    // Results of another build would be mixed with this one's in one report: only when asked.
    const Build mine = ThisBuild();
    const auto other = std::find_if(scan.builds.begin(), scan.builds.end(), [&](const Build& b) { return !(b == mine); });
    if (other != scan.builds.end() && !allow_other_build) {
      throw InputError(path + ": the journal holds results of " + other->Describe() + ", and this is " + mine.Describe() +
                       ": resuming would mix two builds' results in one " + format.kind +
                       "; resume with that build, or add --allow-other-build to accept the mix (the report then names every "
                       "build)");
    }
    // Drop a torn tail (or a torn header) before appending.
    if (scan.good_bytes != size && ::ftruncate(fd_, scan.good_bytes) != 0) {
      throw OutputError(path + ": cannot drop the journal's torn last line: " + std::strerror(errno));
    }
    if (!scan.header_ok) Append(format.header);
    if (other != scan.builds.end()) {
      warnings_.push_back(path + ": holds results of " + other->Describe() + "; this run adds " + mine.Describe() +
                          "'s (--allow-other-build), and the report names every build");
      if (!(scan.last_build == mine)) Append(nlohmann::ordered_json{{"resumed_by", BuildJson(mine)}}.dump());
      for (const Build& b : scan.builds) {  // the other builds in the order they came, this one last
        if (!(b == mine)) mixed_builds_.push_back(b);
      }
      mixed_builds_.push_back(mine);
    }
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

JournalFile::~JournalFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::string JournalFile::ReadLine(std::int64_t offset, std::int64_t length, const std::string& what) const {
  return ReadJournalLine(fd_, offset, length, what);
}

void JournalFile::Append(const std::string& line) {
  WriteAll(fd_, line + "\n", path_);  // one write(2) unless the disk is full: a kill tears at most this line
  if (::fdatasync(fd_) != 0) throw OutputError(path_ + ": journal sync failed: " + std::strerror(errno));
}

std::string JournalHeader(const sampler::CampaignConfig& c) {
  nlohmann::ordered_json h{{"journal", "saa.campaign"},
                           {"version", kJournalVersion},
                           {"campaign_hash", CampaignHash(c)},
                           {"first", c.first},
                           {"block_size", c.block_size}};
  // Only with plugins: the header of a campaign of built-in avoiders is what it always was.
  if (nlohmann::ordered_json plugins = PluginsJson(c.avoiders); !plugins.empty()) h["plugins"] = std::move(plugins);
  // The build last, so that a torn header of another build is still a prefix of this one's
  // for as long as it can be.
  const nlohmann::ordered_json build = BuildJson(ThisBuild());  // outlives the loop
  for (const auto& [key, value] : build.items()) h[key] = value;
  return h.dump();
}

namespace {

// Says how the header `h` differs from this campaign's, or "" when it is this campaign's.
std::string HeaderMismatch(const json& h, const sampler::CampaignConfig& c) {
  // A field as JSON (null when absent): never a type error, whatever the file holds.
  const auto field = [&](const char* key) { return h.is_object() && h.contains(key) ? h.at(key) : json(nullptr); };
  if (!h.is_object() || field("journal") != "saa.campaign")
    return "not a saa campaign journal (its first line is not a saa.campaign header)";
  if (field("version") != kJournalVersion) {
    return "journal version " + field("version").dump() + "; this saa reads version " + std::to_string(kJournalVersion);
  }
  const json mine = json::parse(JournalHeader(c));
  if (field("first") != mine["first"]) {
    return "journal starts at encounter " + field("first").dump() + ", this campaign at " + mine["first"].dump();
  }
  if (field("block_size") != mine["block_size"]) {
    return "journal has block_size " + field("block_size").dump() + ", this campaign " + mine["block_size"].dump();
  }
  if (field("campaign_hash") != mine["campaign_hash"]) {
    return "journal of another campaign: campaign_hash " + field("campaign_hash").dump() + ", this campaign's is " +
           mine["campaign_hash"].dump() + " (the config, seed, avoiders or distribution differ)";
  }
  // Plugins: the same code must fly the rest of the campaign. A plugin is known by its name and
  // the SHA-256 of its file; the path may change (a moved file is the same plugin).
  const json theirs_plugins = field("plugins").is_array() ? field("plugins") : json::array();
  const json mine_plugins = mine.contains("plugins") ? mine.at("plugins") : json::array();
  const auto text = [](const json& j, const char* key) -> std::string {
    if (!j.is_object() || !j.contains(key)) return "?";
    const json& v = j.at(key);
    return v.is_string() ? v.get<std::string>() : "?";
  };
  auto describe = [&](const json& p) {
    return "plugin \"" + text(p, "name") + "\" (sha256 " + text(p, "sha256") + ", " + text(p, "path") + ")";
  };
  for (const json& p : mine_plugins) {
    const json* same = nullptr;
    for (const json& q : theirs_plugins) {
      if (text(q, "name") == text(p, "name")) same = &q;
    }
    if (!same) {
      return "the journal was written without " + describe(p) + ": a campaign resumes only with the plugins it began with";
    }
    if (text(*same, "sha256") != text(p, "sha256") || !same->contains("avoiders") || same->at("avoiders") != p.at("avoiders")) {
      return "the journal was written with " + describe(*same) + ", and this run loads " + describe(p) +
             ": a changed plugin would mix two avoiders' results; start a new journal";
    }
  }
  for (const json& q : theirs_plugins) {
    const bool loaded =
        std::any_of(mine_plugins.begin(), mine_plugins.end(), [&](const json& p) { return text(q, "name") == text(p, "name"); });
    if (!loaded) return "the journal was written with " + describe(q) + ", which this run does not load (add --plugin)";
  }
  json h_rest = WithoutBuild(h), mine_rest = WithoutBuild(mine);
  h_rest.erase("plugins");
  mine_rest.erase("plugins");
  if (h_rest != mine_rest || (h.contains("plugins") && !h.at("plugins").is_array())) {
    return "its header has fields this saa does not write: " + h.dump();
  }
  return "";
}

std::vector<EncounterRecord> BlockFromJson(const json& j, std::uint64_t block, const std::string& where,
                                           const sampler::CampaignConfig& c) {
  const auto size = static_cast<std::uint64_t>(c.block_size);
  const std::size_t n = c.avoiders.size();
  if (!j.is_object() || !j.contains("block") || !j.contains("records") || !j["records"].is_array()) {
    throw InputError(where + ": not a journal block (an object with \"block\" and \"records\")");
  }
  if (j["block"] != block) throw InputError(where + ": expected block " + std::to_string(block) + ", found " + j["block"].dump());
  const json& records = j["records"];
  if (records.empty() || records.size() % n != 0 || records.size() / n > size) {
    throw InputError(where + ": holds " + std::to_string(records.size()) + " records; a block holds " + std::to_string(n) +
                     " (one per avoider) for each of at most " + std::to_string(size) + " encounters");
  }
  std::vector<EncounterRecord> out;
  out.reserve(records.size());
  const std::uint64_t k0 = c.first + block * size;
  for (std::size_t t = 0; t < records.size(); ++t) {
    const std::string at = where + ": /records/" + std::to_string(t);
    EncounterRecord r;
    try {
      r = RecordFromJson(records[t], c.avoiders);
    } catch (const std::exception& e) {
      throw InputError(at + ": not an encounter record: " + e.what());
    }
    if (r.encounter != k0 + t / n || r.avoider != static_cast<int>(t % n)) {
      throw InputError(at + ": encounter " + std::to_string(r.encounter) + " of " +
                       c.avoiders[static_cast<std::size_t>(r.avoider)] + " where block " + std::to_string(block) +
                       " has encounter " + std::to_string(k0 + t / n) + " of " + c.avoiders[t % n]);
    }
    out.push_back(std::move(r));
  }
  return out;
}

// The campaign journal's lines: its header, and blocks indexed into `index` (sized n_blocks).
JournalFormat CampaignFormat(const sampler::CampaignConfig& c, JournalIndex& index) {
  JournalFormat f;
  f.kind = "campaign", f.unit = "block";
  f.header = JournalHeader(c);
  f.check_header = [&c](const json& h) { return HeaderMismatch(h, c); };
  f.entry = [&c, &index](const JournalLine& line) {
    const json& peek = line.value;
    // The block number first, to check the line against the right encounters.
    if (!peek.is_object() || !peek.contains("block") || !peek["block"].is_number_unsigned()) {
      throw InputError(line.where + ": not a journal block (an object with an unsigned \"block\" and \"records\")");
    }
    const auto b = peek["block"].get<std::uint64_t>();
    const std::uint64_t max_block =
        (std::numeric_limits<std::uint64_t>::max() - c.first) / static_cast<std::uint64_t>(c.block_size);
    if (b > max_block) throw InputError(line.where + ": block " + std::to_string(b) + " lies beyond the last encounter index");
    const std::vector<EncounterRecord> records = BlockFromJson(peek, b, line.where, c);
    // A block outside this run's range, or journaled by a run of another length: kept in the
    // file for a later run, not used now.
    if (b >= index.blocks.size() || records.size() != BlockEncounters(c, b) * c.avoiders.size()) return;
    if (index.blocks[b].offset < 0) index.blocks[b] = {line.offset, line.length};
  };
  return f;
}

}  // namespace

std::vector<EncounterRecord> ParseJournalBlock(std::string_view line, std::uint64_t block, const std::string& where,
                                               const sampler::CampaignConfig& c) {
  return BlockFromJson(engine::ParseJsonStrictly(line, where, engine::kJournalLineLimits), block, where, c);
}

std::string JournalBlockLine(std::uint64_t block, const std::vector<EncounterRecord>& records,
                             const std::vector<std::string>& avoiders) {
  nlohmann::ordered_json line = {{"block", block}, {"records", nlohmann::ordered_json::array()}};
  for (const EncounterRecord& r : records) line["records"].push_back(RecordToJson(r, avoiders));
  return line.dump();
}

JournalIndex ScanJournal(int fd, const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks) {
  JournalIndex index;
  index.blocks.assign(n_blocks, {});
  static_cast<JournalScan&>(index) = ScanJournalFile(fd, path, CampaignFormat(c, index));
  return index;
}

JournalFormat CampaignJournal::Format(std::uint64_t n_blocks) {
  index_.blocks.assign(n_blocks, {});
  return CampaignFormat(c_, index_);
}

CampaignJournal::CampaignJournal(const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks, bool resume,
                                 bool allow_other_build)
    : c_(c), file_(path, Format(n_blocks), resume, allow_other_build) {}

std::vector<EncounterRecord> CampaignJournal::Read(std::uint64_t block) const {
  const JournalIndex::Line& l = index_.blocks[block];
  const std::string where = file_.path() + ": block " + std::to_string(block);
  return ParseJournalBlock(file_.ReadLine(l.offset, l.length, where), block, where, c_);
}

void CampaignJournal::Append(std::uint64_t block, const std::vector<EncounterRecord>& records) {
  file_.Append(JournalBlockLine(block, records, c_.avoiders));
}

namespace {

// The first place where `theirs` differs from `mine`, as "/a/b: the journal's is X, this
// estimate's Y"; "" when they are equal.
std::string FirstDifference(const json& theirs, const nlohmann::ordered_json& mine, const std::string& at) {
  if (theirs.is_object() && mine.is_object()) {
    for (auto it = mine.begin(); it != mine.end(); ++it) {
      const json missing;
      const std::string why =
          FirstDifference(theirs.contains(it.key()) ? theirs.at(it.key()) : missing, it.value(), at + "/" + it.key());
      if (!why.empty()) return why;
    }
    for (auto it = theirs.begin(); it != theirs.end(); ++it) {
      if (!mine.contains(it.key())) return at + "/" + it.key() + ": the journal has it, this estimate does not";
    }
    return "";
  }
  if (theirs == json(mine)) return "";
  return (at.empty() ? std::string("/") : at) + ": the journal's is " + (theirs.is_null() ? "absent" : theirs.dump()) +
         ", this estimate's " + mine.dump();
}

}  // namespace

JournalFormat EstimateJournal::Format(const nlohmann::ordered_json& header, const RunCheck& check) {
  JournalFormat f;
  f.kind = "estimate", f.unit = "batch";
  f.header = header.dump();
  f.check_header = [header](const json& theirs) -> std::string {
    if (!theirs.is_object() || !theirs.contains("journal") || theirs["journal"] != "saa.estimate") {
      return "not a saa estimate journal (its first line is not a saa.estimate header)";
    }
    nlohmann::ordered_json mine = header;
    mine.erase("tool_version"), mine.erase("tool_commit");
    if (const std::string why = FirstDifference(WithoutBuild(theirs), mine, ""); !why.empty()) {
      const bool model = why.rfind("/campaign_hash", 0) == 0;
      return "the journal of another estimate: " + why + (model ? " (the config, the seed or the perception differ)" : "") +
             "; resume with the same config and options, or start a new journal";
    }
    return "";
  };
  f.entry = [this, check](const JournalLine& line) {
    const json& j = line.value;
    if (!j.is_object() || j.size() != 2 || !j.contains("first") || !j["first"].is_number_unsigned() || !j.contains("runs") ||
        !j["runs"].is_array() || j["runs"].empty()) {
      throw InputError(line.where +
                       ": not an estimate batch (an object of an unsigned \"first\" and a non-empty \"runs\" array)");
    }
    const auto first = j["first"].get<std::uint64_t>();
    if (first != next_run_) {
      throw InputError(line.where + ": a batch from run " + std::to_string(first) + " where the journal's runs end at " +
                       std::to_string(next_run_) + " (batches are journaled in order: this journal is damaged)");
    }
    const json& runs = j["runs"];
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const std::string at = line.where + ": /runs/" + std::to_string(i);
      if (!runs[i].is_string()) throw InputError(at + ": must be a string (a run's text)");
      try {
        check(runs[i].get<std::string>(), first + i);
      } catch (const std::exception& e) {
        throw InputError(at + ": not a run of this estimate: " + e.what());
      }
    }
    batches_[first] = {line.offset, line.length, runs.size()};
    next_run_ += runs.size();
    ++batch_count_;
  };
  return f;
}

EstimateJournal::EstimateJournal(const std::string& path, const nlohmann::ordered_json& header, bool resume,
                                 const RunCheck& check, bool allow_other_build)
    : file_(path, Format(header, check), resume, allow_other_build) {}

bool EstimateJournal::Read(std::uint64_t first, std::uint64_t n, std::vector<std::string>& texts) const {
  const auto it = batches_.find(first);
  if (it == batches_.end()) return false;
  const Batch& b = it->second;
  const std::string where = file_.path() + ": the batch from run " + std::to_string(first);
  if (b.runs != n) {
    throw InputError(where + " holds " + std::to_string(b.runs) + " runs where the estimator asks for " + std::to_string(n) +
                     ": the journal is not this estimate's");
  }
  const json j = engine::ParseJsonStrictly(file_.ReadLine(b.offset, b.length, where), where, engine::kJournalLineLimits);
  texts.clear();
  for (const json& r : j.at("runs")) texts.push_back(r.get<std::string>());
  return true;
}

void EstimateJournal::Append(std::uint64_t first, const std::vector<std::string>& texts) {
  file_.Append(nlohmann::ordered_json{{"first", first}, {"runs", texts}}.dump());
  next_run_ = std::max(next_run_, first + texts.size());
  ++batch_count_;
}

// One point's part of a sweep journal.
class SweepJournal::View final : public BlockJournal {
 public:
  View(SweepJournal& journal, std::size_t point) : journal_(journal), point_(point) {}
  bool Has(std::uint64_t block) const override {
    const auto& blocks = journal_.index_[point_];
    return block < blocks.size() && blocks[block].offset >= 0;
  }
  std::vector<EncounterRecord> Read(std::uint64_t block) const override {
    const JournalIndex::Line& l = journal_.index_[point_][block];
    const std::string where = journal_.file_.path() + ": point " + std::to_string(point_) + ", block " + std::to_string(block);
    const json j =
        engine::ParseJsonStrictly(journal_.file_.ReadLine(l.offset, l.length, where), where, engine::kJournalLineLimits);
    return BlockFromJson(j, block, where, *journal_.points_[point_]);
  }
  void Append(std::uint64_t block, const std::vector<EncounterRecord>& records) override {
    nlohmann::ordered_json line = {{"point", point_}, {"block", block}, {"records", nlohmann::ordered_json::array()}};
    for (const EncounterRecord& r : records) line["records"].push_back(RecordToJson(r, journal_.points_[point_]->avoiders));
    journal_.file_.Append(line.dump());
  }

 private:
  SweepJournal& journal_;
  std::size_t point_;
};

SweepJournal::~SweepJournal() = default;

BlockJournal& SweepJournal::Point(std::size_t i) { return *views_[i]; }

std::string SweepJournal::Header(const std::string& sweep_hash) const {
  const sampler::CampaignConfig& c = *points_.front();
  nlohmann::ordered_json h{{"journal", "saa.sweep"},   {"version", kJournalVersion}, {"sweep_hash", sweep_hash},
                           {"points", points_.size()}, {"first", c.first},           {"block_size", c.block_size}};
  if (nlohmann::ordered_json plugins = PluginsJson(c.avoiders); !plugins.empty()) h["plugins"] = std::move(plugins);
  const nlohmann::ordered_json build = BuildJson(ThisBuild());
  for (const auto& [key, value] : build.items()) h[key] = value;
  return h.dump();
}

JournalFormat SweepJournal::Format(const std::string& sweep_hash) {
  index_.assign(points_.size(), {});
  for (std::size_t p = 0; p < points_.size(); ++p) index_[p].assign(CampaignBlocks(*points_[p]), {});
  JournalFormat f;
  f.kind = "sweep", f.unit = "block";
  f.header = Header(sweep_hash);
  f.check_header = [mine_text = f.header](const json& theirs) -> std::string {
    if (!theirs.is_object() || !theirs.contains("journal") || theirs["journal"] != "saa.sweep") {
      return "not a saa sweep journal (its first line is not a saa.sweep header)";
    }
    nlohmann::ordered_json mine = nlohmann::ordered_json::parse(mine_text);
    mine.erase("tool_version"), mine.erase("tool_commit");
    if (const std::string why = FirstDifference(WithoutBuild(theirs), mine, ""); !why.empty()) {
      const bool sweep = why.rfind("/sweep_hash", 0) == 0;
      return "the journal of another sweep: " + why +
             (sweep ? " (the sweep file, its base campaign or its avoiders differ)" : "") +
             "; resume with the same sweep, or start a new journal";
    }
    return "";
  };
  f.entry = [this](const JournalLine& line) {
    const json& j = line.value;
    if (!j.is_object() || !j.contains("point") || !j["point"].is_number_unsigned() || !j.contains("block") ||
        !j["block"].is_number_unsigned()) {
      throw InputError(line.where + ": not a sweep block (an object with an unsigned \"point\", \"block\" and \"records\")");
    }
    const auto p = j["point"].get<std::uint64_t>(), b = j["block"].get<std::uint64_t>();
    if (p >= points_.size()) {
      throw InputError(line.where + ": point " + std::to_string(p) + " of a sweep of " + std::to_string(points_.size()) +
                       " points");
    }
    const sampler::CampaignConfig& c = *points_[p];
    const std::uint64_t max_block =
        (std::numeric_limits<std::uint64_t>::max() - c.first) / static_cast<std::uint64_t>(c.block_size);
    if (b > max_block) throw InputError(line.where + ": block " + std::to_string(b) + " lies beyond the last encounter index");
    const std::vector<EncounterRecord> records = BlockFromJson(j, b, line.where, c);
    // A block of a run of another length (its encounter count differs): kept, not used now.
    if (b >= index_[p].size() || records.size() != BlockEncounters(c, b) * c.avoiders.size()) return;
    if (index_[p][b].offset < 0) index_[p][b] = {line.offset, line.length}, ++journaled_;
  };
  return f;
}

SweepJournal::SweepJournal(const std::string& path, const std::string& sweep_hash,
                           const std::vector<const sampler::CampaignConfig*>& points, bool resume, bool allow_other_build)
    : points_(points), file_(path, Format(sweep_hash), resume, allow_other_build) {
  for (std::size_t p = 0; p < points_.size(); ++p) views_.push_back(std::make_unique<View>(*this, p));
}

}  // namespace saa::runner
