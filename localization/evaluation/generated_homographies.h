// A generated homography benchmark: pairs of crops of photos, the second seen through a known
// homography (scale change, rotation, tilt, perspective) and a known change of illumination
// (gain, gamma, shading), blur and noise. Written once as a dataset folder — the images, and
// `homographies.txt` with each pair's H and every parameter that made it — so every matcher
// (the network, SIFT) is measured on the same files, and the folder can be regenerated from
// its seed. `cgmatch evaluate homography` reads it like an Oxford sequence (benchmarks.h).
//
// Both images are rendered from the photo at its own resolution with k x k samples per pixel,
// so a 2x zoom shows real detail and a 0.5x one does not alias (the photos should be at least
// twice the crop size for that; smaller ones are upsampled).
#pragma once

#include <random>
#include <string>
#include <vector>

#include "localization/evaluation/homography_evaluation.h"

namespace cgmatch {

struct GeneratedHomographyOptions {
  int width = 640, height = 480;  // Both images.
  int num_pairs = 100;
  unsigned seed = 0;
  // Geometry, all drawn per pair: scale log-uniform in [min_scale, max_scale]; rotation
  // uniform within +-max_rotation_deg; ASIFT's tilt log-uniform in [1, max_tilt] along a random
  // direction; a projective term moving the corners by up to max_perspective of the size;
  // a translation up to max_translation of the size.
  double min_scale = 0.5, max_scale = 2.0;
  double max_rotation_deg = 25;
  double max_tilt = 2.5;
  double max_perspective = 0.3;
  double max_translation = 0.1;
  // At least this share of image0 is seen in image1 (else the pair is drawn again).
  double min_overlap = 0.3;
  // Photometry of image1 (image0 is the plain crop): gain log-uniform in [1/max_gain, max_gain],
  // gamma log-uniform in [1/max_gamma, max_gamma], a linear shading ramp of amplitude up to
  // max_shading across the image, Gaussian blur up to max_blur_sigma px, noise up to max_noise_std.
  double max_gain = 1.5, max_gamma = 1.6, max_shading = 0.4, max_blur_sigma = 1.5, max_noise_std = 0.03;
  int supersampling = 3;
  void Check() const;
};

// "strong": the defaults above. "mild": scale 0.8-1.25, rotation 10 deg, tilt 1.2, perspective
// 0.1, light photometry. Throws naming the preset when unknown.
GeneratedHomographyOptions GeneratedHomographyPreset(const std::string& name);

// One pair and what made it (the parameters are stored for reading and analysis; H alone
// defines the ground truth).
struct GeneratedHomographyPair {
  std::string name0, name1;  // File names inside the dataset folder.
  Matrix3 H{};               // image0 pixel -> image1 pixel, 0-based centres (Oxford's convention).
  std::string source;        // The photo's file name.
  double scale = 1, rotation_deg = 0, tilt = 1, perspective = 0;
  double gain = 1, gamma = 1, shading = 0, blur_sigma = 0, noise_std = 0;
};

// The file the dataset's pairs live in, inside the folder.
inline constexpr const char* kGeneratedHomographiesFile = "homographies.txt";

// Draws options.num_pairs pairs from `photos` (in turn), writes pair_NNN_0.png / _1.png and
// homographies.txt (under a temporary name, then renamed) into `output_dir`, and returns the
// pairs. Deterministic: the same photos and options give the same files. Throws naming a photo
// that cannot be read, or the folder when it cannot be written.
std::vector<GeneratedHomographyPair> GenerateHomographyDataset(const std::vector<std::string>& photos,
                                                               const std::string& output_dir,
                                                               const GeneratedHomographyOptions& options);

// Parses `path` (a homographies.txt); a malformed line throws one message naming the file and
// line.
std::vector<GeneratedHomographyPair> ReadGeneratedHomographies(const std::string& path);

}  // namespace cgmatch
