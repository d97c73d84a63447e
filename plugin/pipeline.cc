#include "plugin/pipeline.h"

#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "db_io/colmap_database.h"
#include "db_io/covisibility_scores.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"
#include "plugin/refinement_evidence.h"
#include "localization/localization_log.h"
#include "matcher/enum_names.h"
#include "plugin/covisibility_step.h"
#include "plugin/network_match_source.h"
#include "plugin/new_database_guard.h"
#include "plugin/weights_search.h"

namespace cgmatch {


namespace {

void Warn(const StepCallbacks& callbacks, const std::string& warning) {
  if (callbacks.warn) callbacks.warn(warning);
}

// The network reads the query images; their size must be the one the intrinsics describe,
// or every 2D-3D correspondence would be in the wrong pixel frame. Checked for all queries
// before any matching (a bad list fails in seconds, not hours into a run).
void CheckQueryImageSizes(const std::vector<QueryWithIntrinsics>& queries, const std::string& image_path) {
  for (const auto& q : queries) {
    const ImageFileInfo info = ReadImageFileInfo(image_path, q.name);
    if (info.width != q.camera.width || info.height != q.camera.height) {
      throw std::runtime_error("query '" + q.name + "': the image is " + std::to_string(info.width) + "x" +
                               std::to_string(info.height) + " but the query list says " +
                               std::to_string(q.camera.width) + "x" + std::to_string(q.camera.height));
    }
  }
}

// The match job's pre-pass: the pairs without a stored score are scored (and stored, a batch
// per transaction, so that a killed run keeps what it scored), then `selection` picks the
// pairs to match from all the scores.
std::vector<ImagePair> CovisiblePairs(ColmapDatabase* db, const std::vector<ImagePair>& pairs,
                                      const PairSelection& selection, const std::string& scorer, bool overwrite,
                                      NetworkMatchSource& source, const StepCallbacks& callbacks,
                                      MatchImagesResult* result) {
  selection.Check();
  CovisibilityScores stored(db, scorer, overwrite ? CovisibilityScores::Stored::kReplace : CovisibilityScores::Stored::kKeep);
  std::map<pair_id_t, double> scores = stored.ReadAll();
  std::map<std::string, image_t> ids;
  const auto id_of = [&](const std::string& name) {
    auto it = ids.find(name);
    if (it == ids.end()) it = ids.emplace(name, db->FindImage(name)->image_id).first;
    return it->second;
  };
  const auto pair_id = [&](const ImagePair& p) { return ImagePairToPairId(id_of(p.name0), id_of(p.name1)); };
  std::vector<ImagePair> unscored;
  for (const auto& p : pairs) {
    if (!scores.count(pair_id(p))) unscored.push_back(p);
  }
  constexpr size_t kPairsPerTransaction = 32;
  ScorePairsWith(
      source, unscored, kPairsPerTransaction, nullptr,
      [&](const std::vector<PairScore>& batch) {
        std::vector<std::pair<pair_id_t, double>> rows;
        for (const auto& s : batch) rows.push_back({pair_id(s.pair), s.score});
        stored.Write(rows);
        for (const auto& [id, score] : rows) scores[id] = score;
      },
      [&](size_t done, size_t total) {
        if (callbacks.progress) callbacks.progress(PipelineStage::kScoringPairs, done, total);
      });
  std::vector<double> ordered;
  for (const auto& p : pairs) ordered.push_back(scores.at(pair_id(p)));
  std::vector<ImagePair> kept = SelectScoredPairs(pairs, ordered, selection);
  result->num_pairs_scored = unscored.size();
  result->num_pairs_pruned = pairs.size() - kept.size();
  return kept;
}

}  // namespace


std::vector<ImagePair> JobPairs(const std::vector<ImagePair>& pairs, const std::string& pairs_path,
                                const std::string& image_path) {
  if (pairs_path.empty()) return pairs;
  if (!pairs.empty()) throw std::invalid_argument("give the pairs or a pairs file, not both");
  const auto names = ListImages(image_path);
  return ReadPairsFile(pairs_path, std::set<std::string>(names.begin(), names.end()));
}

MatchImagesResult MatchImagesIntoDatabase(const MatchImagesOptions& options, const StepCallbacks& callbacks) {
  options.job.Check();
  const MatchImportOptions job_options = WithRefinementEvidence(options.job);
  // The network's weights are resolved first: a run without any is warned about before the
  // pairs and images are read.
  const bool given_matches = options.matches || options.stream;
  const MatcherOptions matcher_options = given_matches ? options.matcher : WithShippedWeights(options.matcher, callbacks);
  const std::vector<ImagePair> listed = JobPairs(options.pairs, options.pairs_path, options.image_path);
  NewDatabaseGuard guard(options.database_path);
  ColmapDatabase db(options.database_path, ColmapDatabase::Mode::kCreateIfMissing);
  guard.Watch(db);
  const std::vector<std::string> missing = ImagesNotInDatabase(db, listed);
  MatchImagesResult result;
  {
    std::set<std::string> names;
    for (const auto& p : listed) names.insert({p.name0, p.name1});
    result.num_images = names.size();
  }
  const auto added = AddImagesToDatabase(&db, options.image_path, missing, options.images, [&](size_t d, size_t t) {
    if (callbacks.progress) callbacks.progress(PipelineStage::kReadingImages, d, t);
  });
  result.skipped_images = added.skipped;
  std::vector<ImagePair> kept = PairsInDatabase(db, listed);
  const auto progress = [&](size_t done, size_t total) {
    if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, done, total);
  };
  if ((options.covisibility || !options.confidence_output.empty()) && (options.matches || options.stream)) {
    throw std::invalid_argument("co-visibility scores and maps come from the network; with given raw matches "
                                "(shards, MPI ranks) prune or export from the pairs file: `cgmatch pairs prune`");
  }
  if (options.matches || options.stream) {
    MatchImportJob job(&db, kept, job_options);
    result.stats = options.matches ? job.Run(*options.matches, progress, callbacks.warn)
                                   : job.Run(*options.stream, progress, callbacks.warn);
    return result;
  }
  const Matcher matcher(matcher_options);
  result.matcher = matcher.Describe();
  NetworkMatchSource source(matcher, options.image_path, options.cache_bytes);
  if (options.covisibility) {
    kept = CovisiblePairs(&db, kept, *options.covisibility, CovisibilityScorerName(matcher, matcher_options),
                          options.job.overwrite, source, callbacks, &result);
  }
  MatchImportJob network_job(&db, kept, job_options);
  result.stats = network_job.Run(source, progress, callbacks.warn);
  if (!options.confidence_output.empty()) {
    ConfidenceMapsFile maps(options.confidence_output, ConfidenceMapsFile::Mode::kWrite);
    ScorePairsWith(
        source, kept, kept.size() + 1, &maps, [](const std::vector<PairScore>&) {},
        [&](size_t done, size_t total) {
          if (callbacks.progress) callbacks.progress(PipelineStage::kScoringPairs, done, total);
        });
    maps.Commit();
  }
  result.num_backbone_runs = source.num_extracted();
  return result;
}

MatchShardResult MatchShardIntoRawFile(const MatchShardOptions& options, const StepCallbacks& callbacks) {
  const std::vector<ImagePair> job = JobPairs(options.pairs, options.pairs_path, options.image_path);
  const std::vector<ImagePair> pairs = ShardOfPairs(job, options.shard);
  const Matcher matcher(WithShippedWeights(options.matcher, callbacks));
  MatchShardResult result;
  result.num_job_pairs = job.size();
  result.matcher = matcher.Describe();
  NetworkMatchSource source(matcher, options.image_path, options.cache_bytes);
  RawMatchesTextWriter writer(options.output_path);
  for (const ImagePair& pair : pairs) {
    // NetworkMatchSource's raw matches: what `match` quantizes, exactly (the text format's
    // 9 digits hold a float).
    PairMatches block{pair, source.Load(pair)};
    writer.Append(block);
    result.num_matches += block.matches.size();
    ++result.num_pairs;
    if (callbacks.progress) callbacks.progress(PipelineStage::kMatching, result.num_pairs, pairs.size());
  }
  writer.Commit();
  result.num_backbone_runs = source.num_extracted();
  return result;
}

LocalizeResult LocalizeQueries(const LocalizeOptions& options, const StepCallbacks& callbacks) {
  const auto queries = ReadQueryList(options.queries_path);
  const QueryLocalizer localizer(options.reference_path, options.localizer);
  std::set<std::string> known;
  for (const auto& q : queries) known.insert(q.name);
  for (const auto& name : localizer.ImageNames()) known.insert(name);
  const auto retrieved =
      RetrievedImages(queries, ReadPairsFile(options.pairs_path, known), localizer, options.pairs_path);

  LocalizeResult result;
  std::unique_ptr<Matcher> matcher;
  std::unique_ptr<MatchSource> network;
  MatchSource* source = options.matches;
  if (!source) {
    if (options.image_path.empty()) throw std::invalid_argument("an image path is needed to match with the network");
    CheckQueryImageSizes(queries, options.image_path);
    matcher = std::make_unique<Matcher>(WithShippedWeights(options.matcher, callbacks));
    result.matcher = matcher->Describe();
    network = std::make_unique<NetworkMatchSource>(*matcher, options.image_path, options.cache_bytes);
    source = network.get();
  }
  std::map<std::string, QueryResult> done;
  if (options.resume && std::filesystem::exists(options.log_path)) {
    for (auto& r : LocalizationLog::Read(options.log_path)) done[r.name] = std::move(r);
  }
  LocalizationLog log(options.log_path, options.resume);
  for (size_t i = 0; i < queries.size(); ++i) {
    auto it = done.find(queries[i].name);
    if (it == done.end()) {
      QueryResult r = localizer.Localize(queries[i], retrieved[i], *source, callbacks.warn);
      log.Append(r);
      it = done.emplace(r.name, std::move(r)).first;
    }
    const QueryResult& r = it->second;
    if (!r.has_pose) {
      ++result.num_without_pose;
      Warn(callbacks, "query '" + r.name + "' has no retrieved image: no pose");
    } else {
      (r.used_fallback ? result.num_fallback : result.num_localized) += 1;
    }
    result.queries.push_back(r);
    if (callbacks.progress) callbacks.progress(PipelineStage::kLocalizing, i + 1, queries.size());
  }
  return result;
}

}  // namespace cgmatch
