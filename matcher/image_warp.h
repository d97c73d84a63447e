// A perspective warp that does not alias: the output is rendered at k x k samples per pixel
// and area-averaged, as a camera's pixels integrate light. Used for the training pairs and the
// generated homography benchmark (localization/evaluation/generated_homographies.h). OpenCV only, no torch.
#pragma once

#include <opencv2/core.hpp>

namespace cgmatch {

// `source` seen through a map of output pixels to source pixels (0-based centres), rendered
// at k x k samples per output pixel and area-averaged (k = 1: one bilinear tap, no averaging).
// Outside the source is 0.
cv::Mat WarpSupersampled(const cv::Mat& source, const cv::Matx33d& to_source, int width, int height, int k);

}  // namespace cgmatch
