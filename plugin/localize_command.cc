#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "localization/image_files.h"
#include "localization/localization_log.h"
#include "localization/query_localizer.h"
#include "plugin/commands.h"
#include "plugin/matcher_flags.h"
#include "plugin/network_match_source.h"
#include "plugin/progress_bar.h"

namespace cgmatch {
namespace {

struct LocalizeFlags {
  std::string reference_path, queries_path, pairs_path, image_path, output_path, log_path, matches_path;
  bool resume = false;
  double cache_mb = 2048;
  LocalizerOptions localizer;
  MatcherOptions matcher;
};

// The network reads the query images; their size must be the one the intrinsics describe,
// or every 2D-3D correspondence would be in the wrong pixel frame. Checked for all queries
// before any matching (a bad list fails in seconds, not hours into a run), at the price of
// decoding each query image once more than the matcher does.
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

void RunLocalize(const LocalizeFlags& flags) {
  const auto queries = ReadQueryList(flags.queries_path);
  const QueryLocalizer localizer(flags.reference_path, flags.localizer);
  std::set<std::string> known;
  for (const auto& q : queries) known.insert(q.name);
  for (const auto& name : localizer.ImageNames()) known.insert(name);
  const auto retrieved = RetrievedImages(queries, ReadPairsFile(flags.pairs_path, known), localizer, flags.pairs_path);

  std::unique_ptr<Matcher> matcher;
  std::unique_ptr<MatchSource> source;
  if (!flags.matches_path.empty()) {
    source = std::make_unique<TextMatchSource>(flags.matches_path);
  } else {
    if (flags.image_path.empty()) throw std::invalid_argument("--image_path is needed to match with the network");
    CheckQueryImageSizes(queries, flags.image_path);
    matcher = std::make_unique<Matcher>(ResolveMatcherOptions(flags.matcher));
    std::printf("matcher: %s\n", matcher->Describe().c_str());
    source = std::make_unique<NetworkMatchSource>(*matcher, flags.image_path,
                                                  static_cast<size_t>(flags.cache_mb * (1 << 20)));
  }

  const std::string log_path = flags.log_path.empty() ? flags.output_path + "_log.csv" : flags.log_path;
  std::map<std::string, QueryResult> done;
  if (flags.resume && std::filesystem::exists(log_path)) {
    for (auto& r : LocalizationLog::Read(log_path)) done[r.name] = std::move(r);
  }
  LocalizationLog log(log_path, flags.resume);
  ProgressBar bar("localizing", "queries");
  size_t num_localized = 0, num_fallback = 0, num_without_pose = 0;
  std::vector<std::pair<std::string, CameraPose>> poses;
  for (size_t i = 0; i < queries.size(); ++i) {
    auto it = done.find(queries[i].name);
    if (it == done.end()) {
      QueryResult r = localizer.Localize(queries[i], retrieved[i], *source, [](const std::string& w) {
        std::fprintf(stderr, "\ncgmatch: warning: %s\n", w.c_str());
      });
      log.Append(r);
      it = done.emplace(r.name, std::move(r)).first;
    }
    const QueryResult& r = it->second;
    if (!r.has_pose) {
      ++num_without_pose;
      std::fprintf(stderr, "\ncgmatch: warning: query '%s' has no retrieved image: no pose\n", r.name.c_str());
    } else {
      (r.used_fallback ? num_fallback : num_localized) += 1;
      poses.emplace_back(r.name, r.pose);
    }
    bar.Update(i + 1, queries.size());
  }
  bar.Finish();
  // Written whole and renamed into place: a reader never sees a half-written pose file.
  const std::string partial = flags.output_path + ".partial";
  WritePoses(partial, poses);
  std::filesystem::rename(partial, flags.output_path);
  std::printf("%zu queries: %zu localized, %zu with the top-1 fallback pose, %zu without a pose\n", queries.size(),
              num_localized, num_fallback, num_without_pose);
  std::printf("poses: %s\nlog: %s\n", flags.output_path.c_str(), log_path.c_str());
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
