#include "localization/query_localizer.h"

#include <base/reconstruction.h>
#include <estimators/pose.h>
#include <util/random.h>

#include <chrono>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "db_io/quantizer.h"
#include "localization/colmap_conversions.h"
#include "localization/keypoint_index.h"
#include "localization/reference_model.h"

namespace cgmatch {

class ReconstructionData {
 public:
  explicit ReconstructionData(const std::string& path) {
    CheckModelFolder(path);
    reconstruction.Read(path);
    for (const auto& [image_id, image] : reconstruction.Images()) ids[image.Name()] = image_id;
  }

  // The snapping index over all of an image's keypoints (triangulated or not: a match that
  // lands on an untriangulated keypoint must not be moved to a farther 3D point).
  const KeypointIndex& IndexOf(colmap::image_t image_id, double radius) {
    auto it = indices.find(image_id);
    if (it != indices.end()) return it->second;
    std::vector<Keypoint> keypoints;
    for (const auto& p : reconstruction.Image(image_id).Points2D()) {
      keypoints.push_back({static_cast<float>(p.X()), static_cast<float>(p.Y())});
    }
    return indices.emplace(image_id, KeypointIndex(keypoints, radius)).first->second;
  }

  colmap::Reconstruction reconstruction;
  std::map<std::string, colmap::image_t> ids;
  std::map<colmap::image_t, KeypointIndex> indices;
};

void LocalizerOptions::Check() const {
  if (!(max_error > 0)) throw std::invalid_argument("localizer: max_error must be positive");
  if (!(snap_radius > 0)) throw std::invalid_argument("localizer: snap_radius must be positive");
}

QueryLocalizer::QueryLocalizer(const std::string& reference_path, LocalizerOptions options)
    : model_(std::make_unique<ReconstructionData>(reference_path)), options_(options) {
  options_.Check();
  if (model_->reconstruction.NumPoints3D() == 0) {
    throw std::runtime_error(reference_path + ": the reference model has no 3D points (triangulate it first)");
  }
}

QueryLocalizer::~QueryLocalizer() = default;

bool QueryLocalizer::HasImage(const std::string& name) const { return model_->ids.count(name) > 0; }

std::vector<std::string> QueryLocalizer::ImageNames() const {
  std::vector<std::string> names;
  for (const auto& [name, id] : model_->ids) names.push_back(name);
  return names;
}

namespace {

// Raw matches are hloc pixels: an image spans [-0.5, size - 0.5]. A match outside either
// image is bad input (as import-matches says), never a correspondence.
void CheckMatchesInside(const QueryWithIntrinsics& query, const std::string& db_name, const colmap::Camera& db_camera,
                        const std::vector<RawMatch>& matches, const MatchSource& source) {
  const auto within = [](float v, double size) { return v >= -0.5f && v <= size - 0.5; };
  const double qw = static_cast<double>(query.camera.width), qh = static_cast<double>(query.camera.height);
  const double dw = static_cast<double>(db_camera.Width()), dh = static_cast<double>(db_camera.Height());
  for (size_t i = 0; i < matches.size(); ++i) {
    const RawMatch& m = matches[i];
    if (within(m.x0, qw) && within(m.y0, qh) && within(m.x1, dw) && within(m.y1, dh)) continue;
    const std::string where = source.Where({query.name, db_name}, i);
    std::ostringstream s;
    s << (where.empty() ? "" : where + ": ") << "pair '" << query.name << " " << db_name << "', match " << i << " ("
      << HlocToColmap(m.x0) << ", " << HlocToColmap(m.y0) << ") -> (" << HlocToColmap(m.x1) << ", "
      << HlocToColmap(m.y1) << ") lies outside the images (query " << query.camera.width << "x" << query.camera.height
      << ", database image " << db_camera.Width() << "x" << db_camera.Height() << ")";
    throw std::invalid_argument(s.str());
  }
}

}  // namespace

QueryResult QueryLocalizer::Localize(const QueryWithIntrinsics& query, const std::vector<std::string>& retrieved,
                                     MatchSource& source, const WarningFn& warn) const {
  const auto start = std::chrono::steady_clock::now();
  QueryResult result;
  result.name = query.name;
  result.num_retrieved = retrieved.size();

  // Correspondences deduplicated by (query position, 3D point): two database images that
  // see the same point through the same query pixel give one constraint, not two.
  std::set<std::tuple<uint32_t, uint32_t, colmap::point3D_t>> seen;
  std::vector<Eigen::Vector2d> points2D;
  std::vector<Eigen::Vector3d> points3D;
  for (const auto& db_name : retrieved) {
    const auto id = model_->ids.find(db_name);
    if (id == model_->ids.end()) {
      throw std::invalid_argument("query '" + query.name + "': retrieved image '" + db_name + "' is not in the model");
    }
    std::vector<RawMatch> matches;
    try {
      matches = source.Load({query.name, db_name});
    } catch (const PairSourceError& e) {
      if (!options_.skip_failed_pairs) throw;
      ++result.num_failed_pairs;
      if (warn) warn(e.what());
      continue;
    }
    const auto& image = model_->reconstruction.Image(id->second);
    CheckMatchesInside(query, db_name, model_->reconstruction.Camera(image.CameraId()), matches, source);
    result.num_matches += matches.size();
    const KeypointIndex& index = model_->IndexOf(id->second, options_.snap_radius);
    for (const auto& m : matches) {
      // Raw matches come in hloc's pixel convention; the model is in COLMAP's (the shift in
      // double, so that exact matches stay exact).
      const int64_t k = index.Nearest(HlocToColmap(m.x1), HlocToColmap(m.y1));
      if (k < 0) continue;
      const auto& point2D = image.Point2D(static_cast<colmap::point2D_t>(k));
      if (!point2D.HasPoint3D()) continue;
      uint32_t x_bits, y_bits;
      std::memcpy(&x_bits, &m.x0, 4);
      std::memcpy(&y_bits, &m.y0, 4);
      if (!seen.insert({x_bits, y_bits, point2D.Point3DId()}).second) continue;
      points2D.emplace_back(HlocToColmap(static_cast<double>(m.x0)), HlocToColmap(static_cast<double>(m.y0)));
      points3D.push_back(model_->reconstruction.Point3D(point2D.Point3DId()).XYZ());
    }
  }
  result.num_correspondences = points2D.size();

  colmap::Camera camera = ToColmapCamera(query.camera);
  Eigen::Vector4d qvec;
  Eigen::Vector3d tvec;
  bool ok = false;
  if (points2D.size() < 4) {
    result.failure = "only " + std::to_string(points2D.size()) + " 2D-3D correspondences";
  } else {
    colmap::SetPRNGSeed(options_.seed);
    colmap::AbsolutePoseEstimationOptions estimation;
    estimation.ransac_options.max_error = options_.max_error;
    estimation.num_threads = 1;
    std::vector<char> inlier_mask;
    size_t num_inliers = 0;
    ok = colmap::EstimateAbsolutePose(estimation, points2D, points3D, &qvec, &tvec, &camera, &num_inliers,
                                      &inlier_mask);
    result.num_inliers = ok ? num_inliers : 0;
    if (!ok) {
      result.failure = "absolute pose RANSAC found no pose";
    } else if (num_inliers < options_.min_num_inliers) {
      ok = false;
      result.failure = std::to_string(num_inliers) + " inliers, fewer than " + std::to_string(options_.min_num_inliers);
    } else {
      colmap::AbsolutePoseRefinementOptions refinement;
      refinement.refine_focal_length = options_.refine_focal_length;
      refinement.refine_extra_params = options_.refine_extra_params;
      refinement.print_summary = false;
      if (!colmap::RefineAbsolutePose(refinement, inlier_mask, points2D, points3D, &qvec, &tvec, &camera)) {
        ok = false;
        result.failure = "pose refinement failed";
      }
    }
  }
  if (ok) {
    for (int k = 0; k < 4; ++k) result.pose.qvec[k] = qvec(k);
    for (int k = 0; k < 3; ++k) result.pose.tvec[k] = tvec(k);
    result.has_pose = true;
  } else if (!retrieved.empty()) {
    result.pose = PoseOf(model_->reconstruction.Image(model_->ids.at(retrieved.front())));
    result.has_pose = true;
    result.used_fallback = true;
    result.fallback_image = retrieved.front();
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

std::vector<std::vector<std::string>> RetrievedImages(const std::vector<QueryWithIntrinsics>& queries,
                                                      const std::vector<ImagePair>& pairs,
                                                      const QueryLocalizer& localizer, const std::string& pairs_name) {
  std::map<std::string, size_t> query_index;
  for (size_t i = 0; i < queries.size(); ++i) query_index[queries[i].name] = i;
  std::vector<std::vector<std::string>> retrieved(queries.size());
  for (const auto& p : pairs) {
    const bool q0 = query_index.count(p.name0) > 0;
    const bool q1 = query_index.count(p.name1) > 0;
    const std::string line = pairs_name + ": pair '" + p.name0 + " " + p.name1 + "' ";
    if (q0 && q1) throw std::invalid_argument(line + "names two queries");
    if (!q0 && !q1) throw std::invalid_argument(line + "names no query of the query list");
    const std::string& db = q0 ? p.name1 : p.name0;
    if (!localizer.HasImage(db)) throw std::invalid_argument(line + "names '" + db + "', which is not in the model");
    retrieved[query_index.at(q0 ? p.name0 : p.name1)].push_back(db);
  }
  return retrieved;
}

}  // namespace cgmatch
