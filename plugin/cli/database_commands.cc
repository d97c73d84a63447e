#include <cstdio>
#include <sstream>

#include "db_io/colmap_database.h"
#include "localization/image_files.h"
#include "localization/reference_model.h"
#include "plugin/cli/commands.h"
#include "plugin/new_database_guard.h"
#include "plugin/cli/image_options.h"

namespace cgmatch {
namespace {

const char* FlavourName(SchemaFlavour flavour) {
  switch (flavour) {
    case SchemaFlavour::kColmap38:
      return "COLMAP 3.8 (image pose priors in images)";
    case SchemaFlavour::kColmap39to311:
      return "COLMAP 3.9-3.11 (pose_priors table)";
    case SchemaFlavour::kColmap4:
      return "COLMAP 4 (rigs and frames)";
  }
  return "?";
}

void PrintInfo(const std::string& path) {
  ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
  size_t num_keypoints = 0, images_with_keypoints = 0;
  for (const auto& image : db.ReadImages()) {
    const size_t n = db.NumKeypoints(image.image_id);
    num_keypoints += n;
    images_with_keypoints += db.ExistsKeypoints(image.image_id) ? 1 : 0;
  }
  size_t num_matches = 0;
  {
    SqliteStatement stmt(db.connection(), "SELECT coalesce(sum(rows), 0) FROM matches;");
    stmt.Step();
    num_matches = static_cast<size_t>(stmt.ColumnInt64(0));
  }
  std::printf("database: %s\n", path.c_str());
  std::printf("schema: %s\n", FlavourName(db.Flavour()));
  std::printf("cameras: %zu\n", db.CountRows("cameras"));
  std::printf("images: %zu (%zu with keypoints)\n", db.CountRows("images"), images_with_keypoints);
  std::printf("keypoints: %zu\n", num_keypoints);
  std::printf("matched pairs: %zu (%zu matches)\n", db.CountRows("matches"), num_matches);
  std::printf("verified pairs: %zu\n", db.NumVerifiedPairs());
  if (db.connection().TableExists("cgmatch_job")) {
    SqliteStatement stmt(db.connection(), "SELECT complete FROM cgmatch_job WHERE id = 1;");
    if (stmt.Step()) {
      std::printf("cgmatch job: %s (%zu pairs staged)\n", stmt.ColumnInt64(0) ? "complete" : "interrupted, --resume it",
                  db.CountRows("cgmatch_staged_matches"));
    }
  }
  std::printf("integrity: %s\n", db.connection().IntegrityCheck().c_str());
}

}  // namespace

void RegisterDatabaseCommands(CLI::App& app) {
  auto* database = app.add_subcommand("database", "Create or inspect a COLMAP database");
  database->require_subcommand(1);

  auto* create = database->add_subcommand(
      "create", "Create a database with the images of --image_path, or the cameras/images of --reference_path");
  auto database_path = std::make_shared<std::string>();
  auto image_path = std::make_shared<std::string>();
  auto reference_path = std::make_shared<std::string>();
  auto image_options = std::make_shared<ImageOptionFlags>();
  create->add_option("--database_path", *database_path, "COLMAP database (created if missing)")->required();
  create->add_option("--image_path", *image_path, "Root folder of the images");
  create->add_option("--reference_path", *reference_path,
                     "COLMAP model whose camera and image ids the database takes (hloc's create_db_from_model)");
  AddImageOptionFlags(create, image_options.get());
  create->callback([=] {
    NewDatabaseGuard guard(*database_path);
    ColmapDatabase db(*database_path, ColmapDatabase::Mode::kCreateIfMissing);
    guard.Watch(db);
    if (!reference_path->empty()) {
      AddModelToDatabase(&db, ReadReferenceModel(*reference_path));
    } else if (!image_path->empty()) {
      const auto result = AddImagesWithProgress(&db, *image_path, ListImages(*image_path), image_options->ToOptions());
      for (const auto& s : result.skipped) std::fprintf(stderr, "cgmatch: warning: skipped %s\n", s.c_str());
    } else {
      throw std::invalid_argument("database create needs --image_path or --reference_path");
    }
    std::printf("%s: %zu cameras, %zu images\n", database_path->c_str(), db.CountRows("cameras"),
                db.CountRows("images"));
  });

  RegisterMergeShardsCommand(database);
  auto* info = database->add_subcommand("info", "Counts, schema flavour, job state and integrity of a database");
  auto info_path = std::make_shared<std::string>();
  info->add_option("--database_path", *info_path, "COLMAP database")->required();
  info->callback([=] { PrintInfo(*info_path); });
}

}  // namespace cgmatch
