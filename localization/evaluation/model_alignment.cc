#include "localization/evaluation/model_alignment.h"

#include <base/reconstruction.h>
#include <base/similarity_transform.h>

#include <algorithm>
#include <stdexcept>

#include "localization/colmap_conversions.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/reference_model.h"

namespace cgmatch {
ModelAlignment AlignModelToGroundTruth(const std::string& model_path, const std::string& ground_truth_path) {
  CheckModelFolder(model_path);
  CheckModelFolder(ground_truth_path);
  colmap::Reconstruction model, truth;
  model.Read(model_path);
  truth.Read(ground_truth_path);
  std::vector<std::string> names;
  std::vector<Eigen::Vector3d> centres;
  for (const auto& [id, image] : truth.Images()) {
    if (!image.IsRegistered()) continue;
    names.push_back(image.Name());
    centres.push_back(image.ProjectionCenter());
  }
  ModelAlignment result;
  result.num_ground_truth = names.size();
  colmap::SimilarityTransform3 transform;
  if (!model.Align<true>(names, centres, 3, &transform)) {
    throw std::runtime_error(model_path + ": fewer than 3 registered images in common with " + ground_truth_path +
                             " (or a degenerate configuration)");
  }
  result.scale = transform.Scale();
  std::vector<double> positions, rotations;
  for (const auto& name : names) {
    const colmap::Image* aligned = model.FindImageWithName(name);
    if (!aligned || !aligned->IsRegistered()) continue;
    const PoseError e = ComparePoses(PoseOf(*aligned), PoseOf(*truth.FindImageWithName(name)));
    result.images.push_back({name, e.position, e.rotation_deg});
    positions.push_back(e.position);
    rotations.push_back(e.rotation_deg);
  }
  std::sort(result.images.begin(), result.images.end(),
            [](const AlignedImageError& a, const AlignedImageError& b) { return a.name < b.name; });
  result.num_common = result.images.size();
  result.median_position = Median(positions);
  result.median_rotation_deg = Median(rotations);
  result.max_position = *std::max_element(positions.begin(), positions.end());
  result.max_rotation_deg = *std::max_element(rotations.begin(), rotations.end());
  return result;
}

}  // namespace cgmatch
