// `cgmatch reconstruct`: SfM from a folder of images in one command (plugin/reconstruct.h).
#include <cstdio>
#include <memory>

#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/image_options.h"
#include "plugin/cli/matcher_flags.h"
#include "plugin/reconstruct.h"

namespace cgmatch {

namespace {

struct ReconstructFlags {
  ReconstructOptions options;
  ImageOptionFlags image{options.images};
  double cache_mb = kDefaultFeatureCacheBytes >> 20;
};

void RunReconstruct(ReconstructFlags flags) {
  ReconstructOptions options = flags.options;
  options.images = flags.image.ToOptions();
  options.cache_bytes = static_cast<size_t>(flags.cache_mb * (1 << 20));
  options.matcher = ResolveMatcherOptions(options.matcher);
  CliProgress progress;
  const ReconstructResult r = Reconstruct(options, progress.Callbacks(), [](const std::string& stage) {
    std::fprintf(stderr, "reconstruct: %s\n", stage.c_str());
  });
  progress.Finish();
  for (const auto& why : r.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped image %s\n", why.c_str());
  if (!r.matcher.empty()) std::printf("matcher: %s\n", r.matcher.c_str());
  std::printf("images: %zu, pairs (%s): %zu listed, %zu matched", r.num_images, r.pair_strategy.c_str(), r.num_pairs,
              r.num_pairs_matched);
  if (r.verification.num_pairs) std::printf(", %zu verified", r.verification.num_verified);
  std::printf("\n");
  for (size_t i = 0; i < r.models.size(); ++i) {
    const ModelStats& s = r.models[i];
    std::printf("model %s: %zu/%zu images registered, %zu points, mean track length %.3f, mean reprojection error "
                "%.3f px\n",
                r.model_paths[i].c_str(), s.num_registered, r.num_images, s.num_points, s.mean_track_length,
                s.mean_reprojection_error);
  }
  if (r.models.size() > 1) {
    std::printf("the collection broke into %zu models (the first is the largest)\n", r.models.size());
  }
  std::printf("time:");
  for (const auto& stage : r.stages) {
    if (stage.resumed) {
      std::printf(" %s (earlier run)", stage.name.c_str());
    } else {
      std::printf(" %s %.1f s", stage.name.c_str(), stage.seconds);
    }
  }
  std::printf("\n");
}

}  // namespace

void RegisterReconstructCommand(CLI::App& app) {
  auto flags = std::make_shared<ReconstructFlags>();
  auto* cmd = app.add_subcommand(
      "reconstruct", "SfM from a folder of images: database, pairs, match, verify, map (COLMAP's automatic_reconstructor)");
  ReconstructOptions& o = flags->options;
  cmd->add_option("--image_path", o.image_path, "Folder of images")->required();
  cmd->add_option("--output_path", o.output_path, "Output folder: database.db, pairs.txt, sparse/N")->required();
  cmd->add_option("--pairs", o.pairs,
                  "auto (up to --auto_retrieval_above images every pair scored, each image's --keep_top_k best "
                  "matched; above, retrieval), exhaustive, retrieval (each image's --retrieval_num_matched most "
                  "similar), or a pairs file")
      ->capture_default_str();
  cmd->add_option("--keep_top_k", o.keep_top_k, "With --pairs auto: pairs kept per image")->capture_default_str();
  cmd->add_option("--retrieval_num_matched", o.retrieval_num_matched,
                  "With --pairs retrieval (or auto above --auto_retrieval_above images): the most similar images "
                  "paired with each (pairs retrieval's default descriptor)")
      ->capture_default_str();
  cmd->add_option("--auto_retrieval_above", o.auto_retrieval_above,
                  "With --pairs auto: collections of more images are paired by retrieval")
      ->capture_default_str();
  cmd->add_flag("--resume", o.resume, "Continue an interrupted run in --output_path (same options)");
  cmd->add_flag("--refine_keypoints", o.refine_keypoints,
                "Sub-pixel keypoints where their tracks' raw matches agree (as match --refine_keypoints; on by "
                "default, --refine_keypoints=0: the quantized keypoints)")
      ->capture_default_str();
  cmd->add_option("--cache_mb", flags->cache_mb, "Memory cap of the per-image feature cache (MiB)")->capture_default_str();
  cmd->add_option("--min_num_inliers", o.verification.min_num_inliers, "Verification: fewer inliers, unverified")
      ->capture_default_str();
  cmd->add_option("--refine_intrinsics", o.mapper.refine_intrinsics,
                  "1: bundle adjustment refines focal lengths and distortion (COLMAP's default); 0: keep them")
      ->capture_default_str();
  cmd->add_option("--abs_pose_min_num_inliers", o.mapper.abs_pose_min_num_inliers,
                  "2D-3D inliers needed to register an image (COLMAP's default)")
      ->capture_default_str();
  AddImageOptionFlags(cmd, &flags->image);
  AddMatcherFlags(cmd, &o.matcher);
  cmd->callback([flags] { RunReconstruct(*flags); });
}

}  // namespace cgmatch
