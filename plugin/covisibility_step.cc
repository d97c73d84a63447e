#include "plugin/covisibility_step.h"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include "db_io/fnv1a.h"
#include "localization/image_files.h"

namespace cgmatch {
namespace {

ConfidenceGrid GridOf(const ConfidenceMap& map, int image_width, int image_height) {
  return {map.width, map.height, map.values, image_width, image_height};
}

std::string HexOf(uint64_t value) {
  std::ostringstream s;
  s << std::hex << value;
  return s.str();
}

// The pair's score, and its maps into `maps` when there is one.
PairScore ScoreOne(NetworkMatchSource& source, const ImagePair& pair, ConfidenceMapsFile* maps) {
  const CovisibilityResult r = source.Covisibility(pair);
  if (maps) {
    const ImageFileInfo a = ReadImageFileInfo(source.image_path(), pair.name0);
    const ImageFileInfo b = ReadImageFileInfo(source.image_path(), pair.name1);
    maps->Write(pair.name0, pair.name1,
                {GridOf(r.confidence0, a.width, a.height), GridOf(r.confidence1, b.width, b.height), r.score});
  }
  return {pair, r.score, r.stats};
}

}  // namespace

std::string CovisibilityScorerName(const Matcher& matcher, const MatcherOptions& options) {
  // The weights by their bytes, not their path: a moved or reinstalled file scores the same.
  uint64_t hash = kFnv1aOffset;
  if (!options.weights.empty()) {
    std::ifstream in(options.weights, std::ios::binary);
    if (!in) throw std::runtime_error(options.weights + ": cannot read the weights");
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    hash = Fnv1a(bytes);
  }
  std::ostringstream name;
  name << "config " << matcher.config().name << "; weights "
       << (options.weights.empty() ? std::string("random, seed 0") : "fnv1a " + HexOf(hash)) << "; resize_max "
       << options.resize_max << "; rotations";
  for (int r : options.rotations) name << ' ' << r;
  return name.str();
}

void ScorePairsWith(NetworkMatchSource& source, const std::vector<ImagePair>& pairs, size_t batch,
                    ConfidenceMapsFile* maps, const std::function<void(const std::vector<PairScore>&)>& on_batch,
                    const std::function<void(size_t done, size_t total)>& progress) {
  if (batch == 0) throw std::invalid_argument("ScorePairsWith: batch must be >= 1");
  std::vector<PairScore> scored;
  for (size_t i = 0; i < pairs.size(); ++i) {
    scored.push_back(ScoreOne(source, pairs[i], maps));
    if (scored.size() == batch || i + 1 == pairs.size()) {
      on_batch(scored);
      scored.clear();
    }
    if (progress) progress(i + 1, pairs.size());
  }
}

ScorePairsResult ScorePairs(const ScorePairsOptions& options, const StepCallbacks& callbacks) {
  const MatcherOptions matcher_options = WithShippedWeights(options.matcher, callbacks);
  const Matcher matcher(matcher_options);
  ScorePairsResult result;
  result.matcher = matcher.Describe();
  NetworkMatchSource source(matcher, options.image_path, options.cache_bytes);
  std::unique_ptr<ConfidenceMapsFile> maps;
  if (!options.confidence_output.empty()) {
    maps = std::make_unique<ConfidenceMapsFile>(options.confidence_output, ConfidenceMapsFile::Mode::kWrite);
  }
  constexpr size_t kBatch = 64;
  ScorePairsWith(
      source, options.pairs, kBatch, maps.get(),
      [&](const std::vector<PairScore>& batch) { result.scores.insert(result.scores.end(), batch.begin(), batch.end()); },
      [&](size_t done, size_t total) {
        if (callbacks.progress) callbacks.progress(PipelineStage::kScoringPairs, done, total);
      });
  if (maps) maps->Commit();
  result.num_backbone_runs = source.num_extracted();
  const auto ms = matcher.StageMilliseconds();
  if (ms.count("backbone")) result.backbone_ms = ms.at("backbone");
  if (ms.count("covisibility")) result.covisibility_ms = ms.at("covisibility");
  return result;
}

std::vector<ImagePair> BestPairsPerQuery(const std::vector<PairScore>& scores, int num_matched) {
  if (num_matched < 1) throw std::invalid_argument("num_matched must be >= 1");
  std::map<std::string, std::vector<const PairScore*>> of_query;
  std::vector<std::string> order;  // Queries in their first appearance.
  for (const auto& s : scores) {
    auto& list = of_query[s.pair.name0];
    if (list.empty()) order.push_back(s.pair.name0);
    list.push_back(&s);
  }
  std::vector<ImagePair> pairs;
  for (const auto& query : order) {
    auto& list = of_query[query];
    std::sort(list.begin(), list.end(), [](const PairScore* a, const PairScore* b) {
      if (a->score != b->score) return a->score > b->score;
      return a->pair.name1 < b->pair.name1;
    });
    for (size_t k = 0; k < list.size() && k < static_cast<size_t>(num_matched); ++k) pairs.push_back(list[k]->pair);
  }
  return pairs;
}

PrunePairsResult PrunePairs(const ScorePairsOptions& scoring, const PairSelection& selection,
                            const StepCallbacks& callbacks) {
  selection.Check();
  PrunePairsResult result;
  result.scoring = ScorePairs(scoring, callbacks);
  std::vector<double> scores;
  for (const auto& s : result.scoring.scores) scores.push_back(s.score);
  result.kept = SelectScoredPairs(scoring.pairs, scores, selection);
  return result;
}

CovisibilityRetrievalResult PairsFromCovisibility(ScorePairsOptions scoring, const std::vector<std::string>& queries,
                                                  std::vector<std::string> database_images, int num_matched,
                                                  const StepCallbacks& callbacks) {
  if (num_matched < 1) throw std::invalid_argument("--num_matched must be at least 1");
  std::sort(database_images.begin(), database_images.end());
  const std::set<std::string> query_set(queries.begin(), queries.end());
  scoring.pairs.clear();
  for (const auto& q : queries) {
    for (const auto& d : database_images) {
      if (!query_set.count(d)) scoring.pairs.push_back({q, d});
    }
  }
  CovisibilityRetrievalResult result;
  result.scoring = ScorePairs(scoring, callbacks);
  result.pairs = BestPairsPerQuery(result.scoring.scores, num_matched);
  return result;
}

}  // namespace cgmatch
