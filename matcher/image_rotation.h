// Quarter-turn rotations of an image and the exact inverse map of point coordinates, for
// matching a pair at several relative rotations (ELoFTR-style matchers are not rotation
// invariant: an upside-down view matches only after it is turned back).
#pragma once

#include <cstdint>
#include <vector>

#include <cstddef>

#include "matcher/confidence_map.h"
#include "matcher/image_types.h"

namespace cgmatch {

// Normalises a rotation in degrees (a multiple of 90, any sign) to clockwise quarter turns
// 0..3; throws std::invalid_argument otherwise.
int QuarterTurnsOf(int degrees);

// The image turned clockwise by `quarter_turns` × 90° (width and height swap for odd turns).
template <typename Pixel>
std::vector<Pixel> RotatePixelsClockwise(const std::vector<Pixel>& pixels, int width, int height, int quarter_turns) {
  const int q = ((quarter_turns % 4) + 4) % 4;
  if (q == 0) return pixels;
  std::vector<Pixel> out(pixels.size());
  const int out_width = q % 2 ? height : width;
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      int rc = c, rr = r;  // Destination column and row.
      if (q == 1) {
        rc = height - 1 - r;
        rr = c;
      } else if (q == 2) {
        rc = width - 1 - c;
        rr = height - 1 - r;
      } else {
        rc = r;
        rr = width - 1 - c;
      }
      out[static_cast<size_t>(rr) * out_width + rc] = pixels[static_cast<size_t>(r) * width + c];
    }
  }
  return out;
}

GrayImage RotateClockwise(const GrayImage& image, int quarter_turns);
ConfidenceMap RotateClockwise(const ConfidenceMap& map, int quarter_turns);

// A point of the rotated image (COLMAP continuous coordinates: pixel centres at +0.5) back in
// the original width × height image.
Point2f UnrotatePoint(const Point2f& p, int quarter_turns, int width, int height);

}  // namespace cgmatch
