#include "matcher/image_warp.h"

#include <opencv2/imgproc.hpp>

namespace cgmatch {

cv::Mat WarpSupersampled(const cv::Mat& source, const cv::Matx33d& to_source, int width, int height, int k) {
  // Output pixel x (0-based centres) is the mean of the fine pixels X = k x + j, j < k, whose
  // centres sit at x + (j + 0.5) / k - 0.5 in output coordinates.
  const double o = 0.5 / k - 0.5;
  const cv::Matx33d fine_to_output(1.0 / k, 0, o, 0, 1.0 / k, o, 0, 0, 1);
  cv::Mat fine, out;
  cv::warpPerspective(source, fine, cv::Mat(to_source * fine_to_output), cv::Size(k * width, k * height),
                      cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, 0);
  if (k == 1) return fine;
  cv::resize(fine, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return out;
}

}  // namespace cgmatch
