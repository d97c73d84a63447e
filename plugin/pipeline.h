// The pipeline steps the `cgmatch` commands run, as library calls (cgmatch::plugin): Options
// in, a result struct out, progress and warnings through callbacks. The CLI parses flags
// into these Options and prints the results; a C++ program calls the same functions.
//   images -> MatchImagesIntoDatabase (matcher -> quantization -> database)
//          -> verify / triangulate / map (localization/sfm.h)
//          -> LocalizeQueries (matcher -> 2D-3D -> COLMAP's absolute pose)
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "db_io/match_import_job.h"
#include "db_io/match_source.h"
#include "db_io/pair_order.h"
#include "localization/image_files.h"
#include "localization/query_localizer.h"
#include "matcher/matcher.h"
#include "plugin/network_match_source.h"
#include "plugin/step.h"

namespace cgmatch {

struct MatchImagesOptions {
  std::string database_path;  // Created if missing (and removed if the run fails before its first pair).
  std::string image_path;     // Image root; pair names are relative to it.
  std::vector<ImagePair> pairs;
  std::string pairs_path;     // Or a pairs file, read against the images under image_path.
  size_t cache_bytes = kDefaultFeatureCacheBytes;  // Cap of the per-image backbone feature cache.
  ImageImportOptions images;              // Cameras of images not yet in the database.
  MatchImportOptions job;                 // Quantization, resume, overwrite, failure policy.
  MatcherOptions matcher;                 // No weights: the shipped ones.
  // Given raw matches instead of the network (the shards of a job: TextMatchSources); the
  // images, the quantization and the database are the same either way.
  MatchSource* matches = nullptr;
  // Or raw matches computed in parallel elsewhere, taken as they arrive (the MPI ranks:
  // plugin/mpi_match.h). The same database again.
  MatchStream* stream = nullptr;
  // A pre-pass that scores every pair from its confidence maps (plugin/covisibility_step.h)
  // and matches only the pairs this selection keeps; the scores are kept in the database, so
  // that a resumed job scores only what it had not. Network matching only.
  std::optional<PairSelection> covisibility;
  // Also writes the matched pairs' confidence maps and scores (db_io/hloc_files.h's
  // ConfidenceMapsFile) after the job, through the same feature cache; empty: none. A resumed
  // job writes the whole file again (the maps cost a tenth of the matching). Network only.
  std::string confidence_output;
};

struct MatchImagesResult {
  std::string matcher;                      // Matcher::Describe().
  std::vector<std::string> skipped_images;  // Unreadable images (with images.skip_bad_images), and why.
  MatchImportStats stats;
  size_t num_images = 0;          // Images named by the pairs.
  size_t num_backbone_runs = 0;   // Backbone passes (cache misses).
  size_t num_pairs_scored = 0;    // By the co-visibility pre-pass in this run.
  size_t num_pairs_pruned = 0;    // Left out by it.
};

// `pairs`, or the pairs of `pairs_path` (read against the image files under `image_path`, so
// that an unknown name is an error naming its line).
std::vector<ImagePair> JobPairs(const std::vector<ImagePair>& pairs, const std::string& pairs_path,
                                const std::string& image_path);

// The network on every pair, streamed into the quantizer and the database; resumable.
MatchImagesResult MatchImagesIntoDatabase(const MatchImagesOptions& options, const StepCallbacks& callbacks = {});

// One machine's part of a job split over several (`match --shard K/N`): the network on shard
// K of the pairs, its raw matches written to a raw-matches file (renamed into place when
// complete). MatchImagesIntoDatabase over all the shards' files (`database merge-shards`) then
// makes the database a single `match` would.
struct MatchShardOptions {
  std::string image_path;
  std::vector<ImagePair> pairs;  // The whole job's list; the shard is taken from it.
  std::string pairs_path;        // Or the job's pairs file, read against the images under image_path.
  PairShard shard;
  std::string output_path;       // Raw-matches text.
  size_t cache_bytes = kDefaultFeatureCacheBytes;
  MatcherOptions matcher;
};

struct MatchShardResult {
  std::string matcher;
  size_t num_pairs = 0, num_matches = 0, num_backbone_runs = 0;
  size_t num_job_pairs = 0;  // Of the whole job.
};

MatchShardResult MatchShardIntoRawFile(const MatchShardOptions& options, const StepCallbacks& callbacks = {});

struct LocalizeOptions {
  std::string reference_path;  // Model with 3D points.
  std::string queries_path;    // Query list with intrinsics.
  std::string pairs_path;      // Retrieval pairs: query, database image; best first.
  std::string image_path;      // For the network (not needed with `matches`).
  MatchSource* matches = nullptr;  // Given raw matches instead of the network.
  std::string log_path;        // One row per query; with resume, logged queries are not redone.
  bool resume = false;
  size_t cache_bytes = kDefaultFeatureCacheBytes;
  LocalizerOptions localizer;
  MatcherOptions matcher;
};

struct LocalizeResult {
  std::string matcher;               // Empty with given matches.
  std::vector<QueryResult> queries;  // In the query list's order.
  size_t num_localized = 0, num_fallback = 0, num_without_pose = 0;
};

// hloc's localize_sfm through COLMAP's absolute pose estimator, query by query.
LocalizeResult LocalizeQueries(const LocalizeOptions& options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
