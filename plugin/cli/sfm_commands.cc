#include <cstdio>

#include "localization/reference_model.h"
#include "localization/sfm.h"
#include "plugin/cli/commands.h"

namespace cgmatch {
namespace {

void PrintModel(const std::string& label, const ModelStats& s) {
  std::printf("%s: %zu/%zu images registered, %zu points, mean track length %.3f, mean reprojection error %.3f px\n",
              label.c_str(), s.num_registered, s.num_images, s.num_points, s.mean_track_length,
              s.mean_reprojection_error);
}

}  // namespace

void RegisterSfmCommands(CLI::App& app) {
  auto verify_db = std::make_shared<std::string>();
  auto verify_ref = std::make_shared<std::string>();
  auto verify_opts = std::make_shared<VerificationOptions>();
  auto* verify = app.add_subcommand("verify", "Geometric verification of every matched pair (writes two_view_geometries)");
  verify->add_option("--database_path", *verify_db, "COLMAP database")->required();
  verify->add_option("--reference_path", *verify_ref, "Known poses: epipolar check against this model (hloc)");
  verify->add_option("--max_error", verify_opts->max_error, "Pixels")->capture_default_str();
  verify->add_option("--min_num_inliers", verify_opts->min_num_inliers, "Fewer inliers: unverified")->capture_default_str();
  verify->callback([=] {
    ColmapDatabase db(*verify_db, ColmapDatabase::Mode::kOpenExisting);
    const VerificationStats s = verify_ref->empty() ? VerifyPairs(&db, *verify_opts)
                                                    : VerifyPairsWithKnownPoses(&db, *verify_ref, *verify_opts);
    std::printf("verified %zu/%zu pairs, %zu/%zu matches are inliers\n", s.num_verified, s.num_pairs, s.num_inliers,
                s.num_matches);
  });

  auto tri_db = std::make_shared<std::string>();
  auto tri_ref = std::make_shared<std::string>();
  auto tri_images = std::make_shared<std::string>();
  auto tri_out = std::make_shared<std::string>();
  auto tri_opts = std::make_shared<TriangulationOptions>();
  auto* tri = app.add_subcommand("triangulate", "COLMAP's point triangulator with the poses of a reference model");
  tri->add_option("--database_path", *tri_db, "COLMAP database")->required();
  tri->add_option("--reference_path", *tri_ref, "Model with the known poses")->required();
  tri->add_option("--image_path", *tri_images, "Images (for point colours)");
  tri->add_option("--output_path", *tri_out, "Output model folder")->required();
  tri->add_flag("--refine_intrinsics", tri_opts->refine_intrinsics, "Let bundle adjustment refine the intrinsics");
  tri->add_option("--ignore_two_view_tracks", tri_opts->ignore_two_view_tracks, "COLMAP's default: 1")
      ->capture_default_str();
  tri->callback([=] {
    PrintModel(*tri_out, TriangulateWithKnownPoses(*tri_db, *tri_ref, *tri_images, *tri_out, *tri_opts));
  });

  auto map_db = std::make_shared<std::string>();
  auto map_images = std::make_shared<std::string>();
  auto map_out = std::make_shared<std::string>();
  auto map_opts = std::make_shared<MapperOptions>();
  auto* map = app.add_subcommand("map", "COLMAP's incremental mapper on the database");
  map->add_option("--database_path", *map_db, "COLMAP database (verified pairs)")->required();
  map->add_option("--image_path", *map_images, "Images (for point colours)")->required();
  map->add_option("--output_path", *map_out, "Output folder (models 0, 1, ...)")->required();
  map->add_option("--num_threads", map_opts->num_threads, "-1: all cores")->capture_default_str();
  map->add_option("--min_model_size", map_opts->min_model_size, "Models with fewer images are discarded (COLMAP)")
      ->capture_default_str();
  map->add_option("--refine_intrinsics", map_opts->refine_intrinsics,
                  "1: bundle adjustment refines focal lengths and distortion (COLMAP's default); 0: keep the database's")
      ->capture_default_str();
  map->add_option("--abs_pose_min_num_inliers", map_opts->abs_pose_min_num_inliers,
                  "2D-3D inliers needed to register an image (COLMAP's default)")
      ->capture_default_str();
  map->callback([=] { PrintModel(*map_out + " (largest model)", MapFromScratch(*map_db, *map_images, *map_out, *map_opts)); });

  auto split_model = std::make_shared<std::string>();
  auto split_queries = std::make_shared<std::vector<std::string>>();
  auto split_out = std::make_shared<std::string>();
  auto* split = app.add_subcommand(
      "split-model", "Hold out views of a posed model: reference model, query list with intrinsics, pairs");
  split->add_option("--model_path", *split_model, "Posed COLMAP model (e.g. ground truth)")->required();
  split->add_option("--query_names", *split_queries, "Images to hold out as queries")->required()->delimiter(',');
  split->add_option("--output_path", *split_out, "Writes reference/, queries_with_intrinsics.txt, pairs_loc.txt")
      ->required();
  split->callback([=] {
    SplitModel(*split_model, *split_queries, *split_out);
    std::printf("%s: reference/, queries_with_intrinsics.txt (%zu queries), pairs_loc.txt\n", split_out->c_str(),
                split_queries->size());
  });
}

}  // namespace cgmatch
