// NumPy's default `np.argsort` (kind "quicksort", NumPy 1.24 as Debian bookworm ships it),
// reproduced step for step. hloc breaks ties by the order this unstable introsort leaves
// equal keys in (`get_grouped_ids` then `argmax`, and the `max_kps` ranking), so matching
// hloc bit for bit needs the same permutation, not just a sorted one: median-of-three
// quicksort down to runs of 16, insertion sort below, heapsort past 2·log2(n) levels.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace cgmatch {
namespace numpy_sort_detail {

// NumPy's FLOAT_LT / LONG_LT: NaNs sort last.
inline bool Less(float a, float b) { return a < b || (b != b && a == a); }
inline bool Less(double a, double b) { return a < b || (b != b && a == a); }
inline bool Less(int64_t a, int64_t b) { return a < b; }

template <typename T>
void HeapArgsort(const T* v, int64_t* tosort, int64_t n) {
  int64_t* a = tosort - 1;  // One-based heap indexing.
  auto sift = [&](int64_t i, int64_t tmp, int64_t size) {
    for (int64_t j = i << 1; j <= size;) {
      if (j < size && Less(v[a[j]], v[a[j + 1]])) ++j;
      if (!Less(v[tmp], v[a[j]])) break;
      a[i] = a[j];
      i = j;
      j += j;
    }
    a[i] = tmp;
  };
  for (int64_t l = n >> 1; l > 0; --l) sift(l, a[l], n);
  while (n > 1) {
    const int64_t tmp = a[n];
    a[n] = a[1];
    --n;
    sift(1, tmp, n);
  }
}

inline int MostSignificantBit(uint64_t n) {
  int depth = 0;
  while (n >>= 1) ++depth;
  return depth;
}

}  // namespace numpy_sort_detail

// The permutation np.argsort(values) returns.
template <typename T>
std::vector<int64_t> NumpyArgsort(const std::vector<T>& values) {
  using numpy_sort_detail::Less;
  const auto num = static_cast<int64_t>(values.size());
  std::vector<int64_t> order(values.size());
  for (int64_t i = 0; i < num; ++i) order[i] = i;
  if (num < 2) return order;
  constexpr int64_t kSmallQuicksort = 15;
  const T* v = values.data();
  int64_t* pl = order.data();
  int64_t* pr = pl + num - 1;
  std::vector<int64_t*> stack;
  std::vector<int> depths;
  int depth = numpy_sort_detail::MostSignificantBit(static_cast<uint64_t>(num)) * 2;
  for (;;) {
    if (depth < 0) {
      numpy_sort_detail::HeapArgsort(v, pl, pr - pl + 1);
    } else {
      while (pr - pl > kSmallQuicksort) {
        int64_t* pm = pl + ((pr - pl) >> 1);
        if (Less(v[*pm], v[*pl])) std::swap(*pm, *pl);
        if (Less(v[*pr], v[*pm])) std::swap(*pr, *pm);
        if (Less(v[*pm], v[*pl])) std::swap(*pm, *pl);
        const T pivot = v[*pm];
        int64_t* pi = pl;
        int64_t* pj = pr - 1;
        std::swap(*pm, *pj);
        for (;;) {
          do ++pi;
          while (Less(v[*pi], pivot));
          do --pj;
          while (Less(pivot, v[*pj]));
          if (pi >= pj) break;
          std::swap(*pi, *pj);
        }
        std::swap(*pi, *(pr - 1));
        // The larger side waits on the stack; the smaller is sorted next.
        if (pi - pl < pr - pi) {
          stack.push_back(pi + 1);
          stack.push_back(pr);
          pr = pi - 1;
        } else {
          stack.push_back(pl);
          stack.push_back(pi - 1);
          pl = pi + 1;
        }
        depths.push_back(--depth);
      }
      for (int64_t* pi = pl + 1; pi <= pr; ++pi) {
        const int64_t vi = *pi;
        const T key = v[vi];
        int64_t* pj = pi;
        int64_t* pk = pi - 1;
        while (pj > pl && Less(key, v[*pk])) *pj-- = *pk--;
        *pj = vi;
      }
    }
    if (stack.empty()) break;
    pr = stack.back();
    stack.pop_back();
    pl = stack.back();
    stack.pop_back();
    depth = depths.back();
    depths.pop_back();
  }
  return order;
}

}  // namespace cgmatch
