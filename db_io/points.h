// Points and matches, and the one place that knows the two pixel conventions:
// - COLMAP's: the centre of the first pixel is (0.5, 0.5) — the database, COLMAP models, the
//   raw-matches text format, the Matcher's output and every PointMatch;
// - hloc's (and OpenCV's, and the Oxford homographies'): the centre of the first pixel is
//   (0, 0) — hloc's h5 files, its match_dense, and RawMatch.
// Code converts between them only through the functions here.
#pragma once

#include <cstdint>

namespace cgmatch {

// COLMAP x = hloc x + kHalfPixel (the same for y).
constexpr float kHalfPixel = 0.5f;

inline float HlocToColmap(float hloc) { return hloc + kHalfPixel; }
inline float ColmapToHloc(float colmap) { return colmap - kHalfPixel; }
inline double HlocToColmap(double hloc) { return hloc + kHalfPixel; }
inline double ColmapToHloc(double colmap) { return colmap - kHalfPixel; }

// A keypoint as COLMAP stores it (COLMAP convention).
struct Keypoint {
  float x = 0;
  float y = 0;
};

inline Keypoint HlocToColmap(const Keypoint& hloc) { return {HlocToColmap(hloc.x), HlocToColmap(hloc.y)}; }
inline Keypoint ColmapToHloc(const Keypoint& colmap) { return {ColmapToHloc(colmap.x), ColmapToHloc(colmap.y)}; }

// A match between two keypoints by their indices (COLMAP's two-column matches blob).
struct FeatureMatch {
  uint32_t idx1 = 0;
  uint32_t idx2 = 0;
  bool operator==(const FeatureMatch& o) const { return idx1 == o.idx1 && idx2 == o.idx2; }
};

// One scored correspondence before quantization, in hloc's convention: what hloc's
// match_dense holds, so that cgmatch quantizes exactly as it does (db_io/quantizer.h).
struct RawMatch {
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float score = 1;
};

// A match given in COLMAP's convention, as the network, the raw-matches text format and COLMAP
// models give them.
inline RawMatch RawMatchFromColmap(float x0, float y0, float x1, float y1, float score) {
  return {ColmapToHloc(x0), ColmapToHloc(y0), ColmapToHloc(x1), ColmapToHloc(y1), score};
}

// A correspondence under evaluation (localization/): COLMAP convention, double precision.
struct PointMatch {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

inline PointMatch ToColmapPointMatch(const RawMatch& m) {
  return {HlocToColmap(static_cast<double>(m.x0)), HlocToColmap(static_cast<double>(m.y0)),
          HlocToColmap(static_cast<double>(m.x1)), HlocToColmap(static_cast<double>(m.y1))};
}

}  // namespace cgmatch
