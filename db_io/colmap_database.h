// A COLMAP database (SQLite) read and written with COLMAP 3.8's layout, without linking
// COLMAP. Works on databases created by newer COLMAP too (3.10-4.x: pose_priors,
// rigs/frames/frame_data, extra columns): tables and rows cgmatch does not own are never
// dropped or rewritten.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "db_io/blob.h"
#include "db_io/camera_models.h"
#include "db_io/sqlite_handle.h"

namespace cgmatch {

struct ImageRecord {
  image_t image_id = 0;
  std::string name;  // Relative to the image root, '/'-separated, as COLMAP stores it.
  camera_t camera_id = 0;
};

// COLMAP's TwoViewGeometry::ConfigurationType values.
enum class TwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,
  kCalibrated = 2,
  kUncalibrated = 3,
  kPlanar = 4,
  kPanoramic = 5,
  kPlanarOrPanoramic = 6,
  kWatermark = 7,
  kMultiple = 8,
};

struct TwoViewGeometry {
  TwoViewConfig config = TwoViewConfig::kUndefined;
  std::vector<FeatureMatch> inlier_matches;
  // Row-major 3x3 matrices and the relative pose (image1 -> image2, qw qx qy qz / t).
  std::array<double, 9> F{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 9> E{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 9> H{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 4> qvec{1, 0, 0, 0};
  std::array<double, 3> tvec{0, 0, 0};

  // The geometry of the swapped pair (image2, image1): F^T, E^T, H^-1, inverse pose.
  TwoViewGeometry Inverted() const;
};

enum class SchemaFlavour {
  kColmap38,       // images carry prior_q*/prior_t* columns.
  kColmap39to311,  // pose priors in their own table.
  kColmap4,        // rigs/frames: every image belongs to a frame.
};

class ColmapDatabase {
 public:
  enum class Mode { kOpenExisting, kCreateIfMissing };

  // Creating adds COLMAP 3.8's tables where they do not exist; opening checks that the
  // file is a COLMAP database.
  ColmapDatabase(const std::string& path, Mode mode);

  SchemaFlavour Flavour() const { return flavour_; }
  // Whether this object created the file (rather than opening one that was there, or that
  // another process created at the same moment).
  bool created() const { return created_; }
  const std::string& path() const { return db_.path(); }
  SqliteConnection& connection() { return db_; }
  const SqliteConnection& connection() const { return db_; }

  // `camera.camera_id` != 0 keeps that id (databases built from a reference model).
  camera_t AddCamera(const Camera& camera);
  std::vector<Camera> ReadCameras() const;
  std::optional<Camera> ReadCamera(camera_t camera_id) const;

  // `image_id` != 0 keeps that id. In COLMAP 4 databases the image also gets its frame.
  image_t AddImage(const std::string& name, camera_t camera_id, image_t image_id = 0);
  std::optional<ImageRecord> FindImage(const std::string& name) const;
  std::vector<ImageRecord> ReadImages() const;

  bool ExistsKeypoints(image_t image_id) const;
  void WriteKeypoints(image_t image_id, const std::vector<Keypoint>& keypoints);
  std::vector<Keypoint> ReadKeypoints(image_t image_id) const;
  size_t NumKeypoints(image_t image_id) const;

  // Matches between image_id1 and image_id2, columns swapped as COLMAP does when
  // image_id1 > image_id2 so that either order reads back the same.
  void WriteMatches(image_t image_id1, image_t image_id2, const std::vector<FeatureMatch>& matches);
  std::vector<FeatureMatch> ReadMatches(image_t image_id1, image_t image_id2) const;
  bool ExistsMatches(image_t image_id1, image_t image_id2) const;
  std::vector<std::pair<image_t, image_t>> ReadMatchedPairs() const;

  void WriteTwoViewGeometry(image_t image_id1, image_t image_id2, const TwoViewGeometry& geometry);
  std::optional<TwoViewGeometry> ReadTwoViewGeometry(image_t image_id1, image_t image_id2) const;
  size_t NumVerifiedPairs() const;

  // Removes an image's keypoints and descriptors and every match and two-view geometry
  // that refers to them (their indices would be meaningless afterwards).
  void DeleteFeatures(image_t image_id);

  size_t CountRows(const std::string& table) const;

 private:
  void CreateSchema();
  void DetectFlavour();
  void AddFrameForImage(image_t image_id, camera_t camera_id);

  bool created_;  // Declared before db_: the creation comes first.
  SqliteConnection db_;
  SchemaFlavour flavour_ = SchemaFlavour::kColmap38;
};

}  // namespace cgmatch
