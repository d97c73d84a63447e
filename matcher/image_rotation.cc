#include "matcher/image_rotation.h"

#include <stdexcept>
#include <string>

namespace cgmatch {

int QuarterTurnsOf(int degrees) {
  if (degrees % 90 != 0) {
    throw std::invalid_argument("rotation " + std::to_string(degrees) + " is not a multiple of 90 degrees");
  }
  return ((degrees / 90) % 4 + 4) % 4;
}

namespace {

// Any grid with width, height and a row-major buffer `values` (pixels or confidences).
template <typename Grid, typename Values>
Grid RotateGrid(const Grid& grid, Values Grid::*values, int quarter_turns) {
  Grid out;
  const bool swap = quarter_turns % 2 != 0;
  out.width = swap ? grid.height : grid.width;
  out.height = swap ? grid.width : grid.height;
  out.*values = RotatePixelsClockwise(grid.*values, grid.width, grid.height, quarter_turns);
  return out;
}

}  // namespace

GrayImage RotateClockwise(const GrayImage& image, int quarter_turns) {
  return RotateGrid(image, &GrayImage::pixels, quarter_turns);
}

ConfidenceMap RotateClockwise(const ConfidenceMap& map, int quarter_turns) {
  return RotateGrid(map, &ConfidenceMap::values, quarter_turns);
}

Point2f UnrotatePoint(const Point2f& p, int quarter_turns, int width, int height) {
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  // Clockwise by one turn sends (x, y) to (h - y, x); two turns to (w - x, h - y); three
  // turns to (y, w - x). Each inverse below undoes its forward map exactly.
  switch (((quarter_turns % 4) + 4) % 4) {
    case 1:
      return {p.y, h - p.x};
    case 2:
      return {w - p.x, h - p.y};
    case 3:
      return {w - p.y, p.x};
    default:
      return p;
  }
}

}  // namespace cgmatch
