// Validation of COLMAP sparse models (cameras, images, points3D in the text or binary
// format) before the COLMAP library reads them.
//
// COLMAP's readers trust their input: an unknown camera model or a missing parameter
// aborts the process in a glog CHECK, a truncated cameras.bin yields a focal length of
// 1e-322, a garbage count allocates without bound (std::bad_alloc), and a track that names
// a missing image throws unordered_map::at. This parser reads the same files completely,
// checks every count against the bytes that remain, every number for finiteness, every id
// reference and the two-way consistency of tracks, and throws ModelFileError naming the
// file (and, for text, the line) and what is wrong. A model that passes is one COLMAP
// reads without aborting.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "db_io/camera_models.h"

namespace cgmatch {

class ModelFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What the checks establish, for callers that need the counts.
struct ModelFileSummary {
  bool binary = false;
  size_t num_cameras = 0;
  size_t num_images = 0;
  size_t num_points3D = 0;
  size_t num_observations = 0;  // Track elements over all points.
};

// Reads `model_path`/{cameras,images,points3D}.{bin,txt} (binary preferred when both exist,
// as COLMAP's Reconstruction::Read does) and validates them; throws ModelFileError.
ModelFileSummary CheckColmapModelFiles(const std::string& model_path);

// The same checks on in-memory file contents (the fuzzing targets and tests use these);
// `source` names the folder in errors.
ModelFileSummary CheckColmapModelText(const std::string& cameras, const std::string& images,
                                      const std::string& points3D, const std::string& source);
ModelFileSummary CheckColmapModelBinary(const std::string& cameras, const std::string& images,
                                        const std::string& points3D, const std::string& source);

}  // namespace cgmatch
