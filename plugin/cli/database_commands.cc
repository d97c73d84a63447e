#include <cstdio>

#include "db_io/database_summary.h"
#include "plugin/cli/cli_progress.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/image_options.h"
#include "plugin/database_step.h"

namespace cgmatch {
namespace {

void PrintSummary(const std::string& path, const DatabaseSummary& s) {
  std::printf("database: %s\n", path.c_str());
  std::printf("schema: %s\n", ToString(s.flavour).c_str());
  std::printf("cameras: %zu\n", s.num_cameras);
  std::printf("images: %zu (%zu with keypoints)\n", s.num_images, s.num_images_with_keypoints);
  std::printf("keypoints: %zu\n", s.num_keypoints);
  std::printf("matched pairs: %zu (%zu matches)\n", s.num_matched_pairs, s.num_matches);
  std::printf("verified pairs: %zu\n", s.num_verified_pairs);
  if (s.job) {
    std::printf("cgmatch job: %s (%zu pairs staged)\n", s.job->complete ? "complete" : "interrupted, --resume it",
                s.job->num_staged_pairs);
  }
  std::printf("integrity: %s\n", s.integrity.c_str());
}

struct CreateFlags {
  CreateDatabaseOptions options;
  ImageOptionFlags image;
};

}  // namespace

void RegisterDatabaseCommands(CLI::App& app) {
  auto* database = app.add_subcommand("database", "Create or inspect a COLMAP database");
  database->require_subcommand(1);

  auto flags = std::make_shared<CreateFlags>();
  auto* create = database->add_subcommand(
      "create", "Create a database with the images of --image_path, or the cameras/images of --reference_path");
  create->add_option("--database_path", flags->options.database_path, "COLMAP database (created if missing)")->required();
  auto* images = create->add_option("--image_path", flags->options.image_path, "Root folder of the images");
  create->add_option("--reference_path", flags->options.reference_path,
                     "COLMAP model whose camera and image ids the database takes (hloc's create_db_from_model)")
      ->excludes(images);
  AddImageOptionFlags(create, &flags->image);
  create->callback([=] {
    flags->options.images = flags->image.ToOptions();
    const auto result = WithCliProgress([&](const StepCallbacks& c) { return CreateDatabase(flags->options, c); });
    for (const auto& s : result.skipped_images) std::fprintf(stderr, "cgmatch: warning: skipped %s\n", s.c_str());
    std::printf("%s: %zu cameras, %zu images\n", flags->options.database_path.c_str(), result.num_cameras,
                result.num_images);
  });

  RegisterMergeShardsCommand(database);
  auto* info = database->add_subcommand("info", "Counts, schema flavour, job state and integrity of a database");
  auto info_path = std::make_shared<std::string>();
  info->add_option("--database_path", *info_path, "COLMAP database")->required();
  info->callback([=] { PrintSummary(*info_path, SummarizeDatabase(*info_path)); });
}

}  // namespace cgmatch
