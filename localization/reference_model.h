// A COLMAP reference model (cameras, posed images, 3D points) read through the COLMAP
// library, and the database that hloc builds from it (same camera and image ids, so
// that `colmap point_triangulator` can use the model's poses).
#pragma once

#include <string>
#include <vector>

#include "db_io/camera_models.h"
#include "db_io/colmap_database.h"
#include "db_io/pairs.h"

namespace cgmatch {

struct ReferenceImage {
  ImageRecord record;
  std::vector<uint64_t> point3D_ids;  // Observed 3D points (for covisibility pairs).
};

struct ReferenceModel {
  std::vector<Camera> cameras;
  std::vector<ReferenceImage> images;
};

// Checks the model files completely (CheckColmapModelFiles) before they are handed to
// COLMAP, whose reader aborts the process or reads garbage on malformed input; throws
// ModelFileError (a std::runtime_error) naming the file, line or byte and what is wrong.
// Every COLMAP model this project reads goes through it first.
void CheckModelFolder(const std::string& model_path);
ReferenceModel ReadReferenceModel(const std::string& model_path);

// Adds the model's cameras and images with their ids (hloc's create_db_from_model). The
// database must not yet hold any of those ids or names.
void AddModelToDatabase(ColmapDatabase* database, const ReferenceModel& model);

std::vector<ImageObservations> ModelObservations(const ReferenceModel& model);

// The held-out-views protocol: splits a posed model into a reference (the other images,
// 3D points removed, text format) and queries. Writes into output_path:
//   reference/                   the model to build the map from (cgmatch triangulate);
//   queries_with_intrinsics.txt  the queries in Aachen format;
//   pairs_loc.txt                every query with every reference image, nearest camera
//                                centre first (hloc's pairs_from_poses order, which only
//                                matters for the top-1 fallback).
// Throws naming a query that the model lacks, or when no reference image would remain.
void SplitModel(const std::string& model_path, const std::vector<std::string>& query_names,
                const std::string& output_path);

}  // namespace cgmatch
