#include "localization/evaluation/localization_evaluation.h"

#include <base/reconstruction.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "localization/colmap_conversions.h"
#include "localization/reference_model.h"

namespace cgmatch {
namespace {

Eigen::Quaterniond Rotation(const CameraPose& pose) {
  return Eigen::Quaterniond(pose.qvec[0], pose.qvec[1], pose.qvec[2], pose.qvec[3]).normalized();
}

Eigen::Vector3d Centre(const CameraPose& pose) {
  return -(Rotation(pose).conjugate() * Eigen::Vector3d(pose.tvec[0], pose.tvec[1], pose.tvec[2]));
}


}  // namespace

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  const size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + mid);
  return 0.5 * (lower + upper);
}

PoseError ComparePoses(const CameraPose& estimate, const CameraPose& ground_truth) {
  PoseError error;
  error.position = (Centre(estimate) - Centre(ground_truth)).norm();
  const Eigen::Quaterniond relative = Rotation(estimate) * Rotation(ground_truth).conjugate();
  // atan2 of the vector and scalar parts stays accurate for tiny angles, where acos(w) does not.
  error.rotation_deg = 2 * std::atan2(relative.vec().norm(), std::abs(relative.w())) * 180.0 / M_PI;
  return error;
}

void LocalizationEvaluationOptions::Check() const {
  if (thresholds.empty()) throw std::invalid_argument("localization evaluation: no thresholds");
  for (const auto& t : thresholds) {
    if (!(t.position > 0) || !(t.rotation_deg > 0)) {
      throw std::invalid_argument("localization evaluation: thresholds must be positive");
    }
  }
}

std::vector<SubsetEvaluation> EvaluateLocalization(const std::map<std::string, CameraPose>& estimates,
                                                   const std::map<std::string, CameraPose>& ground_truth,
                                                   const std::vector<QuerySubset>& subsets,
                                                   const LocalizationEvaluationOptions& options) {
  options.Check();
  std::vector<SubsetEvaluation> results;
  for (const auto& subset : subsets) {
    SubsetEvaluation r;
    r.name = subset.name;
    r.num_queries = subset.queries.size();
    r.recall.assign(options.thresholds.size(), 0);
    std::vector<double> positions, rotations;
    for (const auto& name : subset.queries) {
      const auto gt = ground_truth.find(name);
      if (gt == ground_truth.end()) {
        throw std::invalid_argument("subset '" + subset.name + "': query '" + name + "' has no ground truth");
      }
      const auto estimate = estimates.find(name);
      PoseError error;
      if (estimate == estimates.end()) {
        ++r.num_missing;
      } else {
        error = ComparePoses(estimate->second, gt->second);
      }
      positions.push_back(error.position);
      rotations.push_back(error.rotation_deg);
      for (size_t t = 0; t < options.thresholds.size(); ++t) {
        if (error.position <= options.thresholds[t].position && error.rotation_deg <= options.thresholds[t].rotation_deg) {
          r.recall[t] += 1;
        }
      }
    }
    for (double& v : r.recall) v = r.num_queries ? v / static_cast<double>(r.num_queries) : 0;
    r.median_position = Median(positions);
    r.median_rotation_deg = Median(rotations);
    results.push_back(std::move(r));
  }
  return results;
}

std::map<std::string, CameraPose> ReadGroundTruthPoses(const std::string& path) {
  if (!std::filesystem::is_directory(path)) return ReadPoses(path);
  CheckModelFolder(path);
  colmap::Reconstruction reconstruction;
  reconstruction.Read(path);
  std::map<std::string, CameraPose> poses;
  for (const auto& [id, image] : reconstruction.Images()) {
    if (!image.IsRegistered()) continue;
    poses[image.Name()] = PoseOf(image);
  }
  return poses;
}

std::vector<PoseThreshold> ParsePoseThresholds(const std::string& text) {
  std::vector<PoseThreshold> thresholds;
  std::istringstream in(text);
  for (std::string item; std::getline(in, item, ';');) {
    PoseThreshold t;
    char comma = 0;
    std::istringstream pair(item);
    if (!(pair >> t.position >> comma >> t.rotation_deg) || comma != ',' || !(pair >> std::ws).eof()) {
      throw std::invalid_argument("thresholds '" + text + "': expected 'metres,degrees;metres,degrees;...'");
    }
    thresholds.push_back(t);
  }
  return thresholds;
}

}  // namespace cgmatch
