#pragma once

// Journals: what a long run has finished, kept so that an interrupted run resumes without
// losing or repeating work. One file format serves campaigns and estimates: a header line that
// names the run, then one JSON line per finished unit (a campaign's block, an estimate's batch).
// Appending a unit is one write(2) followed by fdatasync, so a kill leaves at most a torn last
// line, which resuming drops with a warning. The header names the build of saa that began the
// journal, and a run of another build that resumes it (only with allow_other_build) first
// appends {"resumed_by": {"tool_version", "tool_commit"}}: a journal knows every build whose
// results it holds. JournalFile does the file's part for both kinds; CampaignJournal and
// EstimateJournal say what their lines hold.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runner/record.h"
#include "runner/versions.h"
#include "sampler/sampler.h"

namespace saa::runner {

/// What a scan of a journal found: how much of it is good, and what is worth telling.
struct JournalScan {
  bool header_ok = false;       ///< false: empty, or only a torn header (start over)
  std::int64_t good_bytes = 0;  ///< length of the journal up to its last complete line
  std::vector<std::string> warnings;
  /// The builds whose results the journal holds: its header's, then each resuming build's, each
  /// once, in the order they came.
  std::vector<Build> builds;
  Build last_build;  ///< the build whose lines come last: the header's, or the last resumed_by's
};

/// One line of a journal after its header, parsed, with where it lies.
struct JournalLine {
  nlohmann::json value;
  std::int64_t offset = 0, length = 0;  ///< bytes of the line, without its newline
  std::string where;                    ///< "PATH: line N", for messages
};

/// What a journal of one kind checks. `kind` names it in messages ("campaign", "estimate"),
/// `unit` its lines ("block", "batch"). `check_header` returns "" for this run's header, else
/// why not (the whole message after "PATH: "); it compares everything but the build
/// (tool_version, tool_commit), which the file's part checks. `entry` checks and indexes one
/// line, throwing engine::InputError when it does not belong.
struct JournalFormat {
  std::string kind, unit;
  std::string header;  ///< this run's header line, without the newline
  std::function<std::string(const nlohmann::json& header)> check_header;
  std::function<void(const JournalLine& line)> entry;
};

/// Reads the journal open at `fd` from its start: the header, then every complete line (the
/// resumed_by lines are the file's own; every other goes to format.entry). A last line without
/// its newline (a write cut by a kill) is dropped with a warning; a torn header that is a prefix
/// of this run's starts afresh with a warning. Anything else that is wrong throws
/// engine::InputError "PATH: …". Memory: one line at a time.
JournalScan ScanJournalFile(int fd, const std::string& path, const JournalFormat& format);


/// An open journal: opened for appending, scanned when resuming, its torn tail dropped, and
/// its header written when it had none. Not resuming, the file must not exist or be empty (a
/// journal is never overwritten); resuming, a missing or empty one starts afresh (with a
/// warning). The journal must be a regular file. A journal that holds another build's results
/// is refused naming both builds, unless `allow_other_build`: then this build is recorded in it
/// (a resumed_by line) and mixed_builds() names every build. Throws engine::InputError (bad
/// journal, or another build's) or OutputError (I/O).
class JournalFile {
 public:
  JournalFile(const std::string& path, const JournalFormat& format, bool resume, bool allow_other_build = false);
  ~JournalFile();
  JournalFile(const JournalFile&) = delete;
  JournalFile& operator=(const JournalFile&) = delete;

  /// Bytes [offset, offset + length) of the journal: a line it indexed. Throws OutputError.
  std::string ReadLine(std::int64_t offset, std::int64_t length, const std::string& what) const;
  /// Appends one line and syncs it to disk. Throws OutputError.
  void Append(const std::string& line);
  const std::vector<std::string>& warnings() const { return warnings_; }
  const std::string& path() const { return path_; }
  /// Every build whose results the run that resumed this journal holds, this one last; empty
  /// when they are all this build's.
  const std::vector<Build>& mixed_builds() const { return mixed_builds_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<std::string> warnings_;
  std::vector<Build> mixed_builds_;
};

/// The campaign journal's header line for campaign `c` (without the newline).
std::string JournalHeader(const sampler::CampaignConfig& c);

/// One block as a journal line (without the newline): {"block": B, "records": [...]}.
std::string JournalBlockLine(std::uint64_t block, const std::vector<EncounterRecord>& records,
                             const std::vector<std::string>& avoiders);

/// The records of one block line, checked against the campaign (its encounters and avoiders
/// in order). Throws engine::InputError.
std::vector<EncounterRecord> ParseJournalBlock(std::string_view line, std::uint64_t block, const std::string& where,
                                               const sampler::CampaignConfig& c);

/// Where the usable blocks of a campaign journal are.
struct JournalIndex : JournalScan {
  struct Line {
    std::int64_t offset = -1;  ///< byte offset of the block's line; -1: not journaled
    std::int64_t length = 0;
  };
  std::vector<Line> blocks;  ///< one per block of this run's range
};

/// Scans the campaign journal open at `fd` for campaign `c`, run over `n_blocks` blocks: the
/// header must be this campaign's (of any build: JournalScan::builds names them), every block
/// line a block of it. A block journaled by a run of another length (its encounter count
/// differs from this run's) is ignored and run again.
JournalIndex ScanJournal(int fd, const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks);

/// Where a campaign's finished blocks are kept: a campaign's journal, or one point's part of a
/// sweep's journal.
class BlockJournal {
 public:
  virtual ~BlockJournal() = default;
  virtual bool Has(std::uint64_t block) const = 0;
  /// The records of a journaled block.
  virtual std::vector<EncounterRecord> Read(std::uint64_t block) const = 0;
  /// Appends a finished block and syncs it to disk. Throws OutputError.
  virtual void Append(std::uint64_t block, const std::vector<EncounterRecord>& records) = 0;
};

/// A campaign's journal. Resuming reads nothing into memory but the index: a block's records
/// are read back from the file when the campaign reduces them.
class CampaignJournal final : public BlockJournal {
 public:
  CampaignJournal(const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks, bool resume,
                  bool allow_other_build = false);

  bool Has(std::uint64_t block) const override { return index_.blocks[block].offset >= 0; }
  std::vector<EncounterRecord> Read(std::uint64_t block) const override;
  void Append(std::uint64_t block, const std::vector<EncounterRecord>& records) override;
  /// What resuming found worth telling (a torn line dropped, a fresh start).
  const std::vector<std::string>& warnings() const { return file_.warnings(); }
  const std::vector<Build>& mixed_builds() const { return file_.mixed_builds(); }

 private:
  JournalFormat Format(std::uint64_t n_blocks);

  const sampler::CampaignConfig& c_;
  JournalIndex index_;
  JournalFile file_;
};

/// A sweep's journal (saa sweep --journal): the header names the sweep (its hash, its points,
/// their encounters' first index and block size, the plugins), then one line per finished
/// block of any point, {"point": P, "block": B, "records": [...]}, in the order they finished.
/// Each point's part is a BlockJournal of its own, so every point flies as a campaign does.
class SweepJournal {
 public:
  /// `points`: every point's campaign, in order (they outlive the journal).
  SweepJournal(const std::string& path, const std::string& sweep_hash, const std::vector<const sampler::CampaignConfig*>& points,
               bool resume, bool allow_other_build = false);
  ~SweepJournal();
  SweepJournal(const SweepJournal&) = delete;
  SweepJournal& operator=(const SweepJournal&) = delete;
  BlockJournal& Point(std::size_t i);
  std::uint64_t journaled_blocks() const { return journaled_; }
  const std::vector<std::string>& warnings() const { return file_.warnings(); }
  const std::vector<Build>& mixed_builds() const { return file_.mixed_builds(); }

 private:
  class View;
  JournalFormat Format(const std::string& sweep_hash);
  std::string Header(const std::string& sweep_hash) const;

  std::vector<const sampler::CampaignConfig*> points_;
  std::vector<std::vector<JournalIndex::Line>> index_;  // per point, per block
  std::uint64_t journaled_ = 0;
  JournalFile file_;
  std::vector<std::unique_ptr<View>> views_;
};

/// An estimate's journal (saa estimate --journal): the header names the estimate (the
/// campaign's model, the avoider, every estimator option), then one line per scored batch,
/// {"first": F, "runs": [...]}, each run as the exact text the estimator parsed it from.
/// Every draw of an estimate is keyed by (seed, run), so resuming re-runs the estimator and
/// reads the batches the journal holds instead of flying them.
class EstimateJournal {
 public:
  /// Checks the text of run `run`, throwing std::exception when it is not that run of this
  /// estimate.
  using RunCheck = std::function<void(const std::string& text, std::uint64_t run)>;
  /// Opens `path` for the estimate whose header is `header` (a JSON object). Resuming, every
  /// line is checked (the header must be this estimate's, the batches contiguous from run 0,
  /// every run accepted by `check`), before any run.
  EstimateJournal(const std::string& path, const nlohmann::ordered_json& header, bool resume, const RunCheck& check,
                  bool allow_other_build = false);

  /// The journaled batch of runs first … first + n − 1, read back into `texts`; false when the
  /// journal has no batch starting at `first`. Throws engine::InputError when it holds one of
  /// another size (the estimator asked for other runs: the journal is not this estimate's).
  bool Read(std::uint64_t first, std::uint64_t n, std::vector<std::string>& texts) const;
  /// Appends a scored batch and syncs it to disk. Throws OutputError.
  void Append(std::uint64_t first, const std::vector<std::string>& texts);
  /// The number of runs in the journaled batch that starts at run `first` (0: none does).
  std::uint64_t BatchSize(std::uint64_t first) const {
    const auto it = batches_.find(first);
    return it == batches_.end() ? 0 : it->second.runs;
  }
  std::uint64_t journaled_runs() const { return next_run_; }
  std::uint64_t journaled_batches() const { return batch_count_; }
  const std::vector<std::string>& warnings() const { return file_.warnings(); }
  const std::vector<Build>& mixed_builds() const { return file_.mixed_builds(); }

 private:
  struct Batch {
    std::int64_t offset = 0, length = 0;
    std::uint64_t runs = 0;
  };
  JournalFormat Format(const nlohmann::ordered_json& header, const RunCheck& check);

  std::map<std::uint64_t, Batch> batches_;        // by first run
  std::uint64_t next_run_ = 0, batch_count_ = 0;  // every batch in the file, read or appended
  JournalFile file_;
};

}  // namespace saa::runner
