#include "localization/sfm.h"

#include "localization/colmap_conversions.h"

#include <base/camera.h>
#include <base/reconstruction.h>
#include <base/reconstruction_manager.h>
#include <controllers/incremental_mapper.h>
#include <estimators/two_view_geometry.h>
#include <exe/sfm.h>
#include <util/option_manager.h>
#include <util/random.h>

#include <filesystem>
#include <stdexcept>

#include "localization/reference_model.h"

namespace cgmatch {
namespace fs = std::filesystem;

void VerificationOptions::Check() const {
  if (!(max_error > 0)) throw std::invalid_argument("max_error must be > 0 px");
  if (min_num_inliers < 1) throw std::invalid_argument("min_num_inliers must be >= 1");
}

void TriangulationOptions::Check() const {
  if (min_num_matches < 1) throw std::invalid_argument("min_num_matches must be >= 1");
}

void MapperOptions::Check() const {
  if (min_num_matches < 1) throw std::invalid_argument("min_num_matches must be >= 1");
  if (min_model_size < 2) throw std::invalid_argument("min_model_size must be >= 2");
  if (abs_pose_min_num_inliers < 4) throw std::invalid_argument("abs_pose_min_num_inliers must be >= 4");
}

namespace {

std::vector<Eigen::Vector2d> Points(const std::vector<Keypoint>& keypoints) {
  std::vector<Eigen::Vector2d> points;
  points.reserve(keypoints.size());
  for (const auto& k : keypoints) points.emplace_back(k.x, k.y);
  return points;
}

template <int R, int C>
void ToRowMajor(const Eigen::Matrix<double, R, C>& m, double* out) {
  for (int r = 0; r < R; ++r) {
    for (int c = 0; c < C; ++c) out[r * C + c] = m(r, c);
  }
}

ModelStats Stats(const colmap::Reconstruction& r) {
  ModelStats s;
  s.num_images = r.NumImages();
  s.num_registered = r.NumRegImages();
  s.num_points = r.NumPoints3D();
  s.mean_track_length = r.ComputeMeanTrackLength();
  s.mean_reprojection_error = r.ComputeMeanReprojectionError();
  return s;
}

struct PairData {
  image_t id1, id2;
  Camera camera1, camera2;
  std::vector<Keypoint> keypoints1, keypoints2;
  std::vector<FeatureMatch> matches;
};

// Calls `verify` on every matched pair with enough matches and writes the result, one
// transaction for the whole pass so that a failure leaves the previous geometries intact.
template <typename Verify>
VerificationStats ForEachPair(ColmapDatabase* db, const VerificationOptions& options, Verify verify) {
  options.Check();
  std::map<camera_t, Camera> cameras;
  for (const auto& c : db->ReadCameras()) cameras[c.camera_id] = c;
  std::map<image_t, camera_t> image_cameras;
  for (const auto& image : db->ReadImages()) image_cameras[image.image_id] = image.camera_id;
  VerificationStats stats;
  SqliteTransaction txn(db->connection());
  for (const auto& [id1, id2] : db->ReadMatchedPairs()) {
    PairData pair{id1, id2, cameras.at(image_cameras.at(id1)), cameras.at(image_cameras.at(id2)),
                  db->ReadKeypoints(id1), db->ReadKeypoints(id2), db->ReadMatches(id1, id2)};
    ++stats.num_pairs;
    stats.num_matches += pair.matches.size();
    TwoViewGeometry geometry;
    if (static_cast<int>(pair.matches.size()) >= options.min_num_inliers) geometry = verify(pair);
    if (static_cast<int>(geometry.inlier_matches.size()) < options.min_num_inliers) {
      geometry = TwoViewGeometry{};  // Too few: recorded as unverified, as COLMAP does.
    } else {
      ++stats.num_verified;
      stats.num_inliers += geometry.inlier_matches.size();
    }
    db->WriteTwoViewGeometry(id1, id2, geometry);
  }
  txn.Commit();
  return stats;
}

}  // namespace

constexpr unsigned kVerificationSeed = 0;  // A fixed seed for every pair.

VerificationStats VerifyPairs(ColmapDatabase* database, const VerificationOptions& options) {
  colmap::TwoViewGeometry::Options estimation;
  estimation.min_num_inliers = static_cast<size_t>(options.min_num_inliers);
  // `colmap matches_importer`'s defaults (SiftMatchingOptions). RANSACOptions' own defaults
  // (min_inlier_ratio 0.1, unlimited trials) let the homography run ~50k trials per pair.
  estimation.ransac_options.max_error = options.max_error;  // COLMAP aborts on its default of 0.
  estimation.ransac_options.confidence = 0.999;
  estimation.ransac_options.max_num_trials = 10000;
  estimation.ransac_options.min_inlier_ratio = 0.25;
  return ForEachPair(database, options, [&](const PairData& pair) {
    colmap::FeatureMatches matches;
    for (const auto& m : pair.matches) matches.emplace_back(m.idx1, m.idx2);
    // Each pair's RANSAC from the same seed: its geometry is a function of its matches alone,
    // not of what drew from COLMAP's generator before (the refinement's epipolar evidence in
    // the same process, an earlier pair), so `verify` after `match`, `reconstruct` in one run
    // and a resumed `reconstruct` give the same database.
    colmap::SetPRNGSeed(kVerificationSeed);
    colmap::TwoViewGeometry g;
    g.Estimate(ToColmapCamera(pair.camera1), Points(pair.keypoints1), ToColmapCamera(pair.camera2), Points(pair.keypoints2),
               matches, estimation);
    TwoViewGeometry out;
    out.config = static_cast<TwoViewConfig>(g.config);
    for (const auto& m : g.inlier_matches) out.inlier_matches.push_back({m.point2D_idx1, m.point2D_idx2});
    ToRowMajor<3, 3>(g.F, out.F.data());
    ToRowMajor<3, 3>(g.E, out.E.data());
    ToRowMajor<3, 3>(g.H, out.H.data());
    ToRowMajor<4, 1>(g.qvec, out.qvec.data());
    ToRowMajor<3, 1>(g.tvec, out.tvec.data());
    return out;
  });
}

VerificationStats VerifyPairsWithKnownPoses(ColmapDatabase* database, const std::string& reference_path,
                                            const VerificationOptions& options) {
  CheckModelFolder(reference_path);
  colmap::Reconstruction model;
  model.Read(reference_path);
  std::map<image_t, const colmap::Image*> by_db_id;
  for (const auto& image : database->ReadImages()) {
    const colmap::Image* ref = model.FindImageWithName(image.name);
    if (ref) by_db_id[image.image_id] = ref;
  }
  return ForEachPair(database, options, [&](const PairData& pair) {
    TwoViewGeometry out;
    const auto i1 = by_db_id.find(pair.id1), i2 = by_db_id.find(pair.id2);
    if (i1 == by_db_id.end() || i2 == by_db_id.end()) return out;  // Not in the model: unverified.
    const colmap::Camera c1 = ToColmapCamera(pair.camera1), c2 = ToColmapCamera(pair.camera2);
    // Relative pose 2 <- 1 from the world-to-camera poses.
    const Eigen::Matrix3d R1 = i1->second->RotationMatrix(), R2 = i2->second->RotationMatrix();
    const Eigen::Matrix3d R = R2 * R1.transpose();
    const Eigen::Vector3d t = i2->second->Tvec() - R * i1->second->Tvec();
    Eigen::Matrix3d tx;
    tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
    const Eigen::Matrix3d E = tx * R;
    // Thresholds in normalized coordinates: max_error pixels over each camera's mean focal.
    const double thr1 = options.max_error / c1.MeanFocalLength(), thr2 = options.max_error / c2.MeanFocalLength();
    for (const auto& m : pair.matches) {
      const Eigen::Vector2d p1 = c1.ImageToWorld(Eigen::Vector2d(pair.keypoints1[m.idx1].x, pair.keypoints1[m.idx1].y));
      const Eigen::Vector2d p2 = c2.ImageToWorld(Eigen::Vector2d(pair.keypoints2[m.idx2].x, pair.keypoints2[m.idx2].y));
      const Eigen::Vector3d x1 = p1.homogeneous(), x2 = p2.homogeneous();
      const Eigen::Vector3d line2 = E * x1, line1 = E.transpose() * x2;
      const double d = std::abs(x2.dot(line2));
      if (d / line2.head<2>().norm() <= thr2 && d / line1.head<2>().norm() <= thr1) out.inlier_matches.push_back(m);
    }
    out.config = TwoViewConfig::kCalibrated;
    const Eigen::Matrix3d K1 = c1.CalibrationMatrix(), K2 = c2.CalibrationMatrix();
    const Eigen::Matrix3d F = K2.inverse().transpose() * E * K1.inverse();
    ToRowMajor<3, 3>(E, out.E.data());
    ToRowMajor<3, 3>(F, out.F.data());
    const Eigen::Quaterniond q(R);
    out.qvec = {q.w(), q.x(), q.y(), q.z()};
    out.tvec = {t.x(), t.y(), t.z()};
    return out;
  });
}

ModelStats TriangulateWithKnownPoses(const std::string& database_path, const std::string& reference_path,
                                     const std::string& image_path, const std::string& output_path,
                                     const TriangulationOptions& options) {
  options.Check();
  CheckModelFolder(reference_path);
  colmap::Reconstruction reconstruction;
  reconstruction.Read(reference_path);
  // COLMAP's triangulator aborts the process on inconsistent input: check it first.
  ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
  std::map<camera_t, Camera> cameras;
  for (const auto& c : db.ReadCameras()) cameras[c.camera_id] = c;
  std::map<std::string, const colmap::Image*> by_name;  // Sorted: the first mismatch is reported.
  for (const auto& [image_id, image] : reconstruction.Images()) by_name[image.Name()] = &image;
  for (const auto& [name, image_ptr] : by_name) {
    const colmap::Image& image = *image_ptr;
    const auto record = db.FindImage(image.Name());
    if (!record) throw std::runtime_error(reference_path + ": image '" + image.Name() + "' is not in " + database_path);
    const Camera& dbcam = cameras.at(record->camera_id);
    const colmap::Camera& ref = reconstruction.Camera(image.CameraId());
    if (dbcam.model_id != ref.ModelId() || dbcam.width != ref.Width() || dbcam.height != ref.Height()) {
      throw std::runtime_error("camera of image '" + image.Name() + "' differs between " + database_path + " (" +
                               CameraModelById(dbcam.model_id).name + " " + std::to_string(dbcam.width) + "x" +
                               std::to_string(dbcam.height) + ") and " + reference_path + " (" + ref.ModelName() +
                               " " + std::to_string(ref.Width()) + "x" + std::to_string(ref.Height()) + ")");
    }
  }
  if (db.NumVerifiedPairs() == 0) {
    throw std::runtime_error(database_path + ": no verified pairs (run cgmatch verify first)");
  }
  fs::create_directories(output_path);
  colmap::OptionManager manager;
  manager.AddMapperOptions();
  const std::string ignore = options.ignore_two_view_tracks ? "1" : "0";
  const std::string min_matches = std::to_string(options.min_num_matches);
  const char* argv[] = {"cgmatch", "--Mapper.tri_ignore_two_view_tracks", ignore.c_str(),
                        "--Mapper.min_num_matches", min_matches.c_str()};
  manager.Parse(5, const_cast<char**>(argv));
  colmap::IncrementalMapperOptions& mapper = *manager.mapper;
  mapper.ba_refine_focal_length = options.refine_intrinsics;
  mapper.ba_refine_principal_point = false;
  mapper.ba_refine_extra_params = options.refine_intrinsics;
  colmap::RunPointTriangulatorImpl(reconstruction, database_path, image_path, output_path, mapper,
                                   /*clear_points=*/true);
  return Stats(reconstruction);
}

ModelStats MapFromScratch(const std::string& database_path, const std::string& image_path,
                          const std::string& output_path, const MapperOptions& options) {
  options.Check();
  ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
  if (db.NumVerifiedPairs() == 0) {
    throw std::runtime_error(database_path + ": no verified pairs (run cgmatch verify first)");
  }
  // Through COLMAP's own option parser: the registration options are private members.
  colmap::OptionManager manager;
  manager.AddMapperOptions();
  const std::string abs_pose = std::to_string(options.abs_pose_min_num_inliers);
  const char* argv[] = {"cgmatch", "--Mapper.abs_pose_min_num_inliers", abs_pose.c_str()};
  manager.Parse(3, const_cast<char**>(argv));
  colmap::IncrementalMapperOptions& mapper = *manager.mapper;
  mapper.num_threads = options.num_threads;
  mapper.min_num_matches = options.min_num_matches;
  mapper.min_model_size = options.min_model_size;
  mapper.ba_refine_focal_length = options.refine_intrinsics;
  mapper.ba_refine_extra_params = options.refine_intrinsics;
  colmap::ReconstructionManager models;
  colmap::IncrementalMapperController controller(&mapper, image_path, database_path, &models);
  controller.Start();
  controller.Wait();
  if (models.Size() == 0) throw std::runtime_error(database_path + ": the mapper registered no model");
  fs::create_directories(output_path);
  size_t best = 0;
  for (size_t i = 0; i < models.Size(); ++i) {
    const std::string path = (fs::path(output_path) / std::to_string(i)).string();
    fs::create_directories(path);
    models.Get(i).Write(path);
    if (models.Get(i).NumRegImages() > models.Get(best).NumRegImages()) best = i;
  }
  return Stats(models.Get(best));
}

ModelStats AnalyzeModel(const std::string& model_path) {
  CheckModelFolder(model_path);
  colmap::Reconstruction r;
  r.Read(model_path);
  return Stats(r);
}

}  // namespace cgmatch
