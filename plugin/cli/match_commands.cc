#include <cstdio>
#include <filesystem>
#include <optional>

#include "db_io/pairs.h"
#include "localization/image_files.h"
#include "plugin/cli/commands.h"
#include "plugin/import_step.h"
#include "plugin/match_pair_step.h"
#include "plugin/cli/image_options.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/cli/match_job_flags.h"
#include "plugin/mpi_match.h"
#include "plugin/pipeline.h"
#include "plugin/cli/matcher_flags.h"
#include "plugin/network_match_source.h"
#include "plugin/cli/visualization.h"
#include "plugin/cli/summary_stream.h"

namespace cgmatch {
namespace {

struct MatchPairFlags {
  MatchPairOptions options;
  std::string visualize;
};

void RunMatchPair(MatchPairFlags flags) {
  flags.options.confidence_maps = !flags.visualize.empty();
  const MatchPairResult r = WithCliProgress([&](const StepCallbacks& c) { return MatchImagePair(flags.options, c); });
  if (!flags.visualize.empty()) WriteMatchVisualization(flags.visualize, r.image0, r.image1, r.matches);
  const std::string& output = flags.options.output;
  std::FILE* summary = SummaryStream(output);
  std::fprintf(summary, "%s: %zu matches (%s)", output.c_str(), r.matches.scores.size(), r.matcher.c_str());
  if (flags.options.matcher.rotations.size() > 1) {
    std::fprintf(summary, ", second image best at %d degrees", r.matches.rotation_deg);
  }
  if (r.matches.relative_scale != 1) std::fprintf(summary, ", best with relative scale %g", r.matches.relative_scale);
  std::fprintf(summary, "\n");
}

struct MatchFlags {
  std::string database_path, image_path, pairs_path, shard, output;
  double cache_mb = kDefaultFeatureCacheBytes >> 20;
  std::optional<PairSelection> covisibility;  // Set by --min_covisibility or --keep_top_k.
  std::string confidence_output;
  ImageOptionFlags image;
  MatchImportOptions job;
  MatcherOptions matcher;
};

// `match --shard K/N --output FILE`: this machine's part of the job, as raw matches.
void RunMatchShard(const MatchFlags& flags) {
  if (flags.output.empty() || !flags.database_path.empty()) {
    throw std::invalid_argument("--shard writes raw matches to --output, not a database (merge the shards' files with "
                                "`cgmatch database merge-shards`)");
  }
  MatchShardOptions options;
  options.image_path = flags.image_path;
  options.pairs_path = flags.pairs_path;
  options.shard = ParsePairShard(flags.shard);
  options.output_path = flags.output;
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.matcher = flags.matcher;
  const auto result = WithCliProgress([&](const StepCallbacks& c) { return MatchShardIntoRawFile(options, c); });
  std::printf("matcher: %s\n", result.matcher.c_str());
  std::printf("shard %s: %zu of %zu pairs, %zu raw matches -> %s; backbone runs: %zu\n", flags.shard.c_str(),
              result.num_pairs, result.num_job_pairs, result.num_matches, flags.output.c_str(), result.num_backbone_runs);
}

MatchImagesOptions MatchOptionsOf(const MatchFlags& flags) {
  MatchImagesOptions options;
  options.database_path = flags.database_path;
  options.image_path = flags.image_path;
  options.pairs_path = flags.pairs_path;
  options.images = flags.image.ToOptions();
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.job = flags.job;
  options.matcher = flags.matcher;
  options.covisibility = flags.covisibility;
  options.confidence_output = flags.confidence_output;
  return options;
}

void PrintMatchResult(const MatchImagesResult& result, bool pruned) {
  for (const auto& why : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
  std::printf("matcher: %s\n", result.matcher.c_str());
  if (pruned) {
    std::printf("co-visibility: %zu pairs scored in this run, %zu left out\n", result.num_pairs_scored,
                result.num_pairs_pruned);
  }
  PrintStats(result.stats);
  std::printf("backbone runs: %zu for %zu images\n", result.num_backbone_runs, result.num_images);
}

// `mpirun -np N cgmatch match ...` (plugin/mpi_match.h): rank 0 writes the database and
// prints; the other ranks match and say nothing.
void RunMatchOnRanks(const MatchFlags& flags) {
  if (!flags.shard.empty()) {
    throw std::invalid_argument("--shard splits a job over machines without MPI; under an MPI launcher the ranks "
                                "share the job (give --database_path)");
  }
  const MpiRanks ranks;
  CliProgress progress(ranks.rank() == 0);
  const RankMatchResult result = MatchImagesOnRanks(ranks, [&] { return MatchOptionsOf(flags); }, progress.Callbacks());
  if (ranks.rank() != 0) {
    if (result.stopped) throw FailedQuietly{};
    return;
  }
  progress.Finish();
  PrintMatchResult(result.job, false);
  std::printf("ranks: %d (rank 0 matched %zu pairs)\n", ranks.size(), result.num_pairs_matched);
}

void RunMatch(const MatchFlags& flags) {
  if (flags.shard.empty() && flags.database_path.empty()) {
    throw std::invalid_argument("--database_path is required (or --shard with --output)");
  }
  if ((flags.covisibility || !flags.confidence_output.empty()) && (!flags.shard.empty() || LaunchedByMpiLauncher())) {
    throw std::invalid_argument("--min_covisibility, --keep_top_k and --export_confidence run on one machine's job; "
                                "for a job split over machines or ranks, prune or export with `cgmatch pairs prune`");
  }
  if (LaunchedByMpiLauncher()) return RunMatchOnRanks(flags);
  if (flags.shard.empty()) {
    const MatchImagesOptions options = MatchOptionsOf(flags);
    const auto result = WithCliProgress([&](const StepCallbacks& c) { return MatchImagesIntoDatabase(options, c); });
    return PrintMatchResult(result, flags.covisibility.has_value());
  }
  RunMatchShard(flags);
}

struct MergeShardsFlags {
  MergeShardsOptions options;
  ImageOptionFlags image;
};

}  // namespace

void RegisterMatchCommands(CLI::App& app) {
  auto pair_flags = std::make_shared<MatchPairFlags>();
  auto* pair = app.add_subcommand("match-pair", "Match two images; write x0 y0 x1 y1 confidence per line");
  pair->add_option("image0", pair_flags->options.image0, "First image")->required();
  pair->add_option("image1", pair_flags->options.image1, "Second image")->required();
  pair->add_option("--output", pair_flags->options.output, "Raw matches text file (COLMAP pixel coordinates; - : standard output)")->required();
  pair->add_option("--visualize", pair_flags->visualize, "PNG with the matches and both confidence maps");
  pair->add_option("--confidence_output", pair_flags->options.confidence_output,
                   "HDF5 file with both confidence maps and the co-visibility score (docs/formats.md)");
  AddMatcherFlags(pair, &pair_flags->options.matcher);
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
  auto* output = match->add_option("--output", flags->output, "Raw matches text file of --shard");
  const size_t before = match->get_options().size();
  AddImageOptionFlags(match, &flags->image);
  AddMatchJobFlags(match, &flags->job);
  // What a shard does not do (images, quantization, the database): given with --shard, these
  // belong to `database merge-shards`, and silently ignoring them would make another database.
  const std::vector<CLI::Option*> options = match->get_options();
  std::vector<const CLI::Option*> database_only(options.begin() + static_cast<std::ptrdiff_t>(before), options.end());
  AddMatcherFlags(match, &flags->matcher);
  auto min_covisibility = std::make_shared<double>(0.0);
  auto keep_top_k = std::make_shared<int>(0);
  auto* min_cov = match->add_option("--min_covisibility", *min_covisibility,
                                    "Score every pair from its confidence maps first and match only those scoring at "
                                    "least this (docs/covisibility.md); the scores are kept in the database");
  auto* top_k = match->add_option("--keep_top_k", *keep_top_k,
                                  "With the same pre-pass, match only each image's K best-scored pairs");
  match->add_option("--export_confidence", flags->confidence_output,
                    "HDF5 file with the matched pairs' confidence maps and scores (docs/formats.md)");
  match->callback([=] {
    if (min_cov->count() > 0 || top_k->count() > 0) flags->covisibility = PairSelection{*min_covisibility, *keep_top_k};
    if (!flags->shard.empty()) {
      for (const CLI::Option* option : database_only) {
        if (option->count() > 0) {
          throw std::invalid_argument(option->get_name() + " applies to the database, not to --shard (give it to "
                                      "`cgmatch database merge-shards`)");
        }
      }
    } else if (output->count() > 0) {
      throw std::invalid_argument("--output is the raw matches file of --shard; without --shard, match writes --database_path");
    }
    RunMatch(*flags);
  });
}

void RegisterMergeShardsCommand(CLI::App* database) {
  auto flags = std::make_shared<MergeShardsFlags>();
  MergeShardsOptions& o = flags->options;
  auto* merge = database->add_subcommand(
      "merge-shards", "One database from the raw matches of `match --shard K/N` runs: the database `match` makes");
  merge->add_option("--database_path", o.database_path, "COLMAP database (created if missing)")->required();
  merge->add_option("--image_path", o.image_path, "Image root (as given to match)")->required();
  merge->add_option("--pairs", o.pairs_path, "The job's pairs file (as given to every shard)")->required();
  merge->add_option("--shards", o.shard_paths, "The shards' raw matches files")->required()->expected(1, -1);
  AddImageOptionFlags(merge, &flags->image);
  AddMatchJobFlags(merge, &o.job);
  merge->callback([=] {
    flags->options.images = flags->image.ToOptions();
    const auto result = WithCliProgress([&](const StepCallbacks& c) { return MergeShards(flags->options, c); });
    for (const auto& why : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
    PrintStats(result.stats);
  });
}

}  // namespace cgmatch
