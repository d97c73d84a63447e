// `cgmatch demo`: the whole pipeline on a rendered scene with known poses, needing
// nothing downloaded -- render views, match them with the network, quantize into a
// COLMAP database, verify with the known poses, triangulate with COLMAP, localize two
// held-out views against that map and evaluate them Aachen-style.
#include <cstdio>
#include <filesystem>

#include "db_io/pairs.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/localization_log.h"
#include "localization/query_localizer.h"
#include "localization/reference_model.h"
#include "localization/sfm.h"
#include "localization/synthetic/demo_scene.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/match_job_flags.h"
#include "plugin/cli/matcher_flags.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/pipeline.h"

namespace cgmatch {
namespace {
namespace fs = std::filesystem;

struct DemoFlags {
  std::string output_path;
  std::string photo_path;  // Textures from these photos instead of procedural ones.
  int num_views = 8;
  unsigned seed = 0;
  MatcherOptions matcher;
};

void RunDemo(const DemoFlags& flags) {
  if (flags.num_views < 5) throw std::invalid_argument("--num_views must be at least 5");
  const fs::path root(flags.output_path);
  for (const char* stale : {"database.db", "map", "images", "gt_model", "reference"}) fs::remove_all(root / stale);
  const auto names = RenderDemoScene({flags.output_path, flags.photo_path, flags.num_views, flags.seed});
  std::printf("rendered %zu views of a scene with known poses: %s/images\n", names.size(), flags.output_path.c_str());

  const std::vector<std::string> query_names = {names[2], names[names.size() - 3]};
  SplitModel((root / "gt_model").string(), query_names, flags.output_path);
  const std::string reference = (root / "reference").string(), database_path = (root / "database.db").string();
  const std::string images = (root / "images").string(), map = (root / "map").string();

  MatchImagesOptions matching;
  matching.database_path = database_path;
  matching.image_path = images;
  matching.matcher = flags.matcher;
  {
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kCreateIfMissing);
    const ReferenceModel model = ReadReferenceModel(reference);
    AddModelToDatabase(&db, model);
    std::vector<std::string> db_names;
    for (const auto& image : model.images) db_names.push_back(image.record.name);
    matching.pairs = ExhaustivePairs(db_names);
  }
  CliProgress progress;
  const MatchImagesResult matched = MatchImagesIntoDatabase(matching, progress.Callbacks());
  progress.Finish();
  std::printf("matcher: %s\n", matched.matcher.c_str());
  PrintStats(matched.stats);
  {
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
    const VerificationStats v = VerifyPairsWithKnownPoses(&db, reference, {});
    std::printf("verified %zu/%zu pairs, %zu/%zu matches are inliers\n", v.num_verified, v.num_pairs, v.num_inliers,
                v.num_matches);
  }
  const ModelStats m = TriangulateWithKnownPoses(database_path, reference, images, map, {});
  std::printf("map: %zu/%zu images registered, %zu points, mean track length %.3f, mean reprojection error %.3f px\n",
              m.num_registered, m.num_images, m.num_points, m.mean_track_length, m.mean_reprojection_error);

  LocalizeOptions localizing;
  localizing.reference_path = map;
  localizing.queries_path = (root / "queries_with_intrinsics.txt").string();
  localizing.pairs_path = (root / "pairs_loc.txt").string();
  localizing.image_path = images;
  localizing.log_path = (root / "poses.txt_log.csv").string();
  localizing.matcher = flags.matcher;
  CliProgress localize_progress;
  const LocalizeResult localized = LocalizeQueries(localizing, localize_progress.Callbacks());
  localize_progress.Finish();
  std::map<std::string, CameraPose> estimates;
  std::vector<std::pair<std::string, CameraPose>> poses;
  const auto gt = ReadGroundTruthPoses((root / "gt_model").string());
  for (const QueryResult& r : localized.queries) {
    if (!r.has_pose) continue;
    estimates[r.name] = r.pose;
    poses.emplace_back(r.name, r.pose);
    const PoseError e = ComparePoses(r.pose, gt.at(r.name));
    std::printf("query %s: %s, %zu/%zu inliers, position error %.3f m, rotation error %.3f deg\n", r.name.c_str(),
                r.used_fallback ? "top-1 fallback" : "localized", r.num_inliers, r.num_correspondences, e.position,
                e.rotation_deg);
  }
  WritePoses((root / "poses.txt").string(), poses);
  const auto eval = EvaluateLocalization(estimates, gt, {{"all", query_names}}, {});
  std::printf("localized within (0.25 m, 2 deg): %.0f%%, (0.5 m, 5 deg): %.0f%%, (5 m, 10 deg): %.0f%%\n",
              100 * eval[0].recall[0], 100 * eval[0].recall[1], 100 * eval[0].recall[2]);
}

}  // namespace

void RegisterDemoCommand(CLI::App& app) {
  auto flags = std::make_shared<DemoFlags>();
  auto* cmd = app.add_subcommand(
      "demo", "Render a scene, match, quantize, triangulate with COLMAP, localize held-out views, evaluate");
  cmd->add_option("--output_path", flags->output_path, "Folder to write")->required();
  cmd->add_option("--num_views", flags->num_views, "Rendered views (two are held out as queries)")->capture_default_str();
  cmd->add_option("--photo_path", flags->photo_path, "Texture the scene with crops of these photos");
  cmd->add_option("--seed", flags->seed, "Scene seed")->capture_default_str();
  AddMatcherFlags(cmd, &flags->matcher);
  cmd->callback([=] { RunDemo(*flags); });
}

}  // namespace cgmatch
