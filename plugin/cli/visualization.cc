#include "plugin/cli/visualization.h"

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "db_io/points.h"
#include "plugin/cli/image_output.h"

namespace cgmatch {
namespace {

cv::Mat ToBgr(const GrayImage& image) {
  cv::Mat gray(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.pixels.data()));
  cv::Mat bgr;
  cv::cvtColor(gray, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

cv::Mat Heatmap(const ConfidenceMap& map, int width, int height) {
  if (map.values.empty()) return cv::Mat(height, width, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::Mat values(map.height, map.width, CV_32FC1, const_cast<float*>(map.values.data()));
  cv::Mat bytes, colour, resized;
  values.convertTo(bytes, CV_8UC1, 255.0);
  cv::applyColorMap(bytes, colour, cv::COLORMAP_JET);
  cv::resize(colour, resized, cv::Size(width, height), 0, 0, cv::INTER_NEAREST);
  return resized;
}

}  // namespace

void WriteMatchVisualization(const std::string& path, const GrayImage& image0, const GrayImage& image1,
                             const MatchResult& result) {
  const int h = std::max(image0.height, image1.height);
  const int w = image0.width + image1.width;
  cv::Mat canvas(2 * h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  ToBgr(image0).copyTo(canvas(cv::Rect(0, 0, image0.width, image0.height)));
  ToBgr(image1).copyTo(canvas(cv::Rect(image0.width, 0, image1.width, image1.height)));
  Heatmap(result.confidence0, image0.width, image0.height).copyTo(canvas(cv::Rect(0, h, image0.width, image0.height)));
  Heatmap(result.confidence1, image1.width, image1.height)
      .copyTo(canvas(cv::Rect(image0.width, h, image1.width, image1.height)));
  cv::Mat scores(1, static_cast<int>(result.scores.size()), CV_8UC1);
  for (size_t i = 0; i < result.scores.size(); ++i) {
    scores.at<uint8_t>(0, static_cast<int>(i)) = static_cast<uint8_t>(std::clamp(result.scores[i], 0.0f, 1.0f) * 255);
  }
  cv::Mat colours;
  if (!result.scores.empty()) cv::applyColorMap(scores, colours, cv::COLORMAP_JET);
  for (size_t i = 0; i < result.scores.size(); ++i) {
    const cv::Vec3b c = colours.at<cv::Vec3b>(0, static_cast<int>(i));
    // OpenCV draws in hloc's pixel convention (db_io/points.h).
    const cv::Point2f a(ColmapToHloc(result.keypoints0[i].x), ColmapToHloc(result.keypoints0[i].y));
    const cv::Point2f b(ColmapToHloc(result.keypoints1[i].x) + image0.width, ColmapToHloc(result.keypoints1[i].y));
    cv::line(canvas, a, b, cv::Scalar(c[0], c[1], c[2]), 1, cv::LINE_AA);
  }
  WriteImageOutput(path, canvas, "the visualization");
}

}  // namespace cgmatch
