// The rendered indoor benchmark of `cgmatch evaluate generate-indoor`: pairs of views inside
// rendered rooms (matcher/rendering/indoor_scenes.h) with their true poses, written as images,
// a COLMAP text model and a pairs file, so `cgmatch evaluate pairs` measures relative-pose
// AUC on them for any matcher (the network, SIFT) exactly as on a real posed model.
#pragma once

#include <string>
#include <vector>

namespace cgmatch {

struct IndoorBenchmarkOptions {
  int num_pairs = 50;
  int width = 640, height = 480;  // ScanNet's size.
  double focal = 500;             // Pixels: 65 deg across at 640 px.
  double min_covisible = 0.2;     // Share of view 0 seen in view 1 (from the depth maps).
  unsigned seed = 0;
  void Check() const;
};

struct IndoorBenchmarkPair {
  std::string name0, name1;
  double rotation_deg = 0;  // Between the two views.
  double baseline = 0;      // Metres between the camera centres.
  double covisible = 0;     // Share of view 0 (a grid of pixels) that view 1 sees.
};

// Writes OUT/images/pair_NNN_{0,1}.png, OUT/model (cameras, images, empty points3D),
// OUT/pairs.txt and OUT/pair_parameters.txt (name0 name1 rotation_deg baseline covisible);
// textures are crops of `photos` (procedural without). Deterministic for the same photos and
// options; pairs.txt, written last under a temporary name, marks a complete set.
std::vector<IndoorBenchmarkPair> WriteIndoorBenchmark(const std::vector<std::string>& photos,
                                                      const std::string& output_dir,
                                                      const IndoorBenchmarkOptions& options);

}  // namespace cgmatch
