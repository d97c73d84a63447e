#include "localization/reference_model.h"

#include <base/reconstruction.h>

#include <algorithm>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "db_io/colmap_model_files.h"
#include "db_io/query_list.h"

namespace cgmatch {
namespace fs = std::filesystem;

void CheckModelFolder(const std::string& model_path) { CheckColmapModelFiles(model_path); }

ReferenceModel ReadReferenceModel(const std::string& model_path) {
  CheckModelFolder(model_path);
  colmap::Reconstruction reconstruction;
  reconstruction.Read(model_path);
  ReferenceModel model;
  for (const auto& [camera_id, c] : reconstruction.Cameras()) {
    Camera camera;
    camera.camera_id = camera_id;
    camera.model_id = c.ModelId();
    camera.width = c.Width();
    camera.height = c.Height();
    camera.params = c.Params();
    camera.has_prior_focal_length = true;  // Known intrinsics, as hloc marks them.
    model.cameras.push_back(camera);
  }
  for (const auto& [image_id, image] : reconstruction.Images()) {
    ReferenceImage ref;
    ref.record = {image_id, image.Name(), image.CameraId()};
    for (const auto& p : image.Points2D()) {
      if (p.HasPoint3D()) ref.point3D_ids.push_back(p.Point3DId());
    }
    model.images.push_back(std::move(ref));
  }
  std::sort(model.cameras.begin(), model.cameras.end(),
            [](const Camera& a, const Camera& b) { return a.camera_id < b.camera_id; });
  std::sort(model.images.begin(), model.images.end(),
            [](const ReferenceImage& a, const ReferenceImage& b) { return a.record.image_id < b.record.image_id; });
  return model;
}

void AddModelToDatabase(ColmapDatabase* database, const ReferenceModel& model) {
  SqliteTransaction txn(database->connection());
  for (const auto& camera : model.cameras) {
    if (database->ReadCamera(camera.camera_id)) {
      throw std::runtime_error(database->path() + ": camera id " + std::to_string(camera.camera_id) +
                               " of the reference model is already taken");
    }
    database->AddCamera(camera);
  }
  for (const auto& image : model.images) {
    database->AddImage(image.record.name, image.record.camera_id, image.record.image_id);
  }
  txn.Commit();
}

std::vector<ImageObservations> ModelObservations(const ReferenceModel& model) {
  std::vector<ImageObservations> observations;
  for (const auto& image : model.images) observations.push_back({image.record.name, image.point3D_ids});
  return observations;
}

void SplitModel(const std::string& model_path, const std::vector<std::string>& query_names,
                const std::string& output_path) {
  CheckModelFolder(model_path);
  colmap::Reconstruction model;
  model.Read(model_path);
  std::set<std::string> query_set(query_names.begin(), query_names.end());
  std::vector<QueryWithIntrinsics> queries;
  std::vector<std::pair<std::string, Eigen::Vector3d>> query_centres, reference_centres;
  for (const auto& name : query_names) {
    const colmap::Image* image = model.FindImageWithName(name);
    if (!image) throw std::invalid_argument(model_path + ": query '" + name + "' is not in the model");
    const auto& c = model.Camera(image->CameraId());
    queries.push_back({name, CameraFromParams(c.ModelName(), c.Width(), c.Height(), c.Params())});
    query_centres.emplace_back(name, image->ProjectionCenter());
  }
  colmap::Reconstruction reference;
  for (const auto& [id, camera] : model.Cameras()) reference.AddCamera(camera);
  for (const auto& [id, image] : model.Images()) {
    if (query_set.count(image.Name()) || !image.IsRegistered()) continue;
    colmap::Image copy;
    copy.SetImageId(id);
    copy.SetName(image.Name());
    copy.SetCameraId(image.CameraId());
    copy.SetQvec(image.Qvec());
    copy.SetTvec(image.Tvec());
    reference.AddImage(copy);
    reference.RegisterImage(id);
    reference_centres.emplace_back(image.Name(), image.ProjectionCenter());
  }
  if (reference.NumRegImages() == 0) throw std::invalid_argument(model_path + ": no reference image would remain");
  const fs::path root(output_path);
  fs::create_directories(root / "reference");
  reference.WriteText((root / "reference").string());
  WriteQueryList((root / "queries_with_intrinsics.txt").string(), queries);
  std::vector<ImagePair> pairs;
  for (const auto& [name, centre] : query_centres) {
    auto order = reference_centres;
    std::stable_sort(order.begin(), order.end(), [&centre = centre](const auto& a, const auto& b) {
      return (a.second - centre).squaredNorm() < (b.second - centre).squaredNorm();
    });
    for (const auto& [db, unused] : order) pairs.push_back({name, db});
  }
  WritePairsFile((root / "pairs_loc.txt").string(), pairs);
}

}  // namespace cgmatch
