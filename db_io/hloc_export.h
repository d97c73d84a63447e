// A COLMAP database -> hloc's features.h5 and matches.h5 (the `export-hloc` step).
#pragma once

#include <cstddef>
#include <string>

namespace cgmatch {

struct HlocExportResult {
  std::string features_path, matches_path;
  size_t num_images = 0;  // Images with keypoints.
  size_t num_pairs = 0;   // Pairs with a matches row (zero-match pairs included).
};

// Writes output_path/features.h5 and output_path/matches.h5. Scores come from the tables
// cgmatch keeps beside COLMAP's; keypoints or matches from other tools get scores of 1.
// Both files are built under temporary names and renamed into place only when both are
// complete: a failed or killed export leaves the previous files (or none), and a rerun
// writes them anew.
HlocExportResult ExportHloc(const std::string& database_path, const std::string& output_path);

}  // namespace cgmatch
