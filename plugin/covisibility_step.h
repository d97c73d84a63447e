// The co-visibility step: every pair of a list scored from its confidence maps W1, W2 alone
// (Matcher::Covisibility: cached backbone features and one correlation, no transformer, no
// fine stage), so that a job can drop the pairs that do not overlap before the expensive
// stages (`match --min_covisibility`, `pairs prune`) and a query can be paired with the
// database images it sees (`pairs from-covisibility`). docs/covisibility.md measures it.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "db_io/hloc_files.h"
#include "db_io/pairs.h"
#include "matcher/matcher.h"
#include "plugin/network_match_source.h"
#include "plugin/step.h"

namespace cgmatch {

struct PairScore {
  ImagePair pair;
  double score = 0;  // CovisibilityScore(stats).
  CovisibilityStats stats;
};

struct ScorePairsOptions {
  std::string image_path;
  std::vector<ImagePair> pairs;
  size_t cache_bytes = kDefaultFeatureCacheBytes;
  MatcherOptions matcher;         // No weights: the shipped ones.
  std::string confidence_output;  // Every pair's maps and score (ConfidenceMapsFile); empty: none.
};

struct ScorePairsResult {
  std::string matcher;            // Matcher::Describe().
  std::vector<PairScore> scores;  // In the pairs' order.
  size_t num_backbone_runs = 0;
  double backbone_ms = 0;      // All backbone runs.
  double covisibility_ms = 0;  // All pairs' correlations and statistics.
};

ScorePairsResult ScorePairs(const ScorePairsOptions& options, const StepCallbacks& callbacks = {});

// What identifies a scorer: the matcher and every option that changes its maps. Stored scores
// from another scorer are not reused (db_io/covisibility_scores.h).
std::string CovisibilityScorerName(const Matcher& matcher, const MatcherOptions& options);

// Scores `pairs` through `source` in their order, writes each pair's maps and score into
// `maps` when given, and calls on_batch with every `batch` scored pairs (and the last, shorter
// batch): the match job's pre-pass stores each batch, ScorePairs keeps them all.
void ScorePairsWith(NetworkMatchSource& source, const std::vector<ImagePair>& pairs, size_t batch,
                    ConfidenceMapsFile* maps, const std::function<void(const std::vector<PairScore>&)>& on_batch,
                    const std::function<void(size_t done, size_t total)>& progress);

// hloc's retrieval step from the scores: for each query, its `num_matched` best-scored
// database images (ties by name), best first. Every score's pair is (query, database image).
std::vector<ImagePair> BestPairsPerQuery(const std::vector<PairScore>& scores, int num_matched);

// `pairs prune`: every pair of `scoring.pairs` scored, the pairs `selection` keeps, in order.
struct PrunePairsResult {
  ScorePairsResult scoring;
  std::vector<ImagePair> kept;
};
PrunePairsResult PrunePairs(const ScorePairsOptions& scoring, const PairSelection& selection,
                            const StepCallbacks& callbacks = {});

// `pairs from-covisibility`, hloc's retrieval step from the scores: each query scored against
// every database image that is not itself a query, its `num_matched` best kept, best first.
// `scoring.pairs` is ignored (the candidates are built here).
struct CovisibilityRetrievalResult {
  ScorePairsResult scoring;
  std::vector<ImagePair> pairs;
};
CovisibilityRetrievalResult PairsFromCovisibility(ScorePairsOptions scoring, const std::vector<std::string>& queries,
                                                  std::vector<std::string> database_images, int num_matched,
                                                  const StepCallbacks& callbacks = {});

}  // namespace cgmatch
