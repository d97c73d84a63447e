// The C++ API for programs that link cgmatch: images in, matches out, in COLMAP pixel
// coordinates of the original images (the centre of the first pixel is (0.5, 0.5)).
// The header does not include libtorch.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "matcher/config.h"
#include "matcher/confidence_map.h"
#include "matcher/covisibility.h"
#include "matcher/global_descriptor.h"
#include "matcher/image_types.h"
#include "matcher/matcher_options.h"

namespace cgmatch {

struct MatchResult {
  std::vector<Point2f> keypoints0, keypoints1;
  std::vector<float> scores;  // Coarse confidence of each match.
  int rotation_deg = 0;       // The searched rotation of the second image that won.
  // The searched scale change that won (MatcherOptions::scale_search): 1 for the pair as given,
  // f when the first image was downscaled by f, 1 / f when the second one was.
  double relative_scale = 1;
  bool scale_searched = false;  // Whether the downscaled candidates were tried.
  // The most any coordinate was moved to keep it inside its image (pixels of the original):
  // the outermost window pixels reach half a network pixel outside, nothing should go further.
  float max_clamp_px = 0;
  ConfidenceMap confidence0, confidence1;
};

// A pair's co-visibility from the confidence maps alone (Matcher::Covisibility).
struct CovisibilityResult {
  double score = 0;  // CovisibilityScore(stats): higher is more overlap.
  CovisibilityStats stats;
  // The maps of the searched rotation with the highest score, in the original images'
  // orientation; a cell covers (image width / map width) x (image height / map height) pixels.
  ConfidenceMap confidence0, confidence1;
  int rotation_deg = 0;
};

// Per-image network work (backbone features), computed once per image and reused across
// pairs; opaque so that callers need no torch headers. With a scale search, Match adds the
// downscaled views of an image the first time one of its pairs is searched, so NumBytes can
// grow after Extract.
class ImageFeatures {
 public:
  virtual ~ImageFeatures() = default;
  virtual size_t NumBytes() const = 0;
};

// The network input size (width, height): the longest side at most resize_max (0: no
// limit), both sides floored to multiples of 32 (at least 32).
std::pair<int64_t, int64_t> NetworkInputSize(int width, int height, int resize_max);

class Matcher {
 public:
  explicit Matcher(const MatcherOptions& options);
  ~Matcher();
  Matcher(const Matcher&) = delete;
  Matcher& operator=(const Matcher&) = delete;

  std::shared_ptr<const ImageFeatures> Extract(const GrayImage& image) const;
  MatchResult Match(const ImageFeatures& image0, const ImageFeatures& image1) const;
  MatchResult Match(const GrayImage& image0, const GrayImage& image1) const;
  // With RotationChoice::kCovisibility: the pair's Covisibility(...).rotation_deg, known from
  // an earlier call, saves scoring the turns again (Match is then the same as without it).
  // The other rotation choice ignores it.
  MatchResult Match(const ImageFeatures& image0, const ImageFeatures& image1, int scored_rotation_deg) const;
  bool ChoosesRotationByCovisibility() const;  // Several rotations, RotationChoice::kCovisibility.
  // W1, W2 of the pair from the cached backbone features and one correlation: no transformer,
  // no fine stage. The maps are those Match's attention uses.
  CovisibilityResult Covisibility(const ImageFeatures& image0, const ImageFeatures& image1) const;
  // The backbone's 1/8-resolution features of the image as given (the local features that
  // retrieval aggregates, matcher/global_descriptor.h).
  FeatureMap CoarseFeatures(const ImageFeatures& image) const;
  // Milliseconds per stage of the calls so far (backbone, confidence, transformer,
  // coarse_matching, fpn, fine, and refinement when on).
  std::map<std::string, double> StageMilliseconds() const;
  // By how many MiB each stage raised the process's peak RSS so far (the first call of a
  // size shows which stage sets the peak).
  std::map<std::string, double> StagePeakRaiseMegabytes() const;
  std::string Describe() const;  // Config, weights, parameter count.
  // The configuration the matcher runs: the named config with the weights' metadata and the
  // options applied, and what runs after the network.
  const MatcherConfig& config() const;
  Refinement refinement() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Torch's intra-op thread pool, which every Matcher and the trainer of a process share: a
// process-wide setting by nature, so the caller makes it (the CLI's --num_threads), not a
// Matcher's construction. n >= 1; throws std::invalid_argument otherwise.
void SetTorchThreads(int n);
int TorchThreads();

}  // namespace cgmatch
