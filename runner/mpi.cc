#include "runner/mpi.h"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "engine/config.h"
#include "runner/campaign.h"
#include "runner/journal.h"
#include "runner/versions.h"

namespace saa::runner {
namespace {

using Clock = std::chrono::steady_clock;

// Every MPI call goes through its PMPI_ name, the MPI standard's profiling interface, which
// only the MPI library defines. Debian's Ipopt links the sequential MUMPS, whose libraries
// export stub MPI_Init, MPI_Comm_rank, MPI_Finalize and MPI_Wtime for its own use: a call to
// MPI_Comm_rank from saa binds to the stub, which says rank 0 on every rank.

enum Tag : int { kHello = 1, kRequest, kResult, kAssign, kStop, kBye, kRefused, kChunk, kChunkResult, kBatchEnd };

// Polling with a short sleep instead of a blocking receive: Open MPI's blocking calls spin on a
// core, which a 2-core machine needs for flying. The sleep grows from 20 µs to 1 ms while idle.
class Poller {
 public:
  /// True, with the message's envelope in `st`, when one from `source` with `tag` waits;
  /// otherwise sleeps a while and says false.
  bool Probe(int source, int tag, MPI_Status& st) {
    int flag = 0;
    PMPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st);
    if (flag) {
      wait_ = std::chrono::microseconds(20);
      return true;
    }
    std::this_thread::sleep_for(wait_);
    wait_ = std::min(wait_ * 2, std::chrono::microseconds(1000));
    return false;
  }

 private:
  std::chrono::microseconds wait_{20};
};

void SendEmpty(int to, Tag tag) { PMPI_Send(nullptr, 0, MPI_BYTE, to, tag, MPI_COMM_WORLD); }
void SendText(int to, Tag tag, const std::string& text) {
  PMPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD);
}
std::string ReceiveText(const MPI_Status& probed) {
  int n = 0;
  PMPI_Get_count(&probed, MPI_CHAR, &n);
  std::string text(static_cast<std::size_t>(std::max(n, 0)), '\0');
  PMPI_Recv(text.data(), n, MPI_CHAR, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return text;
}
void ReceiveEmpty(const MPI_Status& probed) {
  PMPI_Recv(nullptr, 0, MPI_BYTE, probed.MPI_SOURCE, probed.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

// Strings framed by their lengths, for one message or one broadcast.
std::string Pack(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) {
    const auto n = static_cast<std::uint64_t>(s.size());
    out.append(reinterpret_cast<const char*>(&n), sizeof n).append(s);
  }
  return out;
}
std::vector<std::string> Unpack(const std::string& packed) {
  std::vector<std::string> out;
  for (std::size_t at = 0; at + sizeof(std::uint64_t) <= packed.size();) {
    std::uint64_t n = 0;
    std::memcpy(&n, packed.data() + at, sizeof n);
    at += sizeof n;
    if (n > packed.size() - at) throw std::runtime_error("a truncated batch message");
    out.emplace_back(packed.substr(at, n));
    at += n;
  }
  return out;
}

}  // namespace

MpiSession::MpiSession() {
  int provided = 0;
  PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
  if (provided < MPI_THREAD_SERIALIZED) {
    PMPI_Finalize();
    throw std::runtime_error("the MPI library does not offer MPI_THREAD_SERIALIZED, which rank 0's communication thread needs");
  }
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() {
  if (!abandoned_) PMPI_Finalize();
}

std::string MpiIdentity(const sampler::CampaignConfig& c) {
  nlohmann::ordered_json plugins = nlohmann::ordered_json::array();
  for (const auto& p : PluginsJson(c.avoiders)) {
    plugins.push_back({{"name", p["name"]}, {"sha256", p["sha256"]}});  // the file may lie elsewhere on each node
  }
  return nlohmann::ordered_json{{"tool_version", ToolVersion()},    {"tool_commit", ToolCommit()},
                                {"campaign_hash", CampaignHash(c)}, {"first", c.first},
                                {"encounters", c.encounters},       {"plugins", plugins}}
      .dump();
}

struct MpiExecutor::State {
  State(MpiSession& s, int t, const std::atomic<bool>* stop)
      : session(s),
        threads(std::max(1, t)),
        cancel(stop),
        local(t, stop),
        assigned(static_cast<std::size_t>(s.size())),
        flown(static_cast<std::size_t>(s.size()), 0) {}
  MpiSession& session;
  int threads;
  const std::atomic<bool>* cancel;
  ThreadExecutor local;  // what this rank flies itself
  const sampler::CampaignConfig* c = nullptr;
  BlockSink journal;

  std::mutex m;
  std::condition_variable arrived;
  std::deque<std::uint64_t> queue;                             // not yet assigned, in reduction order
  std::map<std::uint64_t, std::vector<EncounterRecord>> done;  // flown, not yet reduced
  std::vector<std::deque<std::uint64_t>> assigned;             // per rank: blocks it is flying
  std::vector<std::uint64_t> flown;                            // per rank: blocks flown
  std::exception_ptr error;                                    // from the communication thread
  double overhead_s = 0.0;
  std::uint64_t overhead_blocks = 0;

  std::atomic<bool> shutdown{false}, abandon{false};
  bool started = false, finished = false;
  std::thread comm;

  bool cancelled() const { return cancel && cancel->load(std::memory_order_relaxed); }

  // Gives `rank` the next unassigned block, if any (called from the communication thread).
  void Assign(int rank) {
    std::uint64_t b = 0;
    {
      const std::lock_guard<std::mutex> lock(m);
      if (shutdown || queue.empty()) return;  // it waits for stop
      b = queue.front();
      queue.pop_front();
      assigned[static_cast<std::size_t>(rank)].push_back(b);
    }
    PMPI_Send(&b, 1, MPI_UINT64_T, rank, kAssign, MPI_COMM_WORLD);
  }

  // Every MPI call of rank 0 after the hello happens here (MPI_THREAD_SERIALIZED).
  void Communicate() {
    const int workers = session.size() - 1;
    int byes = 0;
    bool stop_sent = false;
    Poller poll;
    for (;;) {
      if (abandon) return;
      if (shutdown && !stop_sent) {
        for (int r = 1; r <= workers; ++r) SendEmpty(r, kStop);
        stop_sent = true;
      }
      if (stop_sent && byes == workers) return;
      MPI_Status st;
      if (!poll.Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, st)) {
        continue;
      }
      const int from = st.MPI_SOURCE;
      if (st.MPI_TAG == kResult) {
        const auto start = Clock::now();
        const std::string line = ReceiveText(st);
        std::uint64_t b = 0;
        {
          const std::lock_guard<std::mutex> lock(m);
          std::deque<std::uint64_t>& mine = assigned[static_cast<std::size_t>(from)];
          if (mine.empty()) {
            error = std::make_exception_ptr(
                std::runtime_error("MPI rank " + std::to_string(from) + " sent a block it was not given"));
            arrived.notify_all();
            continue;
          }
          b = mine.front();
          mine.pop_front();
        }
        try {
          std::vector<EncounterRecord> records =
              ParseJournalBlock(line, b, "MPI rank " + std::to_string(from) + ": block " + std::to_string(b), *c);
          journal(b, records);
          const std::lock_guard<std::mutex> lock(m);
          done[b] = std::move(records);
          ++flown[static_cast<std::size_t>(from)];
        } catch (...) {
          const std::lock_guard<std::mutex> lock(m);
          error = std::current_exception();
        }
        arrived.notify_all();
        Assign(from);
        const std::lock_guard<std::mutex> lock(m);
        overhead_s += std::chrono::duration<double>(Clock::now() - start).count();
        ++overhead_blocks;
      } else if (st.MPI_TAG == kRequest) {
        ReceiveEmpty(st);
        Assign(from);
      } else if (st.MPI_TAG == kBye) {
        ReceiveEmpty(st);
        ++byes;
      } else {
        (void)ReceiveText(st);  // nothing else is sent to rank 0 after the hello
      }
    }
  }
};

MpiExecutor::MpiExecutor(MpiSession& session, int threads, const std::atomic<bool>* cancel)
    : s_(std::make_unique<State>(session, threads, cancel)) {}

MpiExecutor::~MpiExecutor() {
  if (s_->started && !s_->finished) {
    // A failure on rank 0: the workers still wait for work. Leave them to mpirun, which ends
    // the job when rank 0 exits non-zero; finalizing now could wait for them forever.
    s_->abandon = true;
    if (s_->comm.joinable()) s_->comm.join();
    s_->session.Abandon();
  }
}

void MpiExecutor::Greet(const sampler::CampaignConfig& c) {
  MpiSession& session = s_->session;
  s_->c = &c;
  // Every worker says who it is before any work: the same tool, campaign and plugins.
  const std::string mine = MpiIdentity(c);
  std::vector<std::string> refusals;
  Poller poll;
  for (int seen = 0; seen < session.size() - 1;) {
    MPI_Status st;
    if (!poll.Probe(MPI_ANY_SOURCE, kHello, st)) {
      if (s_->cancelled()) break;
      continue;
    }
    const std::string theirs = ReceiveText(st);
    ++seen;
    if (theirs != mine) {
      refusals.push_back("MPI rank " + std::to_string(st.MPI_SOURCE) + " flies another campaign or another saa: " + theirs +
                         "; rank 0: " + mine);
    }
  }
  if (!refusals.empty()) {
    for (int r = 1; r < session.size(); ++r) SendText(r, kRefused, refusals.front());
    session.Abandon();
    throw engine::InputError(refusals.front() + " (every rank must run the same command with the same files)");
  }
}

void MpiExecutor::Start(const sampler::CampaignConfig& c, const std::vector<std::uint64_t>& blocks, BlockSink journal) {
  // One executor flies campaigns one after another (a sweep's points): each starts afresh,
  // after the last one's Finish has stopped the workers (and they have greeted again).
  if (s_->started && !s_->finished) throw std::logic_error("MpiExecutor::Start before the last campaign's Finish");
  s_->shutdown = false, s_->abandon = false, s_->finished = false;
  s_->error = nullptr;
  s_->done.clear();
  for (auto& a : s_->assigned) a.clear();
  s_->c = &c;
  s_->queue.assign(blocks.begin(), blocks.end());
  s_->journal = std::move(journal);
  s_->started = true;
  s_->comm = std::thread([state = s_.get()] { state->Communicate(); });
}

bool MpiExecutor::Next(std::uint64_t block, std::vector<EncounterRecord>& records) {
  State& s = *s_;
  std::unique_lock<std::mutex> lock(s.m);
  for (;;) {
    if (s.error) std::rethrow_exception(s.error);
    if (const auto it = s.done.find(block); it != s.done.end()) {
      records = std::move(it->second);
      s.done.erase(it);
      return true;
    }
    if (s.cancelled()) return false;
    if (!s.queue.empty()) {
      // Fly the earliest unassigned block here: `block` itself, or, while a worker flies it, one
      // further on.
      const std::uint64_t mine = s.queue.front();
      s.queue.pop_front();
      lock.unlock();
      std::vector<EncounterRecord> flown;
      if (!s.local.Fly(BlockBatch(*s.c, mine), flown)) return false;
      s.journal(mine, flown);
      lock.lock();
      s.done[mine] = std::move(flown);
      ++s.flown[0];
      continue;
    }
    s.arrived.wait_for(lock, std::chrono::milliseconds(20));
  }
}

std::string MpiExecutor::Describe() const { return std::to_string(s_->session.size()) + " MPI rank(s)"; }

int MpiExecutor::threads() const { return s_->threads; }

std::vector<std::uint64_t> MpiExecutor::Finish(bool cancelled) {
  if (cancelled) {
    s_->abandon = true;  // ranks may be gone: neither stop them nor wait (mpirun ends the job)
  } else {
    s_->shutdown = true;
  }
  if (s_->comm.joinable()) s_->comm.join();
  if (cancelled) s_->session.Abandon();
  s_->finished = !cancelled;
  return s_->flown;
}

double MpiExecutor::overhead_per_block_us() const {
  return s_->overhead_blocks ? 1e6 * s_->overhead_s / static_cast<double>(s_->overhead_blocks) : 0.0;
}

namespace {

// Runs [lo, hi) of a batch on this rank's threads, as wire texts.
std::vector<std::string> FlyChunk(ThreadExecutor& local, const Batch& batch, std::uint64_t lo, std::uint64_t hi) {
  std::vector<EncounterRecord> records;
  local.Fly(Slice(batch, lo, hi), records);  // no cancel: every rank must take the same steps
  std::vector<std::string> out;
  out.reserve(records.size());
  for (const EncounterRecord& r : records) out.push_back(RecordToWire(r));
  return out;
}

}  // namespace

namespace {

// Rank 0's part of a batch: chunks out to whichever worker asks, chunks flown here too, every
// result into `wire`, and the end of the batch to each worker that asks when none is left.
void CoordinateBatch(MpiSession& session, ThreadExecutor& local, const Batch& batch, std::uint64_t chunk,
                     std::vector<std::string>& wire) {
  const std::uint64_t n = batch.size;
  const int workers = session.size() - 1;
  std::mutex m;
  std::condition_variable arrived;
  std::uint64_t next = 0, done = 0;
  if (batch.known) {  // nothing to fly: each worker is told the batch ended
    for (std::uint64_t i = 0; i < n; ++i) wire[i] = RecordToWire((*batch.known)[i]);
    next = n, done = n;
  }
  const auto take = [&](std::uint64_t& lo, std::uint64_t& hi) {
    const std::lock_guard<std::mutex> lock(m);
    if (next >= n) return false;
    lo = next, hi = std::min(n, next + chunk), next = hi;
    return true;
  };
  // The communication thread: chunks out, results in, and the end of the batch to each worker
  // that asks when none is left.
  std::exception_ptr error;
  std::thread comm([&] {
    int ended = 0;
    Poller poll;
    try {
      while (ended < workers) {
        MPI_Status st;
        if (!poll.Probe(MPI_ANY_SOURCE, MPI_ANY_TAG, st)) {
          continue;
        }
        if (st.MPI_TAG == kChunkResult) {
          const std::vector<std::string> parts = Unpack(ReceiveText(st));
          const std::uint64_t lo = std::stoull(parts.at(0));
          if (lo >= n || parts.size() - 1 > n - lo) throw std::runtime_error("a batch result out of range");
          const std::lock_guard<std::mutex> lock(m);
          for (std::size_t i = 1; i < parts.size(); ++i) wire[lo + i - 1] = parts[i];
          done += parts.size() - 1;
          arrived.notify_all();
        } else if (st.MPI_TAG == kRequest) {
          ReceiveEmpty(st);
        } else {
          (void)ReceiveText(st);
          continue;
        }
        std::uint64_t lo = 0, hi = 0;
        if (take(lo, hi)) {
          const std::uint64_t range[2] = {lo, hi};
          PMPI_Send(range, 2, MPI_UINT64_T, st.MPI_SOURCE, kChunk, MPI_COMM_WORLD);
        } else {
          SendEmpty(st.MPI_SOURCE, kBatchEnd);
          ++ended;
        }
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(m);
      error = std::current_exception();
      arrived.notify_all();
    }
  });
  for (std::uint64_t lo = 0, hi = 0; take(lo, hi);) {
    std::vector<std::string> mine = FlyChunk(local, batch, lo, hi);
    const std::lock_guard<std::mutex> lock(m);
    for (std::uint64_t i = lo; i < hi; ++i) wire[i] = std::move(mine[i - lo]);
    done += hi - lo;
  }
  {
    std::unique_lock<std::mutex> lock(m);
    arrived.wait(lock, [&] { return done == n || error; });
  }
  comm.join();
  if (error) {
    session.Abandon();
    std::rethrow_exception(error);
  }
}

// A worker's part of a batch: flies the chunks rank 0 hands out until it says the batch ended.
void ServeBatch(ThreadExecutor& local, const Batch& batch) {
  SendEmpty(0, kRequest);
  Poller poll;
  for (;;) {
    MPI_Status st;
    if (!poll.Probe(0, MPI_ANY_TAG, st)) {
      continue;
    }
    if (st.MPI_TAG == kBatchEnd) {
      ReceiveEmpty(st);
      break;
    }
    std::uint64_t range[2] = {0, 0};
    PMPI_Recv(range, 2, MPI_UINT64_T, 0, kChunk, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    std::vector<std::string> parts = FlyChunk(local, batch, range[0], range[1]);
    parts.insert(parts.begin(), std::to_string(range[0]));
    SendText(0, kChunkResult, Pack(parts));
  }
}

// Every rank gets every record: rank 0's broadcast of `wire`, its size first.
void BroadcastWire(MpiSession& session, std::uint64_t n, std::vector<std::string>& wire) {
  std::string all = session.rank() == 0 ? Pack(wire) : std::string();
  std::uint64_t size = all.size();
  PMPI_Bcast(&size, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  all.resize(size);
  // MPI counts are ints: broadcast in pieces of at most 1 GiB.
  for (std::uint64_t at = 0; at < size; at += std::uint64_t{1} << 30) {
    const auto piece = static_cast<int>(std::min<std::uint64_t>(size - at, std::uint64_t{1} << 30));
    PMPI_Bcast(all.data() + at, piece, MPI_CHAR, 0, MPI_COMM_WORLD);
  }
  if (session.rank() != 0) {
    wire = Unpack(all);
    if (wire.size() != n) throw std::runtime_error("rank 0 broadcast a batch of another size");
  }
}

}  // namespace

bool MpiExecutor::Fly(const Batch& batch, std::vector<EncounterRecord>& records) {
  MpiSession& session = s_->session;
  const std::uint64_t n = batch.size;
  ThreadExecutor local(s_->threads);
  records.assign(n, EncounterRecord{});
  if (n == 0) return true;
  if (session.rank() == 0 && batch.known && batch.known->size() != n)
    throw std::logic_error("MpiExecutor::Fly: known records of another size");
  if (session.size() == 1) return local.Fly(batch, records);
  // Chunks small enough to balance (about 8 per rank), large enough to keep every thread busy.
  const std::uint64_t chunk = std::max<std::uint64_t>(
      1,
      std::min<std::uint64_t>(4 * static_cast<std::uint64_t>(s_->threads), n / (8 * static_cast<std::uint64_t>(session.size()))));
  std::vector<std::string> wire(n);
  if (session.rank() == 0) {
    CoordinateBatch(session, local, batch, chunk, wire);
  } else {
    ServeBatch(local, batch);
  }
  BroadcastWire(session, n, wire);
  for (std::uint64_t i = 0; i < n; ++i) records[i] = RecordFromWire(wire[i]);
  return true;
}

int MpiExecutor::Serve(const sampler::CampaignConfig& c) {
  MpiSession& session = s_->session;
  SendText(0, kHello, MpiIdentity(c));
  SendEmpty(0, kRequest);
  Poller poll;
  std::vector<EncounterRecord> records;
  for (;;) {
    if (s_->cancelled()) {
      session.Abandon();
      return -1;
    }
    MPI_Status st;
    if (!poll.Probe(0, MPI_ANY_TAG, st)) {
      continue;
    }
    if (st.MPI_TAG == kAssign) {
      std::uint64_t b = 0;
      PMPI_Recv(&b, 1, MPI_UINT64_T, 0, kAssign, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (!s_->local.Fly(BlockBatch(c, b), records)) {
        session.Abandon();
        return -1;
      }
      SendText(0, kResult, JournalBlockLine(b, records, c.avoiders));
    } else if (st.MPI_TAG == kStop) {
      ReceiveEmpty(st);
      SendEmpty(0, kBye);
      return 0;
    } else {
      const std::string why = ReceiveText(st);
      if (st.MPI_TAG == kRefused) {
        std::fprintf(stderr, "saa: error (MPI rank %d): %s\n", session.rank(), why.c_str());
        session.Abandon();
        return 2;
      }
    }
  }
}

}  // namespace saa::runner
