#pragma once

// The campaign journal: a header line naming the campaign, then one line per finished block
// with its records (JSON lines). Appending a block is one write(2) followed by fdatasync, so a
// kill leaves at most a torn last line, which resuming drops.

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reports/campaign.h"

namespace saa::reports {

/// Where the usable blocks of a journal are, found by ScanJournal.
struct JournalIndex {
  struct Line {
    std::int64_t offset = -1;  ///< byte offset of the block's line; -1: not journaled
    std::int64_t length = 0;
  };
  std::vector<Line> blocks;     ///< one per block of this run's range
  std::int64_t good_bytes = 0;  ///< length of the journal up to its last complete line
  bool header_ok = false;       ///< false: empty, or only a torn header (start over)
  std::vector<std::string> warnings;
};

/// The journal's header line for campaign `c` (without the newline).
std::string JournalHeader(const sampler::CampaignConfig& c);

/// Reads the journal open at `fd` (from its start) for campaign `c`, run over `n_blocks`
/// blocks. Every complete line is checked: the header must be this campaign's, every block
/// line a block of it (its encounters and avoiders in order). A last line without its newline
/// (a write cut by a kill) is dropped with a warning; a block journaled by a run of another
/// length (its encounter count differs from this run's) is ignored and run again. Anything
/// else throws engine::InputError "PATH: line N: reason". Memory: one line at a time.
JournalIndex ScanJournal(int fd, const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks);

/// One block as a journal line (without the newline): {"block": B, "records": [...]}. Also how
/// MPI ranks send a finished block to rank 0.
std::string JournalBlockLine(std::uint64_t block, const std::vector<EncounterRecord>& records,
                             const std::vector<std::string>& avoiders);

/// The records of one block line, checked against the campaign (as ScanJournal does).
/// Throws engine::InputError.
std::vector<EncounterRecord> ParseJournalBlock(std::string_view line, std::uint64_t block, const std::string& where,
                                               const sampler::CampaignConfig& c);

/// An open journal. Resuming reads nothing into memory but the index: a block's records are
/// read back from the file when the campaign reduces them.
class Journal {
 public:
  /// Opens `path` for campaign `c` over `n_blocks` blocks. Not resuming: the file must not
  /// exist or be empty (a journal is never overwritten). Resuming: the journal is scanned;
  /// a missing or empty one starts the campaign afresh (with a warning). The journal must be
  /// a regular file. Throws engine::InputError (bad journal) or OutputError (I/O).
  Journal(const std::string& path, const sampler::CampaignConfig& c, std::uint64_t n_blocks, bool resume);
  ~Journal();
  Journal(const Journal&) = delete;
  Journal& operator=(const Journal&) = delete;

  bool Has(std::uint64_t block) const { return index_.blocks[block].offset >= 0; }
  /// The records of a journaled block.
  std::vector<EncounterRecord> Read(std::uint64_t block) const;
  /// Appends a finished block and syncs it to disk. Throws OutputError.
  void Append(std::uint64_t block, const std::vector<EncounterRecord>& records);
  /// What resuming found worth telling (a torn line dropped, a fresh start).
  const std::vector<std::string>& warnings() const { return index_.warnings; }

 private:
  void AppendLine(const std::string& line);

  std::string path_;
  const sampler::CampaignConfig& c_;
  int fd_ = -1;
  JournalIndex index_;
};


/// The estimate journal (saa estimate --journal): a header line naming the estimate (the
/// campaign's model, the avoider, every estimator option), then one line per scored batch,
/// {"first": F, "runs": [...]}, each run as the exact text the estimator parsed it from.
/// Every draw of an estimate is keyed by (seed, run), so resuming re-runs the estimator and
/// reads the batches the journal holds instead of flying them. Appending is one write(2) and
/// fdatasync; a torn last line is dropped with a warning.
class EstimateJournal {
 public:
  /// Checks the text of run `run`, throwing std::exception when it is not that run of this
  /// estimate.
  using RunCheck = std::function<void(const std::string& text, std::uint64_t run)>;
  /// Opens `path` for the estimate whose header is `header` (a JSON object). Not resuming:
  /// the file must not exist or be empty. Resuming: every line is checked (the header must be
  /// this estimate's, the batches contiguous from run 0, every run accepted by `check`); a
  /// missing or empty journal starts afresh with a warning. Throws engine::InputError or
  /// OutputError, before any run.
  EstimateJournal(const std::string& path, const nlohmann::ordered_json& header, bool resume, const RunCheck& check);
  ~EstimateJournal();
  EstimateJournal(const EstimateJournal&) = delete;
  EstimateJournal& operator=(const EstimateJournal&) = delete;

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
  const std::vector<std::string>& warnings() const { return warnings_; }

 private:
  struct Batch {
    std::int64_t offset = 0, length = 0;
    std::uint64_t runs = 0;
  };
  void AppendLine(const std::string& line);

  std::string path_;
  int fd_ = -1;
  std::map<std::uint64_t, Batch> batches_;        // by first run
  std::uint64_t next_run_ = 0, batch_count_ = 0;  // every batch in the file, read or appended
  std::vector<std::string> warnings_;
};

}  // namespace saa::reports
