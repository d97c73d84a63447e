#include "plugin/database_step.h"

#include <stdexcept>

#include "db_io/colmap_database.h"
#include "localization/reference_model.h"
#include "plugin/new_database_guard.h"

namespace cgmatch {

CreateDatabaseResult CreateDatabase(const CreateDatabaseOptions& options, const StepCallbacks& callbacks) {
  if (options.image_path.empty() == options.reference_path.empty()) {
    throw std::invalid_argument("database create needs --image_path or --reference_path (one of them)");
  }
  options.images.Check();
  NewDatabaseGuard guard(options.database_path);
  ColmapDatabase db(options.database_path, ColmapDatabase::Mode::kCreateIfMissing);
  guard.Watch(db);
  CreateDatabaseResult result;
  if (!options.reference_path.empty()) {
    AddModelToDatabase(&db, ReadReferenceModel(options.reference_path));
  } else {
    result.skipped_images =
        AddImagesToDatabase(&db, options.image_path, ListImages(options.image_path), options.images,
                            [&](size_t done, size_t total) {
                              if (callbacks.progress) callbacks.progress(PipelineStage::kReadingImages, done, total);
                            })
            .skipped;
  }
  result.num_cameras = db.CountRows("cameras");
  result.num_images = db.CountRows("images");
  return result;
}

}  // namespace cgmatch
