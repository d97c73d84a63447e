// The steps that put raw matches computed elsewhere into a COLMAP database: a raw-matches
// text file, hloc's features.h5/matches.h5, matches handed over in memory (the Python
// module's arrays), and the shards of a job split over machines (`match --shard K/N`). Each
// goes through the same images, quantization and job as `match`, so the database is the one
// `match` would make from the same raw matches; `import-matches`, `database merge-shards` and
// the Python `import_matches` are thin callers.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "db_io/match_import_job.h"
#include "db_io/match_source.h"
#include "localization/image_files.h"
#include "plugin/pipeline.h"
#include "plugin/step.h"

namespace cgmatch {

struct ImportMatchesOptions {
  std::string database_path;  // Created if missing (and removed if the import fails before its first pair).
  std::string image_path;     // Needed only for images not yet in the database.
  // Exactly one source of raw matches:
  std::string matches_path;                    // A raw-matches text file (docs/formats.md);
  std::string hloc_features, hloc_matches;     // hloc's files, already quantized (need pairs_path);
  MatchSource* matches = nullptr;              // or matches in memory, for `matches_pairs`.
  std::vector<ImagePair> matches_pairs;
  // The pairs to import; empty: the pairs of the text file, or `matches_pairs`.
  std::string pairs_path;
  ImageImportOptions images;  // Cameras of images not yet in the database.
  MatchImportOptions job;     // Quantization, resume, overwrite, failure policy, refinement.
  void Check() const;         // Throws std::invalid_argument naming the flag.
};

struct ImportMatchesResult {
  std::vector<std::string> skipped_images;  // Unreadable images (with images.skip_bad_images), and why.
  size_t num_pairs_dropped = 0;             // With those images.
  MatchImportStats stats;
};

ImportMatchesResult ImportMatches(const ImportMatchesOptions& options, const StepCallbacks& callbacks = {});

struct MergeShardsOptions {
  std::string database_path;            // Created if missing.
  std::string image_path;               // As given to `match`.
  std::string pairs_path;               // The job's pairs file, as given to every shard.
  std::vector<std::string> shard_paths;  // The shards' raw-matches files.
  ImageImportOptions images;
  MatchImportOptions job;
};

// The database a single `match` over the whole pairs file would make. Refused in one line,
// before the database is touched, when a pair of the job is in no shard (a shard missing) or
// a shard holds a pair outside the job (another job's shard).
MatchImagesResult MergeShards(const MergeShardsOptions& options, const StepCallbacks& callbacks = {});

// That check alone: throws std::runtime_error naming the first pair either way.
void CheckShardsHoldThePairs(const std::vector<ImagePair>& shard_pairs, const std::vector<ImagePair>& pairs,
                             const std::string& pairs_path);

}  // namespace cgmatch
