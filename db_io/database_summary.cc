#include "db_io/database_summary.h"

#include <map>

#include "db_io/sqlite_handle.h"

namespace cgmatch {

std::string ToString(SchemaFlavour flavour) {
  static const std::map<SchemaFlavour, std::string> kNames = {
      {SchemaFlavour::kColmap38, "COLMAP 3.8 (image pose priors in images)"},
      {SchemaFlavour::kColmap39to311, "COLMAP 3.9-3.11 (pose_priors table)"},
      {SchemaFlavour::kColmap4, "COLMAP 4 (rigs and frames)"}};
  const auto it = kNames.find(flavour);
  return it == kNames.end() ? "?" : it->second;
}

DatabaseSummary SummarizeDatabase(const std::string& path) {
  const ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
  DatabaseSummary s;
  s.flavour = db.Flavour();
  for (const auto& image : db.ReadImages()) {
    s.num_keypoints += db.NumKeypoints(image.image_id);
    s.num_images_with_keypoints += db.ExistsKeypoints(image.image_id) ? 1 : 0;
  }
  {
    SqliteStatement stmt(db.connection(), "SELECT coalesce(sum(rows), 0) FROM matches;");
    stmt.Step();
    s.num_matches = static_cast<size_t>(stmt.ColumnInt64(0));
  }
  s.num_cameras = db.CountRows("cameras");
  s.num_images = db.CountRows("images");
  s.num_matched_pairs = db.CountRows("matches");
  s.num_verified_pairs = db.NumVerifiedPairs();
  s.job = ReadMatchJobState(db);
  s.integrity = db.connection().IntegrityCheck();
  return s;
}

}  // namespace cgmatch
