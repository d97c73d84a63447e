// Geometric verification, triangulation with known poses and incremental mapping, all
// through the linked COLMAP library on a database cgmatch wrote (hloc's flow with pycolmap).
#pragma once

#include <string>

#include "db_io/colmap_database.h"

namespace cgmatch {

struct ModelStats {
  size_t num_images = 0;
  size_t num_registered = 0;
  size_t num_points = 0;
  double mean_track_length = 0;
  double mean_reprojection_error = 0;
};

struct VerificationOptions {
  double max_error = 4.0;   // Pixels: RANSAC threshold, or the epipolar bound with known poses.
  int min_num_inliers = 15; // COLMAP's TwoViewGeometry::Options default.
  void Check() const;
};

struct VerificationStats {
  size_t num_pairs = 0;
  size_t num_verified = 0;  // Pairs with at least min_num_inliers inliers.
  size_t num_matches = 0;
  size_t num_inliers = 0;
};

// COLMAP's two-view geometry estimation (E when both cameras have a focal prior, else F /
// H, as `colmap matches_importer`) on every matched pair; writes two_view_geometries.
VerificationStats VerifyPairs(ColmapDatabase* database, const VerificationOptions& options);

// hloc's known-pose verification: a match is an inlier when its epipolar distance under the
// reference model's relative pose is within max_error pixels in both images.
VerificationStats VerifyPairsWithKnownPoses(ColmapDatabase* database, const std::string& reference_path,
                                            const VerificationOptions& options);

struct TriangulationOptions {
  bool refine_intrinsics = false;      // Intrinsics stay fixed by default (hloc).
  bool ignore_two_view_tracks = true;  // COLMAP's default; false keeps points seen twice.
  int min_num_matches = 15;
  void Check() const;
};

// COLMAP's point triangulator with the poses of `reference_path` (its points are
// discarded), then the bundle adjustment COLMAP runs there; writes a binary model.
ModelStats TriangulateWithKnownPoses(const std::string& database_path, const std::string& reference_path,
                                     const std::string& image_path, const std::string& output_path,
                                     const TriangulationOptions& options);

struct MapperOptions {
  int num_threads = -1;
  int min_num_matches = 15;
  int min_model_size = 10;  // COLMAP's Mapper.min_model_size: smaller models are discarded.
  // COLMAP refines focal lengths and distortion in bundle adjustment by default; with known
  // calibration (the database's cameras hold it) keeping them fixed is what a user wants.
  bool refine_intrinsics = true;
  // Image registration needs this many 2D-3D inliers (COLMAP's default 30). Semi-dense
  // matches quantized into keypoints give shorter tracks than detected features, so a
  // sparse ring of views may see fewer triangulated points per new image.
  int abs_pose_min_num_inliers = 30;
  void Check() const;
};

// COLMAP's incremental mapper; writes output_path/0, /1, ... and returns the largest model's stats.
ModelStats MapFromScratch(const std::string& database_path, const std::string& image_path,
                          const std::string& output_path, const MapperOptions& options);

// Statistics of a model on disk (as `colmap model_analyzer`).
ModelStats AnalyzeModel(const std::string& model_path);

}  // namespace cgmatch
