// The nearest-neighbour search of scipy.spatial.KDTree (SciPy 1.10: leafsize 10, median
// splits, compact nodes; query with k=1, p=2, eps=0), reproduced step for step. hloc
// assigns matches to keypoints with it, and when two keypoints are equally near — an
// image's keypoints can repeat a position — the one it returns is the first the tree's
// traversal reaches, so matching hloc exactly needs the same tree and the same traversal.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace cgmatch {

class ScipyKdTree {
 public:
  explicit ScipyKdTree(std::vector<std::array<double, 2>> points, int64_t leafsize = 10);

  struct Neighbor {
    int64_t index = -1;  // -1 only for an empty tree.
    double distance = 0;
  };
  Neighbor Nearest(const std::array<double, 2>& query) const;
  size_t size() const { return points_.size(); }

 private:
  struct Node {
    int split_dim = -1;  // -1: a leaf over indices_[start, end).
    double split = 0;
    int64_t start = 0, end = 0;
    int64_t less = -1, greater = -1;
  };
  int64_t Build(int64_t start, int64_t end);

  std::vector<std::array<double, 2>> points_;
  int64_t leafsize_;
  std::vector<int64_t> indices_;
  std::vector<Node> nodes_;
  std::array<double, 2> mins_{}, maxes_{};
};

}  // namespace cgmatch
