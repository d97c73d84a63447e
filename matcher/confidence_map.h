// One image's confidence map W (docs/method.md §2) on the coarse grid, without torch.
#pragma once

#include <vector>

namespace cgmatch {

struct ConfidenceMap {
  int width = 0;  // Coarse grid (network input / 8).
  int height = 0;
  std::vector<float> values;  // Row-major, width * height, each in (0, 1).
};

}  // namespace cgmatch
