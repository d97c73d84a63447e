// hloc's features.h5 + matches.h5 -> a COLMAP database, as they are: hloc's keypoints
// (its match_dense output is already quantized; a sparse extractor's keypoints are its own)
// and hloc's matches0, with their scores. This is what hloc's own COLMAP import does, so
// `cgmatch match` + `export-hloc` + this import gives back the same database.
//
// One transaction per image and per pair. With --resume an image that already holds exactly
// the file's keypoints, and a pair that holds exactly its matches, are kept (a killed import
// resumes to the same database); anything else in the way is an error, or replaced with
// --overwrite.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/match_import_job.h"
#include "db_io/side_tables.h"
#include "db_io/pairs.h"

namespace cgmatch {

// A pair's matches in the pair's orientation (hloc finds the pair either way round),
// checked against the two images' keypoint counts. Throws PairSourceError naming the
// file and pair.
AssignedMatches ReadHlocPairMatches(const HlocMatchesFile& file, const ImagePair& pair, size_t num_keypoints0,
                                    size_t num_keypoints1);

// options: resume, overwrite and skip_failed_pairs as for MatchImportJob (the quantizer
// options do not apply). All images of `pairs` must be in the database.
MatchImportStats ImportHlocFiles(ColmapDatabase* database, const std::string& features_path,
                                 const std::string& matches_path, const std::vector<ImagePair>& pairs,
                                 const MatchImportOptions& options,
                                 const std::function<void(size_t, size_t)>& progress = {},
                                 const std::function<void(const std::string&)>& warn = {});

}  // namespace cgmatch
