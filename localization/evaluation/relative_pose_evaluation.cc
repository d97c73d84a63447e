#include "localization/evaluation/relative_pose_evaluation.h"

#include <base/reconstruction.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>
#include <stdexcept>

#include "localization/colmap_conversions.h"
#include "localization/reference_model.h"

namespace cgmatch {
namespace {

Eigen::Matrix3d RotationOf(const CameraPose& pose) {
  return Eigen::Quaterniond(pose.qvec[0], pose.qvec[1], pose.qvec[2], pose.qvec[3]).normalized().toRotationMatrix();
}

Eigen::Vector3d TranslationOf(const CameraPose& pose) { return {pose.tvec[0], pose.tvec[1], pose.tvec[2]}; }

double AngleDeg(double cosine) { return std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / M_PI; }

Eigen::Matrix3d Skew(const Eigen::Vector3d& t) {
  Eigen::Matrix3d s;
  s << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  return s;
}

}  // namespace

std::vector<PosedImage> ReadPosedImages(const std::string& model_path) {
  CheckModelFolder(model_path);
  colmap::Reconstruction reconstruction;
  reconstruction.Read(model_path);
  std::vector<PosedImage> images;
  for (const auto& [id, image] : reconstruction.Images()) {
    if (!image.IsRegistered()) continue;
    const auto& c = reconstruction.Camera(image.CameraId());
    PosedImage p;
    p.name = image.Name();
    p.camera = CameraFromParams(c.ModelName(), c.Width(), c.Height(), c.Params());
    p.pose = PoseOf(image);
    images.push_back(std::move(p));
  }
  std::sort(images.begin(), images.end(), [](const PosedImage& a, const PosedImage& b) { return a.name < b.name; });
  return images;
}

double ViewingAngleDeg(const CameraPose& a, const CameraPose& b) {
  // The optical axis in world coordinates is the third row of the world-to-camera rotation.
  return AngleDeg(RotationOf(a).row(2).dot(RotationOf(b).row(2)));
}

std::vector<ImagePair> OverlappingPairs(const std::vector<PosedImage>& images, double max_angle_deg) {
  std::vector<ImagePair> pairs;
  for (size_t i = 0; i < images.size(); ++i) {
    for (size_t j = i + 1; j < images.size(); ++j) {
      if (ViewingAngleDeg(images[i].pose, images[j].pose) <= max_angle_deg) {
        pairs.push_back({images[i].name, images[j].name});
      }
    }
  }
  return pairs;
}

void RelativePoseEvalOptions::Check() const {
  if (!(ransac_threshold_px > 0)) throw std::invalid_argument("pair evaluation: ransac_threshold_px must be positive");
  if (!(ransac_confidence > 0 && ransac_confidence < 1)) {
    throw std::invalid_argument("pair evaluation: ransac_confidence must be in (0, 1)");
  }
  if (!(epipolar_threshold > 0)) throw std::invalid_argument("pair evaluation: epipolar_threshold must be positive");
  if (auc_thresholds.empty()) throw std::invalid_argument("pair evaluation: no AUC thresholds");
}

RelativePoseResult EvaluateRelativePose(const std::vector<PointMatch>& matches, const PosedImage& image0,
                                        const PosedImage& image1, const RelativePoseEvalOptions& options) {
  options.Check();
  const colmap::Camera camera0 = ToColmapCamera(image0.camera), camera1 = ToColmapCamera(image1.camera);
  // Ground truth: x1 = R x0 + t for camera-0 coordinates x0, so E = [t]x R.
  const Eigen::Matrix3d R0 = RotationOf(image0.pose), R1 = RotationOf(image1.pose);
  const Eigen::Matrix3d R_gt = R1 * R0.transpose();
  const Eigen::Vector3d t_gt = TranslationOf(image1.pose) - R_gt * TranslationOf(image0.pose);
  const Eigen::Matrix3d E_gt = Skew(t_gt) * R_gt;

  RelativePoseResult result;
  result.num_matches = matches.size();
  std::vector<cv::Point2d> points0, points1;
  size_t num_correct = 0;
  for (const auto& m : matches) {
    const Eigen::Vector2d n0 = camera0.ImageToWorld({m.x0, m.y0}), n1 = camera1.ImageToWorld({m.x1, m.y1});
    points0.emplace_back(n0.x(), n0.y());
    points1.emplace_back(n1.x(), n1.y());
    const Eigen::Vector3d p0 = n0.homogeneous(), p1 = n1.homogeneous();
    const Eigen::Vector3d Ep0 = E_gt * p0, Etp1 = E_gt.transpose() * p1;
    const double residual = p1.dot(Ep0);
    const double distance = residual * residual *
                            (1.0 / (Ep0.head<2>().squaredNorm() + 1e-15) + 1.0 / (Etp1.head<2>().squaredNorm() + 1e-15));
    if (distance < options.epipolar_threshold) ++num_correct;
  }
  if (!matches.empty()) result.precision = static_cast<double>(num_correct) / static_cast<double>(matches.size());
  if (matches.size() < 5) return result;

  if (options.ransac_order_seed != 0) {
    std::vector<size_t> order(points0.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::shuffle(order.begin(), order.end(), std::mt19937(options.ransac_order_seed));
    std::vector<cv::Point2d> shuffled0, shuffled1;
    for (size_t k : order) shuffled0.push_back(points0[k]), shuffled1.push_back(points1[k]);
    points0.swap(shuffled0);
    points1.swap(shuffled1);
  }
  const double mean_focal = 0.5 * (camera0.MeanFocalLength() + camera1.MeanFocalLength());
  cv::Mat inlier_mask;
  const cv::Mat E = cv::findEssentialMat(points0, points1, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC,
                                         options.ransac_confidence, options.ransac_threshold_px / mean_focal,
                                         inlier_mask);
  if (E.empty()) return result;
  // findEssentialMat may return several stacked solutions; keep the one whose cheirality
  // check passes for the most inliers, as ELoFTR's estimate_pose does.
  int best = 0;
  for (int k = 0; k + 3 <= E.rows; k += 3) {
    cv::Mat R, t, mask = inlier_mask.clone();
    const int n = cv::recoverPose(E.rowRange(k, k + 3), points0, points1, cv::Mat::eye(3, 3, CV_64F), R, t, 1e9, mask);
    if (n <= best) continue;
    best = n;
    Eigen::Matrix3d R_est;
    Eigen::Vector3d t_est;
    cv::cv2eigen(R, R_est);
    cv::cv2eigen(t, t_est);
    result.num_inliers = static_cast<size_t>(n);
    result.rotation_error_deg = AngleDeg(((R_est.transpose() * R_gt).trace() - 1) / 2);
    const double t_angle = AngleDeg(t_est.dot(t_gt) / (t_est.norm() * t_gt.norm() + 1e-15));
    result.translation_error_deg = std::min(t_angle, 180.0 - t_angle);
  }
  return result;
}

}  // namespace cgmatch
