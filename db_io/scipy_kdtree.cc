#include "db_io/scipy_kdtree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace cgmatch {

ScipyKdTree::ScipyKdTree(std::vector<std::array<double, 2>> points, int64_t leafsize)
    : points_(std::move(points)), leafsize_(leafsize) {
  if (leafsize_ < 1) throw std::invalid_argument("ScipyKdTree: leafsize must be at least 1");
  indices_.resize(points_.size());
  for (size_t i = 0; i < indices_.size(); ++i) indices_[i] = static_cast<int64_t>(i);
  if (points_.empty()) return;
  mins_ = maxes_ = points_[0];
  for (const auto& p : points_) {
    for (int d = 0; d < 2; ++d) {
      mins_[d] = std::min(mins_[d], p[d]);
      maxes_[d] = std::max(maxes_[d], p[d]);
    }
  }
  Build(0, static_cast<int64_t>(points_.size()));
}

// SciPy's build: bounds recomputed per node, the dimension of largest spread (first on
// ties), std::nth_element at the middle, then the points below the median value moved to
// the front with std::partition — SciPy calls the same two standard algorithms, and their
// libstdc++ implementations decide the leaves' order.
int64_t ScipyKdTree::Build(int64_t start, int64_t end) {
  const auto node_index = static_cast<int64_t>(nodes_.size());
  nodes_.push_back({-1, 0.0, start, end, -1, -1});
  if (end - start <= leafsize_) return node_index;
  std::array<double, 2> lo = points_[indices_[start]], hi = lo;
  for (int64_t j = start + 1; j < end; ++j) {
    const auto& p = points_[indices_[j]];
    for (int d = 0; d < 2; ++d) {
      hi[d] = hi[d] > p[d] ? hi[d] : p[d];
      lo[d] = lo[d] < p[d] ? lo[d] : p[d];
    }
  }
  int d = 0;
  double size = 0;
  for (int i = 0; i < 2; ++i) {
    if (hi[i] - lo[i] > size) {
      d = i;
      size = hi[i] - lo[i];
    }
  }
  if (hi[d] == lo[d]) return node_index;  // All points identical: one leaf.
  const auto coordinate = [&](int64_t i) { return points_[i][d]; };
  const auto below = [&](int64_t* first, int64_t* last, double pivot) {
    return std::partition(first, last, [&](int64_t i) { return !(coordinate(i) >= pivot); }) - indices_.data();
  };
  int64_t* first = indices_.data() + start;
  int64_t* last = indices_.data() + end;
  int64_t* mid = first + (end - start) / 2;
  std::nth_element(first, mid, last, [&](int64_t a, int64_t b) { return coordinate(a) < coordinate(b); });
  double split = coordinate(*mid);
  int64_t p = below(first, mid, split);
  if (p == start) {
    const int64_t lowest = *std::min_element(first, last, [&](int64_t a, int64_t b) { return coordinate(a) < coordinate(b); });
    split = std::nextafter(coordinate(lowest), HUGE_VAL);
    p = below(first, last, split);
  }
  if (p == start || p == end) throw std::logic_error("ScipyKdTree: a split left one side empty");
  const int64_t less = Build(start, p);
  const int64_t greater = Build(p, end);
  Node& node = nodes_[node_index];
  node.split_dim = d;
  node.split = split;
  node.less = less;
  node.greater = greater;
  return node_index;
}

namespace {

// SciPy's binary heap of nodes to visit, by minimum distance. Its sift rules decide the
// order of nodes at equal distance, so they are kept as they are.
struct NodeHeap {
  struct Item {
    double priority;
    int64_t info;
  };
  std::vector<Item> items;
  void Push(Item item) {
    items.push_back(item);
    size_t i = items.size() - 1;
    while (i > 0 && items[i].priority < items[(i - 1) / 2].priority) {
      std::swap(items[i], items[(i - 1) / 2]);
      i = (i - 1) / 2;
    }
  }
  Item Pop() {
    const Item top = items[0];
    items[0] = items.back();
    items.pop_back();
    const size_t n = items.size();
    size_t i = 0, j = 1, k = 2;
    while ((j < n && items[i].priority > items[j].priority) || (k < n && items[i].priority > items[k].priority)) {
      const size_t l = (k < n && items[j].priority > items[k].priority) ? k : j;
      std::swap(items[l], items[i]);
      i = l;
      j = 2 * i + 1;
      k = 2 * i + 2;
    }
    return top;
  }
};

struct NodeInfo {
  int64_t node;
  double min_distance;  // Squared.
  std::array<double, 2> side;
};

double SideDistance(double x, double lo, double hi) {
  double s = 0;
  double t = x - hi;
  if (t > s) {
    s = t;
  } else {
    t = lo - x;
    if (t > s) s = t;
  }
  return s;
}

}  // namespace

ScipyKdTree::Neighbor ScipyKdTree::Nearest(const std::array<double, 2>& x) const {
  Neighbor best;
  if (points_.empty()) return best;
  double bound = std::numeric_limits<double>::infinity();
  std::vector<NodeInfo> infos;
  infos.push_back({0, 0.0, {0.0, 0.0}});
  for (int i = 0; i < 2; ++i) {
    const double s = SideDistance(x[i], mins_[i], maxes_[i]);
    const double s2 = s * s;
    infos[0].min_distance += s2 - infos[0].side[i];
    infos[0].side[i] = s2;
  }
  NodeHeap queue;
  int64_t current = 0;
  for (;;) {
    const Node& node = nodes_[infos[current].node];
    if (node.split_dim < 0) {
      for (int64_t i = node.start; i < node.end; ++i) {
        const auto& p = points_[indices_[i]];
        double d = 0.0;
        for (int k = 0; k < 2; ++k) {
          const double diff = p[k] - x[k];
          d += diff * diff;
        }
        if (d < bound) {
          best.index = indices_[i];
          bound = d;
        }
      }
      if (queue.items.empty()) break;
      current = queue.Pop().info;
      continue;
    }
    if (infos[current].min_distance > bound) break;
    NodeInfo far = infos[current];
    double side;
    const int d = node.split_dim;
    if (x[d] < node.split) {
      infos[current].node = node.less;
      far.node = node.greater;
      side = node.split - x[d];
    } else {
      infos[current].node = node.greater;
      far.node = node.less;
      side = x[d] - node.split;
    }
    side = side * side;
    far.min_distance += side - far.side[d];
    far.side[d] = side;
    infos.push_back(far);
    int64_t other = static_cast<int64_t>(infos.size()) - 1;
    if (infos[current].min_distance > infos[other].min_distance) std::swap(current, other);
    if (infos[other].min_distance <= bound) queue.Push({infos[other].min_distance, other});
  }
  best.distance = std::sqrt(bound);
  return best;
}

}  // namespace cgmatch
