#include <cstdio>
#include <memory>

#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/matcher_flags.h"
#include "plugin/pipeline.h"

namespace cgmatch {
namespace {

struct LocalizeFlags {
  std::string reference_path, queries_path, pairs_path, image_path, output_path, log_path, matches_path;
  bool resume = false;
  double cache_mb = 2048;
  LocalizerOptions localizer;
  MatcherOptions matcher;
};

void RunLocalize(const LocalizeFlags& flags) {
  LocalizeOptions options;
  options.reference_path = flags.reference_path;
  options.queries_path = flags.queries_path;
  options.pairs_path = flags.pairs_path;
  options.image_path = flags.image_path;
  options.log_path = flags.log_path.empty() ? flags.output_path + "_log.csv" : flags.log_path;
  options.resume = flags.resume;
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.localizer = flags.localizer;
  options.matcher = flags.matcher;
  std::unique_ptr<TextMatchSource> given;
  if (!flags.matches_path.empty()) {
    given = std::make_unique<TextMatchSource>(flags.matches_path);
    options.matches = given.get();
  } else if (flags.image_path.empty()) {
    throw std::invalid_argument("--image_path is needed to match with the network");
  }
  CliProgress progress;
  const LocalizeResult result = LocalizeQueries(options, progress.Callbacks());
  progress.Finish();
  if (!result.matcher.empty()) std::printf("matcher: %s\n", result.matcher.c_str());
  std::vector<std::pair<std::string, CameraPose>> poses;
  for (const auto& r : result.queries) {
    if (r.has_pose) poses.emplace_back(r.name, r.pose);
  }
  // Written whole and renamed into place: a reader never sees a half-written pose file.
  WritePoses(flags.output_path, poses);
  std::printf("%zu queries: %zu localized, %zu with the top-1 fallback pose, %zu without a pose\n",
              result.queries.size(), result.num_localized, result.num_fallback, result.num_without_pose);
  std::printf("poses: %s\nlog: %s\n", flags.output_path.c_str(), options.log_path.c_str());
}

}  // namespace

void RegisterLocalizeCommand(CLI::App& app) {
  auto flags = std::make_shared<LocalizeFlags>();
  auto* cmd = app.add_subcommand("localize", "Localize query images against a triangulated reference model (hloc)");
  cmd->add_option("--reference_path", flags->reference_path, "Model with 3D points (cgmatch triangulate)")->required();
  cmd->add_option("--queries", flags->queries_path, "Query list with intrinsics: name MODEL W H params...")->required();
  cmd->add_option("--pairs", flags->pairs_path, "Retrieval pairs: query db_image per line, best first")->required();
  cmd->add_option("--image_path", flags->image_path, "Folder holding the query and database images");
  cmd->add_option("--output_path", flags->output_path, "Pose file: name qw qx qy qz tx ty tz")->required();
  cmd->add_option("--log_path", flags->log_path, "Per-query CSV log (default: OUTPUT_log.csv)");
  cmd->add_option("--matches_path", flags->matches_path, "Raw matches text instead of the network (query first)");
  cmd->add_flag("--resume", flags->resume, "Skip the queries the log already holds");
  cmd->add_option("--max_error", flags->localizer.max_error, "Absolute pose RANSAC threshold (px)")
      ->capture_default_str();
  cmd->add_option("--snap_radius", flags->localizer.snap_radius, "Database matches snap to map keypoints (px)")
      ->capture_default_str();
  cmd->add_option("--min_num_inliers", flags->localizer.min_num_inliers, "Fewer inliers: use the fallback pose")
      ->capture_default_str();
  cmd->add_flag("--skip_failed_pairs", flags->localizer.skip_failed_pairs, "Report unreadable pairs and go on");
  cmd->add_option("--cache_mb", flags->cache_mb, "Feature cache size")->capture_default_str();
  AddMatcherFlags(cmd, &flags->matcher);
  cmd->callback([=] { RunLocalize(*flags); });
}

}  // namespace cgmatch
