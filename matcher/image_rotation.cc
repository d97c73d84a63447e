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

GrayImage RotateClockwise(const GrayImage& image, int quarter_turns) {
  GrayImage out;
  const bool swap = quarter_turns % 2 != 0;
  out.width = swap ? image.height : image.width;
  out.height = swap ? image.width : image.height;
  out.pixels = RotatePixelsClockwise(image.pixels, image.width, image.height, quarter_turns);
  return out;
}

ConfidenceMap RotateClockwise(const ConfidenceMap& map, int quarter_turns) {
  ConfidenceMap out;
  const bool swap = quarter_turns % 2 != 0;
  out.width = swap ? map.height : map.width;
  out.height = swap ? map.width : map.height;
  out.values = RotatePixelsClockwise(map.values, map.width, map.height, quarter_turns);
  return out;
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
