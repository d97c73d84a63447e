#include "matcher/winograd_f2x3.h"

#include <algorithm>
#include <memory>
#include <stdexcept>

#include <oneapi/dnnl/dnnl.h>

namespace cgmatch {
namespace {

// Tiles per pass: the transformed input and output of a pass ([tiles][16][channels] each) stay
// within 12 MB, and the products are tall enough (768 rows for 256 channels) that packing a
// transformed kernel, once per product, costs little.
int64_t TilesPerPass(int64_t channels) { return std::max<int64_t>(256, (int64_t{12} << 20) / (64 * channels)); }

// Bᵀ's combination of four values (a0 - a2, a1 + a2, a2 - a1, a1 - a3), stored `stride` apart.
__attribute__((always_inline)) inline void BtRow(float a0, float a1, float a2, float a3, float* __restrict out,
                                                int64_t stride) {
  out[0] = a0 - a2;
  out[stride] = a1 + a2;
  out[2 * stride] = a2 - a1;
  out[3 * stride] = a1 - a3;
}

// V = Bᵀ d B for the 4x4 input tiles [t0, t0 + tc) of x, every channel; v is [tc][16][c], so
// that a tile's transform is written in one run (the products read it with a leading dimension
// of 16 c).
__attribute__((target_clones("avx2", "default")))
void InputTransform(const float* x, int64_t h, int64_t w, int64_t c, int64_t tiles_y, int64_t tiles_x, int64_t t0,
                    int64_t tc, const float* zeros, float* __restrict v) {
#pragma omp parallel for schedule(static)
  for (int64_t t = 0; t < tc; ++t) {
    const int64_t g = t0 + t, per_image = tiles_y * tiles_x;
    const int64_t n = g / per_image, ty = (g % per_image) / tiles_x, tx = g % tiles_x;
    const float* p[4][4];
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) {
        const int64_t y = 2 * ty - 1 + i, xx = 2 * tx - 1 + j;
        p[i][j] = (y < 0 || y >= h || xx < 0 || xx >= w) ? zeros : x + ((n * h + y) * w + xx) * c;
      }
    }
    float* __restrict out = v + t * 16 * c;
    const int64_t stride = c;
    // Written out (no inner loops) so that the channel loop vectorises.
#define CGMATCH_D(i, j) p[i][j][ch]
#pragma omp simd
    for (int64_t ch = 0; ch < c; ++ch) {
      // r = Bᵀ d: rows d0 - d2, d1 + d2, d2 - d1, d1 - d3, for each of the 4 columns.
      const float r00 = CGMATCH_D(0, 0) - CGMATCH_D(2, 0), r01 = CGMATCH_D(0, 1) - CGMATCH_D(2, 1);
      const float r02 = CGMATCH_D(0, 2) - CGMATCH_D(2, 2), r03 = CGMATCH_D(0, 3) - CGMATCH_D(2, 3);
      const float r10 = CGMATCH_D(1, 0) + CGMATCH_D(2, 0), r11 = CGMATCH_D(1, 1) + CGMATCH_D(2, 1);
      const float r12 = CGMATCH_D(1, 2) + CGMATCH_D(2, 2), r13 = CGMATCH_D(1, 3) + CGMATCH_D(2, 3);
      const float r20 = CGMATCH_D(2, 0) - CGMATCH_D(1, 0), r21 = CGMATCH_D(2, 1) - CGMATCH_D(1, 1);
      const float r22 = CGMATCH_D(2, 2) - CGMATCH_D(1, 2), r23 = CGMATCH_D(2, 3) - CGMATCH_D(1, 3);
      const float r30 = CGMATCH_D(1, 0) - CGMATCH_D(3, 0), r31 = CGMATCH_D(1, 1) - CGMATCH_D(3, 1);
      const float r32 = CGMATCH_D(1, 2) - CGMATCH_D(3, 2), r33 = CGMATCH_D(1, 3) - CGMATCH_D(3, 3);
      // V = r B: the same combination of the columns, row by row.
      BtRow(r00, r01, r02, r03, out + 0 * stride + ch, stride);
      BtRow(r10, r11, r12, r13, out + 4 * stride + ch, stride);
      BtRow(r20, r21, r22, r23, out + 8 * stride + ch, stride);
      BtRow(r30, r31, r32, r33, out + 12 * stride + ch, stride);
    }
#undef CGMATCH_D
  }
}

// Y = Aᵀ M A (+ bias, activation) for the tiles [t0, t0 + tc); m is [tc][16][k].
__attribute__((target_clones("avx2", "default")))
void OutputTransform(const float* m, int64_t h, int64_t w, int64_t k, int64_t tiles_y, int64_t tiles_x, int64_t t0,
                     int64_t tc, const float* bias, bool activation, float slope, float* y) {
#pragma omp parallel for schedule(static)
  for (int64_t t = 0; t < tc; ++t) {
    const int64_t g = t0 + t, per_image = tiles_y * tiles_x;
    const int64_t n = g / per_image, ty = (g % per_image) / tiles_x, tx = g % tiles_x;
    const int64_t rows = std::min<int64_t>(2, h - 2 * ty), cols = std::min<int64_t>(2, w - 2 * tx);
    float* dst[2][2];
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) dst[a][b] = y + ((n * h + 2 * ty + std::min<int64_t>(a, rows - 1)) * w + 2 * tx + std::min<int64_t>(b, cols - 1)) * k;
    }
    const float* __restrict in = m + t * 16 * k;
    const float negative = activation ? slope : 1.f;
    const int64_t stride = k;
    float out[2][2][256];
    for (int64_t k0 = 0; k0 < k; k0 += 256) {
      const int64_t kn = std::min<int64_t>(256, k - k0);
#pragma omp simd
      for (int64_t q = 0; q < kn; ++q) {
        const int64_t ch = k0 + q;
#define CGMATCH_M(i, j) in[(4 * (i) + (j)) * stride + ch]
        // s = Aᵀ m: rows m0 + m1 + m2 and m1 - m2 - m3, for each of the 4 columns.
        const float s00 = CGMATCH_M(0, 0) + CGMATCH_M(1, 0) + CGMATCH_M(2, 0);
        const float s01 = CGMATCH_M(0, 1) + CGMATCH_M(1, 1) + CGMATCH_M(2, 1);
        const float s02 = CGMATCH_M(0, 2) + CGMATCH_M(1, 2) + CGMATCH_M(2, 2);
        const float s03 = CGMATCH_M(0, 3) + CGMATCH_M(1, 3) + CGMATCH_M(2, 3);
        const float s10 = CGMATCH_M(1, 0) - CGMATCH_M(2, 0) - CGMATCH_M(3, 0);
        const float s11 = CGMATCH_M(1, 1) - CGMATCH_M(2, 1) - CGMATCH_M(3, 1);
        const float s12 = CGMATCH_M(1, 2) - CGMATCH_M(2, 2) - CGMATCH_M(3, 2);
        const float s13 = CGMATCH_M(1, 3) - CGMATCH_M(2, 3) - CGMATCH_M(3, 3);
#undef CGMATCH_M
        // Y = s A, plus the bias.
        const float y00 = s00 + s01 + s02 + bias[ch], y01 = s01 - s02 - s03 + bias[ch];
        const float y10 = s10 + s11 + s12 + bias[ch], y11 = s11 - s12 - s13 + bias[ch];
        // (Leaky) ReLU as max + slope * min, branch-free so that the loop vectorises; with no
        // activation the slope is 1 and y + 0 = y.
        out[0][0][q] = std::max(y00, 0.f) + negative * std::min(y00, 0.f);
        out[0][1][q] = std::max(y01, 0.f) + negative * std::min(y01, 0.f);
        out[1][0][q] = std::max(y10, 0.f) + negative * std::min(y10, 0.f);
        out[1][1][q] = std::max(y11, 0.f) + negative * std::min(y11, 0.f);
      }
      // Partial tiles at the bottom or right border write only their inside pixels.
      for (int a = 0; a < rows; ++a) {
        for (int b = 0; b < cols; ++b) std::copy(out[a][b], out[a][b] + kn, dst[a][b] + k0);
      }
    }
  }
}

}  // namespace

WinogradF2x3::WinogradF2x3(const float* weight, const float* bias, int in, int out,
                           std::optional<float> negative_slope)
    : in_(in), out_(out), negative_slope_(negative_slope), u_(size_t{16} * in * out), bias_(bias, bias + out) {
  if (in <= 0 || out <= 0) throw std::invalid_argument("Winograd convolution: channel counts must be positive");
  // U = G g Gᵀ, G = [[1, 0, 0], [1/2, 1/2, 1/2], [1/2, -1/2, 1/2], [0, 0, 1]], in double and
  // rounded once.
  for (int o = 0; o < out; ++o) {
    for (int c = 0; c < in; ++c) {
      const float* g = weight + (static_cast<size_t>(o) * in + c) * 9;
      double gg[4][3];  // G g
      for (int j = 0; j < 3; ++j) {
        gg[0][j] = g[j];
        gg[1][j] = 0.5 * (double{g[j]} + g[3 + j] + g[6 + j]);
        gg[2][j] = 0.5 * (double{g[j]} - g[3 + j] + g[6 + j]);
        gg[3][j] = g[6 + j];
      }
      for (int i = 0; i < 4; ++i) {
        const double row[4] = {gg[i][0], 0.5 * (gg[i][0] + gg[i][1] + gg[i][2]), 0.5 * (gg[i][0] - gg[i][1] + gg[i][2]),
                               gg[i][2]};
        for (int j = 0; j < 4; ++j) {
          u_[(static_cast<size_t>(4 * i + j) * in + c) * out + o] = static_cast<float>(row[j]);
        }
      }
    }
  }
}

void WinogradF2x3::Forward(const float* x, int64_t n, int64_t h, int64_t w, float* y) const {
  if (n <= 0 || h <= 0 || w <= 0) return;
  const int64_t tiles_y = (h + 1) / 2, tiles_x = (w + 1) / 2, tiles = n * tiles_y * tiles_x;
  const int64_t per_pass = std::min(tiles, TilesPerPass(std::max(in_, out_)));
  // Not value-initialised: every element is written before it is read.
  const std::unique_ptr<float[]> v(new float[static_cast<size_t>(16 * per_pass * in_)]);
  const std::unique_ptr<float[]> m(new float[static_cast<size_t>(16 * per_pass * out_)]);
  const std::vector<float> zeros(in_, 0.f);
  for (int64_t t0 = 0; t0 < tiles; t0 += per_pass) {
    const int64_t tc = std::min(per_pass, tiles - t0);
    InputTransform(x, h, w, in_, tiles_y, tiles_x, t0, tc, zeros.data(), v.get());
    for (int xi = 0; xi < 16; ++xi) {
      const dnnl_status_t status =
          dnnl_sgemm('N', 'N', tc, out_, in_, 1.f, v.get() + xi * in_, 16 * in_,
                     u_.data() + static_cast<size_t>(xi) * in_ * out_, out_, 0.f, m.get() + xi * out_, 16 * out_);
      if (status != dnnl_success) throw std::runtime_error("Winograd convolution: oneDNN's sgemm failed");
    }
    OutputTransform(m.get(), h, w, out_, tiles_y, tiles_x, t0, tc, bias_.data(), negative_slope_.has_value(),
                    negative_slope_.value_or(0.f), y);
  }
}

}  // namespace cgmatch
