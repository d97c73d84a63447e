// How the training pairs and the generated benchmarks draw a homography pair: the warp, the
// share of rendered rooms, the photometric augmentation. Its own header so that the torch-free
// renderers (matcher/rendering) and `cgmatch train`'s config (matcher/training/train_config.h)
// share it without either including the other.
#pragma once

namespace cgmatch {

struct HomographyPairOptions {
  int width = 320;                  // Network input size (multiples of 32).
  int height = 256;
  double max_rotation_deg = 25;
  double min_scale = 0.7, max_scale = 1.4;
  double max_shear = 0.15;
  double max_perspective = 0.15;    // Corner displacement as a fraction of the size.
  double max_translation = 0.15;    // Fraction of the size.
  // ASIFT's tilt: one direction (at a random angle) squeezed or stretched by a factor drawn
  // log-uniformly from [1, max_tilt]: the local effect of a plane seen obliquely (a view theta
  // off the normal has tilt 1/cos(theta); graf 1-4, ~50 deg, has 1.8-2.4 across the image).
  // 1: none, and no random draws, so older configs sample the same pairs.
  double max_tilt = 1;
  // image1 is warped at this many times the size and then area-averaged down: without it a
  // squeezing warp aliases (one bilinear tap per output pixel), which no camera does, while
  // image0, a plain crop, never does. 1: a single bilinear warp (older configs' pairs).
  int warp_supersampling = 1;
  // Share of the rendered pairs that are rooms (indoor_scenes.h) instead of boxes on a ground
  // plane. 0: none, and no random draw, so older configs sample the same pairs.
  double indoor_fraction = 0;
  // Photometric augmentation (both images independently).
  double max_brightness = 0.15, max_contrast = 0.3, max_gamma = 0.3, max_blur_sigma = 1.2;
  double max_noise_std = 0.02, jpeg_probability = 0.3;
  void Check() const;
};

}  // namespace cgmatch
