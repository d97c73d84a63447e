// The scene of `cgmatch demo`: boxes textured with procedural patterns (or crops of the
// user's photos) seen from an 80-degree arc of views, rendered with known poses, so that the
// whole pipeline runs on images nothing had to download.
#pragma once

#include <string>
#include <vector>

namespace cgmatch {

struct DemoSceneOptions {
  std::string output_path;  // Receives images/ and gt_model/.
  std::string photo_path;   // Textures from these photos instead of procedural ones; empty: procedural.
  int num_views = 8;        // At least 2.
  unsigned seed = 0;
};

// Renders the views into OUTPUT/images (view_00.png, ...) and their poses into the COLMAP
// model OUTPUT/gt_model; returns the image names in view order.
std::vector<std::string> RenderDemoScene(const DemoSceneOptions& options);

}  // namespace cgmatch
