// Localization inputs and outputs in the Aachen / hloc text formats:
//  - query lists with intrinsics, one query per line: `name MODEL W H params...`
//    (`*_queries_with_intrinsics.txt`; COLMAP camera model names and parameter order);
//  - pose files, one pose per line: `name qw qx qy qz tx ty tz`, world-to-camera (the
//    Aachen submission format that hloc writes).
// Both read with line-numbered errors and reject duplicate names.
#pragma once

#include <array>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "db_io/camera_models.h"

namespace cgmatch {

class QueryListParseError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct QueryWithIntrinsics {
  std::string name;
  Camera camera;  // camera_id 0; has_prior_focal_length true (the focal is given).
};

std::vector<QueryWithIntrinsics> ParseQueryList(const std::string& text, const std::string& source_name);
std::vector<QueryWithIntrinsics> ReadQueryList(const std::string& path);
void WriteQueryList(const std::string& path, const std::vector<QueryWithIntrinsics>& queries);

// The first field of every line: a plain list of image names, or a query list (the
// Aachen evaluation subsets come in both forms). Duplicates are an error.
std::vector<std::string> ReadNameList(const std::string& path);

struct CameraPose {
  std::array<double, 4> qvec{1, 0, 0, 0};  // w, x, y, z; world-to-camera rotation.
  std::array<double, 3> tvec{0, 0, 0};     // world-to-camera translation.
};

// Name -> pose. Quaternions are normalized on reading; a zero quaternion is an error.
std::map<std::string, CameraPose> ParsePoses(const std::string& text, const std::string& source_name);
std::map<std::string, CameraPose> ReadPoses(const std::string& path);
// One line per entry, in the given order, with 17 significant digits (round trips exactly).
void WritePoses(const std::string& path, const std::vector<std::pair<std::string, CameraPose>>& poses);

}  // namespace cgmatch
