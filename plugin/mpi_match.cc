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
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"}) {
    if (std::getenv(name)) return true;
  }
  return false;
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

// Rank 0's side: broadcasts the pending pairs, matches its own run in a thread (only this,
// the calling thread, talks MPI) and hands the job the pairs as they come, its own or
// received from the other ranks.
class RankZeroStream : public MatchStream {
 public:
  RankZeroStream(const MpiRanks& ranks, MatchSource& source, bool* begun)
      : ranks_(ranks), source_(source), begun_(begun) {}
  ~RankZeroStream() override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  void Begin(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) override {
    const std::vector<char> bytes = EncodePending(pairs, pending);
    int64_t header[2] = {1, static_cast<int64_t>(bytes.size())};
    MPI_Bcast(header, 2, MPI_INT64_T, 0, MPI_COMM_WORLD);
    *begun_ = true;
    MPI_Bcast(const_cast<char*>(bytes.data()), MessageSize(bytes.size()), MPI_CHAR, 0, MPI_COMM_WORLD);
    const auto [first, last] = ShardRange(pending.size(), {1, ranks_.size()});
    remote_left_ = pending.size() - (last - first);
    std::vector<IndexedPair> own;
    for (size_t k = first; k < last; ++k) own.push_back({pending[k], pairs[pending[k]]});
    thread_ = std::thread([this, own = std::move(own)] { MatchOwnRun(own); });
  }

  Arrival Next() override {
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex_);
        if (error_) std::rethrow_exception(error_);
        if (!ready_.empty()) {
          Arrival arrival = std::move(ready_.front());
          ready_.pop_front();
          changed_.notify_all();
          return arrival;
        }
      }
      if (remote_left_ > 0) {
        int flag = 0;
        MPI_Status status;
        MPI_Iprobe(MPI_ANY_SOURCE, kArrivalTag, MPI_COMM_WORLD, &flag, &status);
        if (flag) {
          int count = 0;
          MPI_Get_count(&status, MPI_CHAR, &count);
          std::vector<char> bytes(static_cast<size_t>(count));
          MPI_Recv(bytes.data(), count, MPI_CHAR, status.MPI_SOURCE, kArrivalTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
          --remote_left_;
          return DecodeArrival(bytes);
        }
      }
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait_for(lock, std::chrono::milliseconds(1), [&] { return !ready_.empty() || error_; });
    }
  }

  size_t num_matched() const { return num_matched_; }

 private:
  void MatchOwnRun(const std::vector<IndexedPair>& own) {
    try {
      for (const IndexedPair& p : own) {
        Arrival arrival = MatchOne(source_, p.index, p.pair);
        std::unique_lock<std::mutex> lock(mutex_);
        // One pair waiting for the job at most: the same bound as the other ranks'.
        changed_.wait(lock, [&] { return ready_.empty() || stop_; });
        if (stop_) return;
        ready_.push_back(std::move(arrival));
        ++num_matched_;
        changed_.notify_all();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      changed_.notify_all();
    }
  }

  const MpiRanks& ranks_;
  MatchSource& source_;
  bool* begun_;
  size_t remote_left_ = 0;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Arrival> ready_;
  std::exception_ptr error_;
  bool stop_ = false;
  size_t num_matched_ = 0;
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
  MPI_Reduce(&mine, &total, 1, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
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
  } catch (const std::exception& e) {
    if (begun) AbortRanks(e.what());
    int64_t header[2] = {0, 0};  // Stopped before matching: the others return quietly.
    MPI_Bcast(header, 2, MPI_INT64_T, 0, MPI_COMM_WORLD);
    throw;
  }
  if (!begun) {  // The job never asked for pairs: the others have none to match.
    int64_t header[2] = {1, 0};
    MPI_Bcast(header, 2, MPI_INT64_T, 0, MPI_COMM_WORLD);
    MPI_Bcast(nullptr, 0, MPI_CHAR, 0, MPI_COMM_WORLD);
  }
  result.job.num_backbone_runs = SumOverRanks(result.num_backbone_runs);
  return result;
}

// A worker: its run of the pending pairs, each sent to rank 0 while the next is matched.
RankMatchResult RunWorker(const MpiRanks& ranks, const std::function<MatchImagesOptions()>& make_options,
                          const StepCallbacks& callbacks) {
  RankMatchResult result;
  int64_t header[2];
  MPI_Bcast(header, 2, MPI_INT64_T, 0, MPI_COMM_WORLD);
  if (header[0] == 0) {
    result.stopped = true;
    return result;
  }
  std::vector<char> bytes(static_cast<size_t>(header[1]));
  MPI_Bcast(bytes.data(), MessageSize(bytes.size()), MPI_CHAR, 0, MPI_COMM_WORLD);
  try {
    const std::vector<IndexedPair> pending = DecodePending(bytes);
    const auto [first, last] = ShardRange(pending.size(), {ranks.rank() + 1, ranks.size()});
    if (first < last) {
      const MatchImagesOptions options = make_options();
      const RankSource rank_source(options, {});
      MatchSource& source = rank_source.get();
      std::vector<char> sending[2];
      MPI_Request request = MPI_REQUEST_NULL;
      if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, 0, last - first);
      for (size_t k = first; k < last; ++k) {
        std::vector<char>& buffer = sending[k % 2];
        buffer = EncodeArrival(MatchOne(source, pending[k].index, pending[k].pair));
        MPI_Wait(&request, MPI_STATUS_IGNORE);  // Rank 0 has taken the previous pair.
        MPI_Issend(buffer.data(), MessageSize(buffer.size()), MPI_CHAR, 0, kArrivalTag, MPI_COMM_WORLD, &request);
        ++result.num_pairs_matched;
        if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, result.num_pairs_matched, last - first);
      }
      MPI_Wait(&request, MPI_STATUS_IGNORE);
      result.num_backbone_runs = rank_source.num_backbone_runs();
    }
  } catch (const std::exception& e) {
    AbortRanks("rank " + std::to_string(ranks.rank()) + ": " + e.what());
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
