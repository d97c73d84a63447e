#include "plugin/mpi_match.h"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#ifdef CGMATCH_WITH_MPI
#include <mpi.h>
#endif

#include "db_io/pair_order.h"
#include "plugin/network_match_source.h"

namespace cgmatch {

bool LaunchedByMpiLauncher() {
  // One process under a launcher (`srun` with PMIx on every task, `mpirun -np 1`) is a plain
  // job: `--shard` under a Slurm array must still work.
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"}) {
    if (const char* size = std::getenv(name)) return std::atoi(size) > 1;
  }
  if (!std::getenv("PMIX_RANK")) return false;
  for (const char* name : {"SLURM_STEP_NUM_TASKS", "SLURM_NTASKS"}) {
    if (const char* size = std::getenv(name)) return std::atoi(size) > 1;
  }
  return true;  // PMIx without a size: ask MPI.
}

int LauncherRank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"}) {
    if (const char* value = std::getenv(name)) return std::atoi(value);
  }
  return 0;
}

#ifndef CGMATCH_WITH_MPI

bool BuiltWithMpi() { return false; }
MpiRanks::MpiRanks() {
  throw std::runtime_error("started by an MPI launcher, but this cgmatch was built without MPI (CGMATCH_WITH_MPI=OFF): "
                           "every process would write the database");
}
MpiRanks::~MpiRanks() = default;
RankMatchResult MatchImagesOnRanks(const MpiRanks&, const std::function<MatchImagesOptions()>&, const StepCallbacks&) {
  throw std::logic_error("MatchImagesOnRanks without MPI");
}

#else

bool BuiltWithMpi() { return true; }

namespace {

constexpr int kArrivalTag = 1;

// The job's first line: a libtorch error carries its C++ stack trace after it.
std::string FirstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

// Another rank cannot be sent an exception; the job ends on every rank with this line.
[[noreturn]] void AbortRanks(const std::string& message) {
  std::fprintf(stderr, "cgmatch: error: %s\n", FirstLine(message).c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::abort();
}

// MPI_Wait spins on a core; a rank waiting for rank 0 (to start the job, or to take a pair)
// should leave the core to the ranks that work, rank 0 among them when they share a machine.
void WaitIdly(MPI_Request* request) {
  for (int done = 0;;) {
    MPI_Test(request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

// Rank 0 starts (or stops) the job for every rank: a status and the pending pairs' size,
// then the pairs. Non-blocking on every rank (MPI pairs non-blocking collectives only with
// each other), so that the others wait idly while rank 0 reads the images.
void BroadcastIdly(void* data, int count, MPI_Datatype type) {
  MPI_Request request;
  MPI_Ibcast(data, count, type, 0, MPI_COMM_WORLD, &request);
  WaitIdly(&request);
}

int MessageSize(size_t bytes) {
  if (bytes > static_cast<size_t>(std::numeric_limits<int>::max())) {
    throw std::runtime_error("an MPI message of " + std::to_string(bytes) + " bytes is over MPI's 2 GiB count");
  }
  return static_cast<int>(bytes);
}

// The pending pairs as rank 0 broadcasts them: index, name0 '\0', name1 '\0' each.
std::vector<char> EncodePending(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) {
  std::vector<char> bytes;
  for (size_t index : pending) {
    const uint64_t i = index;
    bytes.insert(bytes.end(), reinterpret_cast<const char*>(&i), reinterpret_cast<const char*>(&i) + sizeof(i));
    for (const std::string* name : {&pairs[index].name0, &pairs[index].name1}) {
      bytes.insert(bytes.end(), name->begin(), name->end());
      bytes.push_back('\0');
    }
  }
  return bytes;
}

struct IndexedPair {
  size_t index;
  ImagePair pair;
};

std::vector<IndexedPair> DecodePending(const std::vector<char>& bytes) {
  std::vector<IndexedPair> pending;
  size_t at = 0;
  while (at < bytes.size()) {
    uint64_t i;
    std::memcpy(&i, bytes.data() + at, sizeof(i));
    at += sizeof(i);
    IndexedPair p{static_cast<size_t>(i), {}};
    p.pair.name0 = bytes.data() + at;
    at += p.pair.name0.size() + 1;
    p.pair.name1 = bytes.data() + at;
    at += p.pair.name1.size() + 1;
    pending.push_back(std::move(p));
  }
  return pending;
}

// One pair's arrival as a worker sends it: index, a failure flag, then the raw matches or the
// failure's text.
std::vector<char> EncodeArrival(const MatchStream::Arrival& arrival) {
  const uint64_t index = arrival.pair;
  std::vector<char> bytes(sizeof(index) + 1);
  std::memcpy(bytes.data(), &index, sizeof(index));
  bytes[sizeof(index)] = arrival.failure ? 1 : 0;
  if (arrival.failure) {
    bytes.insert(bytes.end(), arrival.failure->begin(), arrival.failure->end());
  } else {
    const char* data = reinterpret_cast<const char*>(arrival.matches.data());
    bytes.insert(bytes.end(), data, data + arrival.matches.size() * sizeof(RawMatch));
  }
  return bytes;
}

MatchStream::Arrival DecodeArrival(const std::vector<char>& bytes) {
  if (bytes.size() < sizeof(uint64_t) + 1) throw std::runtime_error("a malformed message from another rank");
  MatchStream::Arrival arrival;
  uint64_t index;
  std::memcpy(&index, bytes.data(), sizeof(index));
  arrival.pair = static_cast<size_t>(index);
  const char* body = bytes.data() + sizeof(index) + 1;
  const size_t size = bytes.size() - sizeof(index) - 1;
  if (bytes[sizeof(index)]) {
    arrival.failure = std::string(body, size);
  } else {
    arrival.matches.resize(size / sizeof(RawMatch));
    if (size) std::memcpy(arrival.matches.data(), body, size);
  }
  return arrival;
}

MatchStream::Arrival MatchOne(MatchSource& source, size_t index, const ImagePair& pair) {
  MatchStream::Arrival arrival;
  arrival.pair = index;
  try {
    arrival.matches = source.Load(pair);
  } catch (const PairSourceError& e) {
    arrival.failure = e.what();  // The job reports it, or skips the pair, as a single process does.
  }
  return arrival;
}

// A rank's run of pairs matched in a thread of its own, one matched pair waiting at most. The
// network makes no MPI calls; the rank's main thread takes the pairs and keeps MPI going
// meanwhile (a large message over TCP moves only while its sender calls MPI).
class BackgroundMatcher {
 public:
  BackgroundMatcher(MatchSource& source, std::vector<IndexedPair> run)
      : source_(source), thread_([this, run = std::move(run)] { MatchRun(run); }) {}
  ~BackgroundMatcher() {  // After the pair being matched.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  BackgroundMatcher(const BackgroundMatcher&) = delete;
  BackgroundMatcher& operator=(const BackgroundMatcher&) = delete;

  // The next matched pair if one is ready; the thread's error (not a pair's) if it failed.
  std::optional<MatchStream::Arrival> TryTake() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_) std::rethrow_exception(error_);
    if (!ready_) return std::nullopt;
    std::optional<MatchStream::Arrival> arrival = std::move(ready_);
    ready_.reset();
    ++num_taken_;
    changed_.notify_all();
    return arrival;
  }
  // Until a pair is ready, or a millisecond.
  void WaitBriefly() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, std::chrono::milliseconds(1), [&] { return ready_ || error_; });
  }
  size_t num_taken() {
    std::lock_guard<std::mutex> lock(mutex_);
    return num_taken_;
  }

 private:
  void MatchRun(const std::vector<IndexedPair>& run) {
    try {
      for (const IndexedPair& p : run) {
        MatchStream::Arrival arrival = MatchOne(source_, p.index, p.pair);
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return !ready_ || stop_; });
        if (stop_) return;
        ready_ = std::move(arrival);
        changed_.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      changed_.notify_all();
    }
  }

  MatchSource& source_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<MatchStream::Arrival> ready_;
  std::exception_ptr error_;
  bool stop_ = false;
  size_t num_taken_ = 0;
  std::thread thread_;  // Last: it starts once the members it uses exist.
};

// Rank 0's side: broadcasts the pending pairs, matches its own run in the background and
// hands the job the pairs as they come, its own or received from the other ranks.
class RankZeroStream : public MatchStream {
 public:
  RankZeroStream(const MpiRanks& ranks, MatchSource& source, bool* begun)
      : ranks_(ranks), source_(source), begun_(begun) {}

  void Begin(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) override {
    // Everything that can fail before the header goes out: until then the others stop cleanly.
    const std::vector<char> bytes = EncodePending(pairs, pending);
    const int size = MessageSize(bytes.size());
    int64_t header[2] = {1, static_cast<int64_t>(bytes.size())};
    *begun_ = true;
    BroadcastIdly(header, 2, MPI_INT64_T);
    BroadcastIdly(const_cast<char*>(bytes.data()), size, MPI_BYTE);
    const auto [first, last] = ShardRange(pending.size(), {1, ranks_.size()});
    remote_left_ = pending.size() - (last - first);
    std::vector<IndexedPair> own;
    for (size_t k = first; k < last; ++k) own.push_back({pending[k], pairs[pending[k]]});
    own_ = std::make_unique<BackgroundMatcher>(source_, std::move(own));
  }

  // The sources in turn when several have a pair ready — rank 0's own run, then the others
  // one after another — so that every rank's run advances at the same pace: a run held back
  // keeps the pairs of its images staged, and MPI alone serves the lowest rank first.
  Arrival Next() override {
    for (;;) {
      if (!others_first_) {
        if (auto arrival = own_->TryTake()) {
          others_first_ = true;
          return std::move(*arrival);
        }
      }
      if (remote_left_ > 0) {
        if (auto arrival = TryReceive()) {
          others_first_ = false;
          return std::move(*arrival);
        }
      }
      if (others_first_) {
        if (auto arrival = own_->TryTake()) return std::move(*arrival);
      }
      own_->WaitBriefly();
    }
  }

  size_t num_matched() const { return own_ ? own_->num_taken() : 0; }

 private:
  std::optional<Arrival> TryReceive() {
    const int others = ranks_.size() - 1;
    for (int k = 0; k < others; ++k) {
      const int source = 1 + (next_source_ + k) % others;
      int flag = 0;
      MPI_Status status;
      MPI_Iprobe(source, kArrivalTag, MPI_COMM_WORLD, &flag, &status);
      if (!flag) continue;
      int count = 0;
      MPI_Get_count(&status, MPI_BYTE, &count);
      std::vector<char> bytes(static_cast<size_t>(count));
      MPI_Recv(bytes.data(), count, MPI_BYTE, source, kArrivalTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      --remote_left_;
      next_source_ = source % others;  // The rank after it is asked first next time.
      return DecodeArrival(bytes);
    }
    return std::nullopt;
  }

  const MpiRanks& ranks_;
  MatchSource& source_;
  bool* begun_;
  size_t remote_left_ = 0;
  bool others_first_ = false;
  int next_source_ = 0;  // Index of the rank (1-based rank - 1) to ask first.
  std::unique_ptr<BackgroundMatcher> own_;
};

// This rank's raw matches: the network, or the source the options give (a benchmark's stand-in).
class RankSource {
 public:
  RankSource(const MatchImagesOptions& options, const StepCallbacks& callbacks) : given_(options.matches) {
    if (given_) return;
    matcher_ = std::make_unique<Matcher>(WithShippedWeights(options.matcher, callbacks));
    network_ = std::make_unique<NetworkMatchSource>(*matcher_, options.image_path, options.cache_bytes);
  }
  MatchSource& get() const { return given_ ? *given_ : *network_; }
  std::string Describe() const { return matcher_ ? matcher_->Describe() : std::string(); }
  size_t num_backbone_runs() const { return network_ ? network_->num_extracted() : 0; }

 private:
  MatchSource* given_;
  std::unique_ptr<Matcher> matcher_;
  std::unique_ptr<NetworkMatchSource> network_;
};

size_t SumOverRanks(size_t value) {
  uint64_t mine = value, total = 0;
  MPI_Request request;  // A rank done early waits here for rank 0's last pairs: idly.
  MPI_Ireduce(&mine, &total, 1, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD, &request);
  WaitIdly(&request);
  return static_cast<size_t>(total);
}

RankMatchResult RunRankZero(const MpiRanks& ranks, const std::function<MatchImagesOptions()>& make_options,
                            const StepCallbacks& callbacks) {
  RankMatchResult result;
  bool begun = false;
  try {
    MatchImagesOptions options = make_options();
    if (options.stream) throw std::invalid_argument("MatchImagesOnRanks makes the stream itself");
    const RankSource source(options, callbacks);
    {
      RankZeroStream stream(ranks, source.get(), &begun);
      options.stream = &stream;
      options.matches = nullptr;
      result.job = MatchImagesIntoDatabase(options, callbacks);
      result.num_pairs_matched = stream.num_matched();
    }
    result.job.matcher = source.Describe();
    result.num_backbone_runs = source.num_backbone_runs();
  } catch (...) {
    if (begun) {
      try {
        throw;
      } catch (const std::exception& e) {
        AbortRanks(e.what());
      } catch (...) {
        AbortRanks("unknown error");
      }
    }
    int64_t header[2] = {0, 0};  // Stopped before matching: the others return quietly.
    BroadcastIdly(header, 2, MPI_INT64_T);
    throw;
  }
  if (!begun) {  // The job never asked for pairs: the others have none to match.
    int64_t header[2] = {1, 0};
    BroadcastIdly(header, 2, MPI_INT64_T);
    BroadcastIdly(nullptr, 0, MPI_BYTE);
  }
  result.job.num_backbone_runs = SumOverRanks(result.num_backbone_runs);
  return result;
}

// A worker: its run of the pending pairs matched in the background, each sent to rank 0 as
// soon as rank 0 has taken the previous one (a pair in flight, one ready, one being matched).
RankMatchResult RunWorker(const MpiRanks& ranks, const std::function<MatchImagesOptions()>& make_options,
                          const StepCallbacks& callbacks) {
  RankMatchResult result;
  int64_t header[2];
  BroadcastIdly(header, 2, MPI_INT64_T);
  if (header[0] == 0) {
    result.stopped = true;
    return result;
  }
  try {
    std::vector<char> bytes(static_cast<size_t>(header[1]));
    BroadcastIdly(bytes.data(), MessageSize(bytes.size()), MPI_BYTE);
    const std::vector<IndexedPair> pending = DecodePending(bytes);
    const auto [first, last] = ShardRange(pending.size(), {ranks.rank() + 1, ranks.size()});
    if (first < last) {
      const MatchImagesOptions options = make_options();
      const RankSource source(options, {});
      std::vector<char> sending;
      MPI_Request request = MPI_REQUEST_NULL;
      if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, 0, last - first);
      {
        BackgroundMatcher matcher(source.get(), {pending.begin() + static_cast<std::ptrdiff_t>(first),
                                                 pending.begin() + static_cast<std::ptrdiff_t>(last)});
        while (result.num_pairs_matched < last - first) {
          int sent = 0;
          MPI_Test(&request, &sent, MPI_STATUS_IGNORE);  // Rank 0 has taken the previous pair.
          std::optional<MatchStream::Arrival> arrival;
          if (sent) arrival = matcher.TryTake();
          if (!arrival) {
            matcher.WaitBriefly();
            continue;
          }
          sending = EncodeArrival(*arrival);
          MPI_Issend(sending.data(), MessageSize(sending.size()), MPI_BYTE, 0, kArrivalTag, MPI_COMM_WORLD, &request);
          ++result.num_pairs_matched;
          if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, result.num_pairs_matched, last - first);
        }
      }
      WaitIdly(&request);
      result.num_backbone_runs = source.num_backbone_runs();
    }
  } catch (const std::exception& e) {
    AbortRanks("rank " + std::to_string(ranks.rank()) + ": " + e.what());
  } catch (...) {
    AbortRanks("rank " + std::to_string(ranks.rank()) + ": unknown error");
  }
  SumOverRanks(result.num_backbone_runs);
  return result;
}

}  // namespace

MpiRanks::MpiRanks() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw std::runtime_error("the MPI library does not allow threads (MPI_THREAD_FUNNELED)");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiRanks::~MpiRanks() { MPI_Finalize(); }

RankMatchResult MatchImagesOnRanks(const MpiRanks& ranks, const std::function<MatchImagesOptions()>& make_options,
                                   const StepCallbacks& callbacks) {
  return ranks.rank() == 0 ? RunRankZero(ranks, make_options, callbacks) : RunWorker(ranks, make_options, callbacks);
}

#endif  // CGMATCH_WITH_MPI

}  // namespace cgmatch
