// COLMAP's on-disk conventions: pair ids and the row-major blobs of keypoints, matches
// and geometry matrices.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "db_io/points.h"

namespace cgmatch {

using image_t = uint32_t;
using camera_t = uint32_t;
using pair_id_t = uint64_t;

// COLMAP's limit on image ids (images.image_id CHECK constraint).
constexpr uint64_t kMaxNumImages = 2147483647;

// pair_id = kMaxNumImages * min(id1, id2) + max(id1, id2), as COLMAP's Database.
pair_id_t ImagePairToPairId(image_t image_id1, image_t image_id2);
std::pair<image_t, image_t> PairIdToImagePair(pair_id_t pair_id);
// True when COLMAP stores the pair as (id2, id1) and the match columns must be swapped.
inline bool SwapImagePair(image_t image_id1, image_t image_id2) { return image_id1 > image_id2; }

// A row-major matrix blob as COLMAP stores it (rows, cols, data).
struct Blob {
  int64_t rows = 0;
  int64_t cols = 0;
  std::vector<uint8_t> data;
};

Blob KeypointsToBlob(const std::vector<Keypoint>& keypoints);
// Accepts COLMAP's 2, 4 and 6 column keypoints (x, y, then scale/orientation or an affine
// shape); only x and y are returned. `what` names the row in errors.
std::vector<Keypoint> KeypointsFromBlob(const Blob& blob, const std::string& what);

Blob MatchesToBlob(const std::vector<FeatureMatch>& matches);
std::vector<FeatureMatch> MatchesFromBlob(const Blob& blob, const std::string& what);

std::vector<uint8_t> DoublesToBytes(const std::vector<double>& values);
std::vector<double> DoublesFromBytes(const std::vector<uint8_t>& bytes, const std::string& what);

}  // namespace cgmatch
