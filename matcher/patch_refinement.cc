#include "matcher/patch_refinement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace cgmatch {

void PatchRefinementOptions::Check() const {
  if (patch_radius < 1) throw std::invalid_argument("patch refinement: patch_radius must be >= 1");
  if (!(neighbourhood > 0)) throw std::invalid_argument("patch refinement: neighbourhood must be > 0");
  if (min_neighbours < 3) throw std::invalid_argument("patch refinement: min_neighbours must be >= 3 (an affine map)");
  if (max_iterations < 1) throw std::invalid_argument("patch refinement: max_iterations must be >= 1");
  if (!(max_shift > 0)) throw std::invalid_argument("patch refinement: max_shift must be > 0");
  if (!(min_correlation >= -1 && min_correlation <= 1)) {
    throw std::invalid_argument("patch refinement: min_correlation must be in [-1, 1]");
  }
}

namespace {

// Bilinear sample of a row-major image; the caller keeps (x, y) inside [0, w-1] × [0, h-1].
float Sample(const std::vector<float>& pixels, int width, double x, double y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const size_t i = static_cast<size_t>(y0) * width + x0;
  const int dx = fx > 0 ? 1 : 0;
  const size_t dy = fy > 0 ? static_cast<size_t>(width) : 0;
  return static_cast<float>((1 - fy) * ((1 - fx) * pixels[i] + fx * pixels[i + dx]) +
                            fy * ((1 - fx) * pixels[i + dy] + fx * pixels[i + dy + dx]));
}

// Central differences (one-sided at the border): smoother under interpolation than the
// piecewise-constant gradient of the bilinear surface itself.
void Gradients(const FloatImage& image, std::vector<float>* gx, std::vector<float>* gy) {
  const int w = image.width, h = image.height;
  gx->assign(image.pixels.size(), 0.0f);
  gy->assign(image.pixels.size(), 0.0f);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const size_t i = static_cast<size_t>(r) * w + c;
      const int cl = c > 0 ? c - 1 : c, cr = c + 1 < w ? c + 1 : c;
      const int ru = r > 0 ? r - 1 : r, rd = r + 1 < h ? r + 1 : r;
      if (cr > cl) (*gx)[i] = (image.pixels[static_cast<size_t>(r) * w + cr] - image.pixels[static_cast<size_t>(r) * w + cl]) / (cr - cl);
      if (rd > ru) (*gy)[i] = (image.pixels[static_cast<size_t>(rd) * w + c] - image.pixels[static_cast<size_t>(ru) * w + c]) / (rd - ru);
    }
  }
}

// Solves the n×n system a·x = b in place by Gaussian elimination with partial pivoting;
// false when a pivot is negligible against the matrix's scale (the patch has no texture in
// some direction, or the neighbours are collinear).
template <int N>
bool Solve(std::array<std::array<double, N>, N> a, std::array<double, N> b, std::array<double, N>* x) {
  double scale = 0;
  for (const auto& row : a) {
    for (double v : row) scale = std::max(scale, std::abs(v));
  }
  if (!(scale > 0)) return false;
  for (int k = 0; k < N; ++k) {
    int pivot = k;
    for (int r = k + 1; r < N; ++r) {
      if (std::abs(a[r][k]) > std::abs(a[pivot][k])) pivot = r;
    }
    if (std::abs(a[pivot][k]) < 1e-9 * scale) return false;
    std::swap(a[k], a[pivot]);
    std::swap(b[k], b[pivot]);
    for (int r = k + 1; r < N; ++r) {
      const double f = a[r][k] / a[k][k];
      for (int c = k; c < N; ++c) a[r][c] -= f * a[k][c];
      b[r] -= f * b[k];
    }
  }
  for (int k = N - 1; k >= 0; --k) {
    double s = b[k];
    for (int c = k + 1; c < N; ++c) s -= a[k][c] * (*x)[c];
    (*x)[k] = s / a[k][k];
  }
  return true;
}

// 2×2 matrix, row-major.
using Affine = std::array<double, 4>;

// Finds the matches near each first-image point with a hash of square cells of the
// neighbourhood's size: the neighbours of a point lie in its cell's 3×3 block.
class NeighbourGrid {
 public:
  NeighbourGrid(const std::vector<Point2f>& points, double cell) : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i) cells_[Key(CellOf(points[i].x), CellOf(points[i].y))].push_back(i);
  }
  std::vector<size_t> Near(size_t i) const {
    std::vector<size_t> out;
    const long cx = CellOf(points_[i].x), cy = CellOf(points_[i].y);
    for (long y = cy - 1; y <= cy + 1; ++y) {
      for (long x = cx - 1; x <= cx + 1; ++x) {
        const auto it = cells_.find(Key(x, y));
        if (it == cells_.end()) continue;
        for (size_t j : it->second) {
          if (std::abs(points_[j].x - points_[i].x) <= cell_ && std::abs(points_[j].y - points_[i].y) <= cell_) {
            out.push_back(j);
          }
        }
      }
    }
    return out;
  }

 private:
  long CellOf(double v) const { return static_cast<long>(std::floor(v / cell_)); }
  // Both cell indices in one word (cells left of or above the origin are negative).
  static uint64_t Key(long x, long y) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(x)) << 32) | static_cast<uint32_t>(y);
  }
  const std::vector<Point2f>& points_;
  double cell_;
  std::unordered_map<uint64_t, std::vector<size_t>> cells_;
};

// Least-squares affine motion p1 ≈ c + A·(p0 − p0_i) of the given matches, refitted without
// the matches far off the previous fit: first beyond twice the median residual (a gross
// outlier drags the first fit, so a fixed threshold would drop the inliers), then beyond 2 px.
bool FitLocalAffine(const std::vector<Point2f>& points0, const std::vector<Point2f>& points1,
                    const std::vector<size_t>& near, size_t i, int min_neighbours, Affine* a) {
  std::vector<size_t> use = near;
  for (int pass = 0; pass < 3; ++pass) {
    if (static_cast<int>(use.size()) < min_neighbours) return false;
    std::array<std::array<double, 3>, 3> m{};
    std::array<double, 3> bx{}, by{};
    for (size_t j : use) {
      const std::array<double, 3> row{points0[j].x - points0[i].x, points0[j].y - points0[i].y, 1.0};
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m[r][c] += row[r] * row[c];
        bx[r] += row[r] * points1[j].x;
        by[r] += row[r] * points1[j].y;
      }
    }
    std::array<double, 3> ax{}, ay{};
    if (!Solve<3>(m, bx, &ax) || !Solve<3>(m, by, &ay)) return false;
    *a = {ax[0], ax[1], ay[0], ay[1]};
    if (pass == 2) break;
    std::vector<double> residuals;
    for (size_t j : use) {
      const double dx = points0[j].x - points0[i].x, dy = points0[j].y - points0[i].y;
      residuals.push_back(std::hypot(ax[0] * dx + ax[1] * dy + ax[2] - points1[j].x,
                                     ay[0] * dx + ay[1] * dy + ay[2] - points1[j].y));
    }
    std::vector<double> sorted = residuals;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double limit = pass == 0 ? std::max(2.0, 2 * sorted[sorted.size() / 2]) : 2.0;
    std::vector<size_t> inliers;
    for (size_t k = 0; k < use.size(); ++k) {
      if (residuals[k] <= limit) inliers.push_back(use[k]);
    }
    use = std::move(inliers);
  }
  // A fold, or a scale change no matcher of ours handles, says the neighbours disagree.
  const double det = (*a)[0] * (*a)[3] - (*a)[1] * (*a)[2];
  return det > 1.0 / 16 && det < 16;
}

// Where the patch offsets u land in the second image for the shift d: p1 + d + A·u, row by
// row; false when one of them leaves the image (bilinear sampling needs it inside).
bool WarpedPatchPositions(const FloatImage& image, Point2f p1, const Affine& a, double dx, double dy, int r,
                          std::vector<double>* xs, std::vector<double>* ys) {
  size_t k = 0;
  for (int v = -r; v <= r; ++v) {
    for (int u = -r; u <= r; ++u, ++k) {
      const double x = p1.x + dx + a[0] * u + a[1] * v;
      const double y = p1.y + dy + a[2] * u + a[3] * v;
      if (x < 0 || y < 0 || x > image.width - 1 || y > image.height - 1) return false;
      (*xs)[k] = x;
      (*ys)[k] = y;
    }
  }
  return true;
}

// Normalised cross-correlation of two patches; -1 when either is flat.
double NormalisedCrossCorrelation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0, mb = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    ma += a[k];
    mb += b[k];
  }
  ma /= n;
  mb /= n;
  double saa = 0, sbb = 0, sab = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    saa += (a[k] - ma) * (a[k] - ma);
    sbb += (b[k] - mb) * (b[k] - mb);
    sab += (a[k] - ma) * (b[k] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : -1;
}

}  // namespace

PatchRefinementStats RefineMatchesOnPatches(const FloatImage& image0, const FloatImage& image1,
                                            const std::vector<Point2f>& points0, std::vector<Point2f>* points1,
                                            const PatchRefinementOptions& options) {
  options.Check();
  for (const FloatImage* image : {&image0, &image1}) {
    if (image->width <= 0 || image->height <= 0 ||
        image->pixels.size() != static_cast<size_t>(image->width) * static_cast<size_t>(image->height)) {
      throw std::invalid_argument("patch refinement: pixel buffer does not match the image size");
    }
  }
  if (points1 == nullptr || points1->size() != points0.size()) {
    throw std::invalid_argument("patch refinement: " + std::to_string(points0.size()) + " first points but " +
                                std::to_string(points1 ? points1->size() : 0) + " second points");
  }
  std::vector<float> gx, gy;
  Gradients(image1, &gx, &gy);
  const std::vector<Point2f> start = *points1;  // Affine fits see the unrefined matches only.
  const NeighbourGrid grid(points0, options.neighbourhood);
  const int r = options.patch_radius;
  const int n = (2 * r + 1) * (2 * r + 1);
  std::vector<double> templ(n), warped(n), xs(n), ys(n);
  PatchRefinementStats stats;
  for (size_t i = 0; i < points0.size(); ++i) {
    Affine a{};
    bool ok = FitLocalAffine(points0, start, grid.Near(i), i, options.min_neighbours, &a);
    // The first image's patch, where it lies inside the image.
    const double x0 = points0[i].x, y0 = points0[i].y;
    ok = ok && x0 - r >= 0 && y0 - r >= 0 && x0 + r <= image0.width - 1 && y0 + r <= image0.height - 1;
    if (ok) {
      int k = 0;
      for (int v = -r; v <= r; ++v) {
        for (int u = -r; u <= r; ++u) templ[k++] = Sample(image0.pixels, image0.width, x0 + u, y0 + v);
      }
    }
    // Gauss–Newton on the shift d and the photometric gain g and bias b of
    // I1(p1 + d + A·u) ≈ g·I0(p0 + u) + b over the patch offsets u.
    std::array<double, 4> params{0, 0, 1, 0};  // dx, dy, g, b
    bool converged = false;
    for (int it = 0; ok && it < options.max_iterations; ++it) {
      ok = WarpedPatchPositions(image1, start[i], a, params[0], params[1], r, &xs, &ys);
      if (!ok) break;
      std::array<std::array<double, 4>, 4> jtj{};
      std::array<double, 4> jtr{};
      for (int k = 0; k < n; ++k) {
        warped[k] = Sample(image1.pixels, image1.width, xs[k], ys[k]);
        const std::array<double, 4> jac{Sample(gx, image1.width, xs[k], ys[k]), Sample(gy, image1.width, xs[k], ys[k]),
                                        -templ[k], -1.0};
        const double res = warped[k] - params[2] * templ[k] - params[3];
        for (int p = 0; p < 4; ++p) {
          for (int q = 0; q < 4; ++q) jtj[p][q] += jac[p] * jac[q];
          jtr[p] -= jac[p] * res;
        }
      }
      std::array<double, 4> step{};
      ok = Solve<4>(jtj, jtr, &step);
      if (!ok) break;
      for (int p = 0; p < 4; ++p) params[p] += step[p];
      if (std::hypot(params[0], params[1]) > options.max_shift + 0.5) {
        ok = false;  // Running away: another structure, or none.
        break;
      }
      if (std::hypot(step[0], step[1]) < 1e-3) {
        converged = true;
        break;
      }
    }
    // The patches where the iteration stopped: their correlation says whether the fit is real.
    ok = ok && WarpedPatchPositions(image1, start[i], a, params[0], params[1], r, &xs, &ys);
    if (ok) {
      for (int k = 0; k < n; ++k) warped[k] = Sample(image1.pixels, image1.width, xs[k], ys[k]);
    }
    const double correlation = ok ? NormalisedCrossCorrelation(templ, warped) : -1;
    const bool accept = ok && converged && std::hypot(params[0], params[1]) <= options.max_shift &&
                        correlation >= options.min_correlation;
    if (accept) {
      (*points1)[i].x = static_cast<float>(start[i].x + params[0]);
      (*points1)[i].y = static_cast<float>(start[i].y + params[1]);
      ++stats.refined;
    } else {
      ++stats.kept;
    }
  }
  return stats;
}

}  // namespace cgmatch
