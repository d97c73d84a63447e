#include <cstdio>
#include <set>

#include "db_io/atomic_file.h"
#include "plugin/cli/summary_stream.h"
#include "db_io/colmap_database.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/text_fields.h"
#include "localization/image_files.h"
#include "localization/reference_model.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/covisibility_step.h"
#include "plugin/cli/matcher_flags.h"

namespace cgmatch {
namespace {

struct PairsFlags {
  std::string image_path;
  std::string database_path;
  std::string output_path;
};

std::vector<std::string> ImageNames(const PairsFlags& flags) {
  if (!flags.database_path.empty()) {
    ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kOpenExisting);
    std::vector<std::string> names;
    for (const auto& image : db.ReadImages()) names.push_back(image.name);
    std::sort(names.begin(), names.end());
    return names;
  }
  if (!flags.image_path.empty()) return ListImages(flags.image_path);
  throw std::invalid_argument("give --image_path or --database_path to name the images");
}

void Write(const PairsFlags& flags, const std::vector<ImagePair>& pairs) {
  WritePairsFile(flags.output_path, pairs);
  std::fprintf(SummaryStream(flags.output_path), "%s: %zu pairs\n", flags.output_path.c_str(), pairs.size());
}

CLI::App* AddCommon(CLI::App* parent, const std::string& name, const std::string& help, PairsFlags* flags,
                    bool needs_images) {
  auto* cmd = parent->add_subcommand(name, help);
  if (needs_images) {
    cmd->add_option("--image_path", flags->image_path, "Image folder (names relative to it)");
    cmd->add_option("--database_path", flags->database_path, "Take the image names from this database");
  }
  cmd->add_option("--output_path", flags->output_path, "Pairs file to write")->required();
  return cmd;
}

struct ScoreFlags {
  std::string image_path, pairs_path, output_path, scores_output, confidence_output;
  std::string queries_path, database_path;
  PairSelection selection;
  int num_matched = 20;
  double cache_mb = kDefaultFeatureCacheBytes >> 20;
  MatcherOptions matcher;
};

// name0 name1 score and the statistics it was chosen from, a pair per line.
void WriteScores(const std::string& path, const std::vector<PairScore>& scores) {
  AtomicFile file(path);
  file.Write("# name0 name1 score mean q90 spread mutual mutual_weighted\n");
  for (const auto& s : scores) {
    CheckNameForTextFormats(s.pair.name0, path);
    CheckNameForTextFormats(s.pair.name1, path);
    char numbers[160];
    std::snprintf(numbers, sizeof(numbers), " %.6f %.6f %.6f %.6f %.6f %.6f\n", s.score, s.stats.mean, s.stats.q90,
                  s.stats.spread, s.stats.mutual, s.stats.mutual_weighted);
    file.Write(s.pair.name0 + ' ' + s.pair.name1 + numbers);
  }
  file.Commit();
}

ScorePairsOptions ScoringOf(const ScoreFlags& flags, std::vector<ImagePair> pairs) {
  ScorePairsOptions options;
  options.image_path = flags.image_path;
  options.pairs = std::move(pairs);
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.matcher = flags.matcher;
  options.confidence_output = flags.confidence_output;
  return options;
}

void PrintScoring(const ScoreFlags& flags, const ScorePairsResult& result) {
  if (!flags.scores_output.empty()) WriteScores(flags.scores_output, result.scores);
  std::printf("matcher: %s\n", result.matcher.c_str());
  const auto per = [](double ms, size_t n) { return n ? ms / static_cast<double>(n) : 0.0; };
  std::printf("scored %zu pairs: backbone %.1f ms per run (%zu runs), co-visibility %.1f ms per pair\n",
              result.scores.size(), per(result.backbone_ms, result.num_backbone_runs), result.num_backbone_runs,
              per(result.covisibility_ms, result.scores.size()));
}

void RunPrune(const ScoreFlags& flags) {
  const auto names = ListImages(flags.image_path);
  const std::vector<ImagePair> pairs = ReadPairsFile(flags.pairs_path, std::set<std::string>(names.begin(), names.end()));
  const PrunePairsResult result =
      WithCliProgress([&](const StepCallbacks& c) { return PrunePairs(ScoringOf(flags, pairs), flags.selection, c); });
  PrintScoring(flags, result.scoring);
  WritePairsFile(flags.output_path, result.kept);
  std::fprintf(SummaryStream(flags.output_path), "%s: %zu of %zu pairs\n", flags.output_path.c_str(), result.kept.size(),
               pairs.size());
}

// hloc's retrieval step: each query scored against every database image.
void RunFromCovisibility(const ScoreFlags& flags) {
  std::vector<std::string> queries;
  for (const auto& q : ReadQueryList(flags.queries_path)) queries.push_back(q.name);
  std::vector<std::string> database;
  {
    const ColmapDatabase db(flags.database_path, ColmapDatabase::Mode::kOpenExisting);
    for (const auto& image : db.ReadImages()) database.push_back(image.name);
  }
  const CovisibilityRetrievalResult result = WithCliProgress([&](const StepCallbacks& c) {
    return PairsFromCovisibility(ScoringOf(flags, {}), queries, database, flags.num_matched, c);
  });
  PrintScoring(flags, result.scoring);
  WritePairsFile(flags.output_path, result.pairs);
  std::fprintf(SummaryStream(flags.output_path), "%s: %zu pairs for %zu queries\n", flags.output_path.c_str(),
               result.pairs.size(), queries.size());
}

void AddScoreFlags(CLI::App* cmd, ScoreFlags* flags) {
  cmd->add_option("--image_path", flags->image_path, "Image root")->required();
  cmd->add_option("--output_path", flags->output_path, "Pairs file to write")->required();
  cmd->add_option("--scores_output", flags->scores_output, "Text file: name0 name1 score and its statistics per pair");
  cmd->add_option("--confidence_output", flags->confidence_output,
                  "HDF5 file with every scored pair's confidence maps (docs/formats.md)");
  cmd->add_option("--cache_mb", flags->cache_mb, "Memory cap of the per-image feature cache (MiB)")->capture_default_str();
  AddMatcherFlags(cmd, &flags->matcher);
}

}  // namespace

void RegisterPairsCommand(CLI::App& app) {
  auto* pairs = app.add_subcommand("pairs", "Write an image pair list (hloc/COLMAP format: name0 name1 per line)");
  pairs->require_subcommand(1);

  auto flags = std::make_shared<PairsFlags>();
  AddCommon(pairs, "exhaustive", "Every pair of images", flags.get(), true)->callback([=] {
    Write(*flags, ExhaustivePairs(ImageNames(*flags)));
  });

  auto seq_flags = std::make_shared<PairsFlags>();
  auto window = std::make_shared<int>(10);
  auto* seq = AddCommon(pairs, "sequential", "Each image with the next --window images (sorted names)",
                        seq_flags.get(), true);
  seq->add_option("--window", *window, "Number of following images")->capture_default_str();
  seq->callback([=] { Write(*seq_flags, SequentialPairs(ImageNames(*seq_flags), *window)); });

  auto cov_flags = std::make_shared<PairsFlags>();
  auto reference_path = std::make_shared<std::string>();
  auto num_matched = std::make_shared<int>(20);
  auto* cov = AddCommon(pairs, "covisibility", "The images sharing most 3D points in a reference model (hloc)",
                        cov_flags.get(), false);
  cov->add_option("--reference_path", *reference_path, "COLMAP model with 3D points")->required();
  cov->add_option("--num_matched", *num_matched, "Partners per image")->capture_default_str();
  cov->callback([=] {
    Write(*cov_flags, CovisibilityPairs(ModelObservations(ReadReferenceModel(*reference_path)), *num_matched));
  });

  auto prune_flags = std::make_shared<ScoreFlags>();
  auto* prune = pairs->add_subcommand(
      "prune", "Score every pair from its confidence maps (backbone + one correlation) and keep the covisible ones");
  prune->add_option("--pairs", prune_flags->pairs_path, "Pairs file to score")->required();
  prune->add_option("--min_covisibility", prune_flags->selection.min_score, "Keep pairs scoring at least this")
      ->capture_default_str();
  prune->add_option("--keep_top_k", prune_flags->selection.keep_top_k,
                    "Keep only each image's K best-scored pairs (0: no cap)")->capture_default_str();
  AddScoreFlags(prune, prune_flags.get());
  prune->callback([=] { RunPrune(*prune_flags); });

  auto retrieval_flags = std::make_shared<ScoreFlags>();
  auto* retrieval = pairs->add_subcommand(
      "from-covisibility", "For each query, the database images with the highest co-visibility score (hloc retrieval)");
  retrieval->add_option("--queries", retrieval_flags->queries_path, "Query list (hloc: name MODEL W H params)")->required();
  retrieval->add_option("--database_path", retrieval_flags->database_path, "Database whose images are ranked")->required();
  retrieval->add_option("--num_matched", retrieval_flags->num_matched, "Database images per query")->capture_default_str();
  AddScoreFlags(retrieval, retrieval_flags.get());
  retrieval->callback([=] { RunFromCovisibility(*retrieval_flags); });

  RegisterPairsRetrievalCommand(pairs);
}

}  // namespace cgmatch
