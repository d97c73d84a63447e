// What a COLMAP database holds, read without changing it (`cgmatch database info`): counts,
// the schema's COLMAP version, the state of a cgmatch match job in it, and SQLite's integrity
// check.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include "db_io/colmap_database.h"
#include "db_io/side_tables.h"

namespace cgmatch {

struct DatabaseSummary {
  SchemaFlavour flavour = SchemaFlavour::kColmap38;
  size_t num_cameras = 0, num_images = 0, num_images_with_keypoints = 0, num_keypoints = 0;
  size_t num_matched_pairs = 0, num_matches = 0, num_verified_pairs = 0;
  std::optional<MatchJobState> job;  // None when no cgmatch job wrote the database.
  std::string integrity;             // "ok", or SQLite's first complaint.
};

// Throws when `path` is not an existing database.
DatabaseSummary SummarizeDatabase(const std::string& path);

// "COLMAP 3.8 (image pose priors in images)", ...
std::string ToString(SchemaFlavour flavour);

}  // namespace cgmatch
