// `mpirun -np N cgmatch match ...`: one matching job over N MPI ranks, one database out.
//
// Every rank runs the network on a contiguous run of the job's pending pairs, in
// PairProcessingOrder (db_io/pair_order.h), so that one rank's pairs share images and its
// feature cache. Rank 0 alone touches the database (SQLite has one writer): it adds the
// images, runs the import job (db_io/match_import_job.h) and stages every pair's raw matches
// as they arrive — its own, and those the other ranks send it. A rank sends with
// MPI_Issend and waits for rank 0 to take the pair before sending the next, so memory stays
// at two pairs per rank whatever their speeds.
//
// Why raw matches go to rank 0 over MPI rather than into per-rank files merged at the end
// (what `match --shard` + `database merge-shards` do without MPI): the import then runs while
// the ranks match — no serial pass over all raw matches after the last pair, no scratch files
// of raw matches (larger than the database) on a shared disk — and a job stopped anywhere
// (a rank killed, the whole job killed) resumes from the database's staged state exactly as a
// single-process job does, with `--resume`.
//
// An error before matching begins (bad flags, a database holding another job) is rank 0's
// one line; every other rank stops quietly. An error after that on any rank (a pair that
// cannot be read without --skip_failed_pairs, a failure of the network) prints its line and
// ends every rank (MPI_Abort): the database keeps every pair staged so far.
#pragma once

#include <cstddef>
#include <functional>

#include "plugin/pipeline.h"

namespace cgmatch {

// Whether the process is one of several an MPI launcher started (mpirun/mpiexec, srun): the
// world size Open MPI, PMI or Slurm put in the environment is over 1.
bool LaunchedByMpiLauncher();
// This process's rank as the launcher numbers it (0 without a launcher): before MPI_Init,
// where every rank meets the same bad flag, only rank 0 says so.
int LauncherRank();
// Whether this build has MPI (CMake option CGMATCH_WITH_MPI).
bool BuiltWithMpi();

// MPI for the length of a command: MPI_Init_thread (funnelled: only this thread calls MPI)
// and MPI_Finalize. Throws when the build has no MPI.
class MpiRanks {
 public:
  MpiRanks();
  ~MpiRanks();
  MpiRanks(const MpiRanks&) = delete;
  MpiRanks& operator=(const MpiRanks&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  int rank_ = 0, size_ = 1;
};

struct RankMatchResult {
  bool stopped = false;          // Not rank 0: rank 0 failed before matching began (and says why).
  MatchImagesResult job;         // Rank 0: the job's result; num_backbone_runs summed over the ranks.
  size_t num_pairs_matched = 0;  // This rank's pairs.
  size_t num_backbone_runs = 0;  // This rank's backbone passes.
};

// The job `make_options()` describes, on every rank. It is called on rank 0 first (its errors
// stop every rank), and on the others once rank 0 has started the job; they take its image
// path, cache size and matcher, and their pairs from rank 0; `options.matches`, when set, is
// the rank's source instead of the network (a benchmark's stand-in). The result is the
// database MatchImagesIntoDatabase makes with the same options.
RankMatchResult MatchImagesOnRanks(const MpiRanks& ranks, const std::function<MatchImagesOptions()>& make_options,
                                   const StepCallbacks& callbacks = {});

}  // namespace cgmatch
