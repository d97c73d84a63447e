#include "plugin/import_step.h"

#include <memory>
#include <set>
#include <stdexcept>

#include "db_io/colmap_database.h"
#include "db_io/hloc_import.h"
#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "plugin/new_database_guard.h"
#include "plugin/refinement_evidence.h"

namespace cgmatch {

void ImportMatchesOptions::Check() const {
  const int sources = (matches_path.empty() ? 0 : 1) + (hloc_matches.empty() && hloc_features.empty() ? 0 : 1) +
                      (matches ? 1 : 0);
  if (sources != 1) {
    throw std::invalid_argument("import-matches needs one of --matches_path or --hloc_features/--hloc_matches");
  }
  if (hloc_features.empty() != hloc_matches.empty()) {
    throw std::invalid_argument("--hloc_features and --hloc_matches go together");
  }
  if (!hloc_matches.empty() && pairs_path.empty()) throw std::invalid_argument("--hloc_matches needs --pairs");
  if (!hloc_matches.empty() && job.refine_keypoints) {
    throw std::invalid_argument("--refine_keypoints refines cgmatch's quantization; hloc's files are imported as "
                                "they are (their raw matches are not in them)");
  }
  job.Check();
}

ImportMatchesResult ImportMatches(const ImportMatchesOptions& options, const StepCallbacks& callbacks) {
  options.Check();
  std::unique_ptr<TextMatchSource> text;
  MatchSource* source = options.matches;
  std::vector<ImagePair> pairs = options.matches_pairs;
  // What names the pairs when a name is unknown: the text file, or the caller's matches.
  std::string named_by = "the given matches";
  if (!options.matches_path.empty()) {
    text = std::make_unique<TextMatchSource>(options.matches_path);
    source = text.get();
    pairs = text->Pairs();
    named_by = options.matches_path;
  }
  NewDatabaseGuard guard(options.database_path);
  ColmapDatabase db(options.database_path, ColmapDatabase::Mode::kCreateIfMissing);
  guard.Watch(db);

  std::set<std::string> known;
  for (const auto& image : db.ReadImages()) known.insert(image.name);
  if (!options.image_path.empty()) {
    for (const auto& name : ListImages(options.image_path)) known.insert(name);
  }
  if (!options.pairs_path.empty()) {
    pairs = ReadPairsFile(options.pairs_path, known);
  } else {
    for (const auto& p : pairs) {
      for (const auto* name : {&p.name0, &p.name1}) {
        if (!known.count(*name) && options.image_path.empty()) {
          throw std::invalid_argument(named_by + ": image '" + *name + "' is not in " + options.database_path +
                                      "; give the image path (--image_path) to add it");
        }
        if (!known.count(*name)) {
          throw std::runtime_error(named_by + ": image '" + *name + "' is neither in " + options.database_path +
                                   " nor under the image path (--image_path)");
        }
      }
    }
  }
  const std::vector<std::string> missing = ImagesNotInDatabase(db, pairs);
  ImportMatchesResult result;
  if (!missing.empty()) {
    if (options.image_path.empty()) {
      throw std::invalid_argument("image '" + missing.front() + "' is not in " + options.database_path +
                                  "; give the image path (--image_path) to add it");
    }
    result.skipped_images = AddImagesToDatabase(&db, options.image_path, missing, options.images, [&](size_t d, size_t t) {
                              if (callbacks.progress) callbacks.progress(PipelineStage::kReadingImages, d, t);
                            }).skipped;
    std::vector<ImagePair> kept = PairsInDatabase(db, pairs);
    result.num_pairs_dropped = pairs.size() - kept.size();
    if (result.num_pairs_dropped > 0 && callbacks.warn) {
      callbacks.warn(std::to_string(result.num_pairs_dropped) + " pairs dropped with their unreadable images");
    }
    pairs = std::move(kept);
  }
  const auto progress = [&](size_t done, size_t total) {
    if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, done, total);
  };
  if (!source) {  // hloc's files are already quantized: imported as they are.
    result.stats = ImportHlocFiles(&db, options.hloc_features, options.hloc_matches, pairs, options.job, progress,
                                   callbacks.warn);
    return result;
  }
  MatchImportJob job(&db, pairs, WithRefinementEvidence(options.job));
  result.stats = job.Run(*source, progress, callbacks.warn);
  return result;
}

void CheckShardsHoldThePairs(const std::vector<ImagePair>& shard_pairs, const std::vector<ImagePair>& pairs,
                             const std::string& pairs_path) {
  std::set<std::string> in_shards, in_job;
  for (const auto& p : shard_pairs) in_shards.insert(UnorderedPairKey(p));
  size_t missing = 0, extra = 0;
  const ImagePair* first_missing = nullptr;
  const ImagePair* first_extra = nullptr;
  for (const auto& p : pairs) {
    in_job.insert(UnorderedPairKey(p));
    if (!in_shards.count(UnorderedPairKey(p)) && !missing++) first_missing = &p;
  }
  for (const auto& p : shard_pairs) {
    if (!in_job.count(UnorderedPairKey(p)) && !extra++) first_extra = &p;
  }
  if (missing) {
    throw std::runtime_error(std::to_string(missing) + " pairs of " + pairs_path + " are in no shard (the first: '" +
                             first_missing->name0 + " " + first_missing->name1 + "'); is a shard missing?");
  }
  if (extra) {
    throw std::runtime_error(std::to_string(extra) + " pairs of the shards are not in " + pairs_path + " (the first: '" +
                             first_extra->name0 + " " + first_extra->name1 + "'); shards of another job?");
  }
}

MatchImagesResult MergeShards(const MergeShardsOptions& options, const StepCallbacks& callbacks) {
  TextMatchSources shards(options.shard_paths);
  MatchImagesOptions matching;
  matching.database_path = options.database_path;
  matching.image_path = options.image_path;
  matching.pairs = JobPairs({}, options.pairs_path, options.image_path);
  matching.images = options.images;
  matching.job = options.job;
  matching.matches = &shards;
  CheckShardsHoldThePairs(shards.Pairs(), matching.pairs, options.pairs_path);
  return MatchImagesIntoDatabase(matching, callbacks);
}

}  // namespace cgmatch
