// The image and point types of the matcher's API, in a header of their own so that torch-free
// code (rotations, patch refinement, local scale, image loading) needs nothing of the network.
#pragma once

#include <cstdint>
#include <vector>

namespace cgmatch {

struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // Row-major, width * height.
};

struct Point2f {
  float x = 0;
  float y = 0;
};

}  // namespace cgmatch
