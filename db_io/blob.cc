#include "db_io/blob.h"

#include <cstring>
#include <stdexcept>

namespace cgmatch {

pair_id_t ImagePairToPairId(image_t image_id1, image_t image_id2) {
  if (image_id1 > image_id2) std::swap(image_id1, image_id2);
  return kMaxNumImages * static_cast<pair_id_t>(image_id1) + image_id2;
}

std::pair<image_t, image_t> PairIdToImagePair(pair_id_t pair_id) {
  const auto id2 = static_cast<image_t>(pair_id % kMaxNumImages);
  const auto id1 = static_cast<image_t>((pair_id - id2) / kMaxNumImages);
  return {id1, id2};
}

namespace {

template <typename T>
Blob ToBlob(const T* values, size_t rows, size_t cols) {
  Blob blob;
  blob.rows = static_cast<int64_t>(rows);
  blob.cols = static_cast<int64_t>(cols);
  blob.data.resize(rows * cols * sizeof(*values));
  if (!blob.data.empty()) std::memcpy(blob.data.data(), values, blob.data.size());
  return blob;
}

void CheckBlobSize(const Blob& blob, size_t elem_size, const std::string& what) {
  if (blob.rows < 0 || blob.cols < 0 ||
      static_cast<uint64_t>(blob.rows) * static_cast<uint64_t>(blob.cols) * elem_size !=
          blob.data.size()) {
    throw std::runtime_error(what + ": blob of " + std::to_string(blob.data.size()) +
                             " bytes does not hold " + std::to_string(blob.rows) + "x" +
                             std::to_string(blob.cols) + " elements of " +
                             std::to_string(elem_size) + " bytes");
  }
}

}  // namespace

Blob KeypointsToBlob(const std::vector<Keypoint>& keypoints) {
  static_assert(sizeof(Keypoint) == 2 * sizeof(float));
  return ToBlob(reinterpret_cast<const float*>(keypoints.data()), keypoints.size(), 2);
}

std::vector<Keypoint> KeypointsFromBlob(const Blob& blob, const std::string& what) {
  if (blob.rows > 0 && blob.cols != 2 && blob.cols != 4 && blob.cols != 6) {
    throw std::runtime_error(what + ": keypoints have " + std::to_string(blob.cols) +
                             " columns (COLMAP uses 2, 4 or 6)");
  }
  CheckBlobSize(blob, sizeof(float), what);
  std::vector<Keypoint> keypoints(static_cast<size_t>(blob.rows));
  const size_t stride = static_cast<size_t>(blob.cols) * sizeof(float);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    std::memcpy(&keypoints[i], blob.data.data() + i * stride, sizeof(Keypoint));
  }
  return keypoints;
}

Blob MatchesToBlob(const std::vector<FeatureMatch>& matches) {
  static_assert(sizeof(FeatureMatch) == 2 * sizeof(uint32_t));
  return ToBlob(reinterpret_cast<const uint32_t*>(matches.data()), matches.size(), 2);
}

std::vector<FeatureMatch> MatchesFromBlob(const Blob& blob, const std::string& what) {
  if (blob.rows > 0 && blob.cols != 2) {
    throw std::runtime_error(what + ": matches have " + std::to_string(blob.cols) +
                             " columns (expected 2)");
  }
  CheckBlobSize(blob, sizeof(uint32_t), what);
  std::vector<FeatureMatch> matches(static_cast<size_t>(blob.rows));
  if (!matches.empty()) std::memcpy(matches.data(), blob.data.data(), blob.data.size());
  return matches;
}

std::vector<uint8_t> DoublesToBytes(const std::vector<double>& values) {
  std::vector<uint8_t> bytes(values.size() * sizeof(double));
  if (!bytes.empty()) std::memcpy(bytes.data(), values.data(), bytes.size());
  return bytes;
}

std::vector<double> DoublesFromBytes(const std::vector<uint8_t>& bytes, const std::string& what) {
  if (bytes.size() % sizeof(double) != 0) {
    throw std::runtime_error(what + ": " + std::to_string(bytes.size()) +
                             " bytes is not a whole number of float64 values");
  }
  std::vector<double> values(bytes.size() / sizeof(double));
  if (!values.empty()) std::memcpy(values.data(), bytes.data(), bytes.size());
  return values;
}

}  // namespace cgmatch
