#include <cstdio>
#include <filesystem>
#include <set>

#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "db_io/text_fields.h"
#include "localization/image_files.h"
#include "plugin/commands.h"
#include "plugin/image_loading.h"
#include "plugin/image_options.h"
#include "plugin/cli_progress.h"
#include "plugin/match_job_flags.h"
#include "plugin/pipeline.h"
#include "plugin/matcher_flags.h"
#include "plugin/network_match_source.h"
#include "plugin/visualization.h"

namespace cgmatch {
namespace {

struct MatchPairFlags {
  std::string image0, image1, output, visualize;
  MatcherOptions matcher;
};

void RunMatchPair(const MatchPairFlags& flags) {
  // The raw-matches file names the pair by the paths given: refuse what it cannot hold
  // before the network runs.
  CheckNameForTextFormats(flags.image0, flags.output);
  CheckNameForTextFormats(flags.image1, flags.output);
  MatcherOptions options = ResolveMatcherOptions(flags.matcher);
  options.confidence_maps = !flags.visualize.empty();
  const Matcher matcher(options);
  const GrayImage a = LoadGrayImage(flags.image0), b = LoadGrayImage(flags.image1);
  const MatchResult result = matcher.Match(a, b);
  PairMatches block{{flags.image0, flags.image1}, {}};
  for (size_t i = 0; i < result.scores.size(); ++i) {
    block.matches.push_back(RawMatchFromColmap(result.keypoints0[i].x, result.keypoints0[i].y,
                                               result.keypoints1[i].x, result.keypoints1[i].y, result.scores[i]));
  }
  WriteRawMatchesText(flags.output, {block});
  if (!flags.visualize.empty()) WriteMatchVisualization(flags.visualize, a, b, result);
  std::printf("%s: %zu matches (%s)", flags.output.c_str(), result.scores.size(), matcher.Describe().c_str());
  if (flags.matcher.rotations.size() > 1) std::printf(", second image best at %d degrees", result.rotation_deg);
  std::printf("\n");
}

struct MatchFlags {
  std::string database_path, image_path, pairs_path, shard, output;
  double cache_mb = kDefaultFeatureCacheBytes >> 20;
  ImageOptionFlags image;
  MatchImportOptions job;
  MatcherOptions matcher;
};

// `match --shard K/N --output FILE`: this machine's part of the job, as raw matches.
void RunMatchShard(const MatchFlags& flags, const std::vector<ImagePair>& pairs) {
  if (flags.output.empty() || !flags.database_path.empty()) {
    throw std::invalid_argument("--shard writes raw matches to --output, not a database (merge the shards' files with "
                                "`cgmatch database merge-shards`)");
  }
  MatchShardOptions options;
  options.image_path = flags.image_path;
  options.pairs = pairs;
  options.shard = ParsePairShard(flags.shard);
  options.output_path = flags.output;
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.matcher = flags.matcher;
  CliProgress progress;
  const MatchShardResult result = MatchShardIntoRawFile(options, progress.Callbacks());
  progress.Finish();
  std::printf("matcher: %s\n", result.matcher.c_str());
  std::printf("shard %s: %zu of %zu pairs, %zu raw matches -> %s; backbone runs: %zu\n", flags.shard.c_str(),
              result.num_pairs, pairs.size(), result.num_matches, flags.output.c_str(), result.num_backbone_runs);
}

void RunMatch(const MatchFlags& flags) {
  const auto names = ListImages(flags.image_path);
  if (!flags.shard.empty()) {
    return RunMatchShard(flags, ReadPairsFile(flags.pairs_path, std::set<std::string>(names.begin(), names.end())));
  }
  if (flags.database_path.empty()) throw std::invalid_argument("--database_path is required (or --shard with --output)");
  MatchImagesOptions options;
  options.database_path = flags.database_path;
  options.image_path = flags.image_path;
  options.pairs = ReadPairsFile(flags.pairs_path, std::set<std::string>(names.begin(), names.end()));
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.images = flags.image.ToOptions();
  options.job = flags.job;
  options.matcher = flags.matcher;
  CliProgress progress;
  const MatchImagesResult result = MatchImagesIntoDatabase(options, progress.Callbacks());
  progress.Finish();
  for (const auto& why : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
  std::printf("matcher: %s\n", result.matcher.c_str());
  PrintStats(result.stats);
  std::printf("backbone runs: %zu for %zu images\n", result.num_backbone_runs, result.num_images);
}

struct MergeShardsFlags {
  std::string database_path, image_path, pairs_path;
  std::vector<std::string> shards;
  ImageOptionFlags image;
  MatchImportOptions job;
};

// The shards' raw matches through the same images, quantization and database as `match`.
void RunMergeShards(const MergeShardsFlags& flags) {
  const auto names = ListImages(flags.image_path);
  TextMatchSources shards(flags.shards);
  MatchImagesOptions options;
  options.database_path = flags.database_path;
  options.image_path = flags.image_path;
  options.pairs = ReadPairsFile(flags.pairs_path, std::set<std::string>(names.begin(), names.end()));
  options.images = flags.image.ToOptions();
  options.job = flags.job;
  options.matches = &shards;
  CliProgress progress;
  const MatchImagesResult result = MatchImagesIntoDatabase(options, progress.Callbacks());
  progress.Finish();
  for (const auto& why : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
  PrintStats(result.stats);
}

}  // namespace

void RegisterMatchCommands(CLI::App& app) {
  auto pair_flags = std::make_shared<MatchPairFlags>();
  auto* pair = app.add_subcommand("match-pair", "Match two images; write x0 y0 x1 y1 confidence per line");
  pair->add_option("image0", pair_flags->image0, "First image")->required();
  pair->add_option("image1", pair_flags->image1, "Second image")->required();
  pair->add_option("--output", pair_flags->output, "Raw matches text file (COLMAP pixel coordinates)")->required();
  pair->add_option("--visualize", pair_flags->visualize, "PNG with the matches and both confidence maps");
  AddMatcherFlags(pair, &pair_flags->matcher);
  pair->callback([=] { RunMatchPair(*pair_flags); });

  auto flags = std::make_shared<MatchFlags>();
  auto* match = app.add_subcommand("match", "Run the network on every pair and write quantized matches to a database");
  match->add_option("--database_path", flags->database_path, "COLMAP database (created if missing)");
  match->add_option("--image_path", flags->image_path, "Image root")->required();
  match->add_option("--pairs", flags->pairs_path, "Pairs file")->required();
  match->add_option("--cache_mb", flags->cache_mb, "Memory cap of the per-image feature cache (MiB; 0: no cache, both backbones run for every pair)")->capture_default_str();
  match->add_option("--shard", flags->shard,
                    "K/N: match only the K-th of N contiguous runs of the pairs and write their raw matches to "
                    "--output (no database); `cgmatch database merge-shards` makes the job's database from them");
  match->add_option("--output", flags->output, "Raw matches text file of --shard");
  AddImageOptionFlags(match, &flags->image);
  AddMatchJobFlags(match, &flags->job);
  AddMatcherFlags(match, &flags->matcher);
  match->callback([=] { RunMatch(*flags); });

  // Registered under `cgmatch database` (RegisterDatabaseCommands runs first).
  auto merge_flags = std::make_shared<MergeShardsFlags>();
  auto* merge = app.get_subcommand("database")->add_subcommand(
      "merge-shards", "One database from the raw matches of `match --shard K/N` runs: the database `match` makes");
  merge->add_option("--database_path", merge_flags->database_path, "COLMAP database (created if missing)")->required();
  merge->add_option("--image_path", merge_flags->image_path, "Image root (as given to match)")->required();
  merge->add_option("--pairs", merge_flags->pairs_path, "The job's pairs file (as given to every shard)")->required();
  merge->add_option("--shards", merge_flags->shards, "The shards' raw matches files")->required()->expected(1, -1);
  AddImageOptionFlags(merge, &merge_flags->image);
  AddMatchJobFlags(merge, &merge_flags->job);
  merge->callback([=] { RunMergeShards(*merge_flags); });
}

}  // namespace cgmatch
