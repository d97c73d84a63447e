#include "plugin/cli/curve_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "plugin/cli/image_output.h"

namespace cgmatch {
namespace {

const cv::Scalar kColours[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                               {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127}};

std::string Label(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", v);
  return text;
}

bool Usable(double x, double y, bool log_y) { return std::isfinite(x) && std::isfinite(y) && (!log_y || y > 0); }

}  // namespace

void WriteCurvePlot(const std::string& path, const std::vector<Curve>& curves, const PlotOptions& options) {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& c : curves) {
    for (size_t i = 0; i < c.x.size() && i < c.y.size(); ++i) {
      if (!Usable(c.x[i], c.y[i], options.log_y)) continue;
      const double y = options.log_y ? std::log10(c.y[i]) : c.y[i];
      x0 = std::min(x0, c.x[i]);
      x1 = std::max(x1, c.x[i]);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12) x1 = x0 + 1;
  if (y1 - y0 < 1e-12) y1 = y0 + 1;
  if (!options.log_y && y0 > 0 && y0 < 0.5 * y1) y0 = 0;  // Recall-like curves read best from zero.

  cv::Mat image(options.height, options.width, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80, right = 20, top = 40, bottom = 60;
  const cv::Rect area(left, top, options.width - left - right, options.height - top - bottom);
  auto to_pixel = [&](double x, double y) {
    const double v = options.log_y ? std::log10(y) : y;
    return cv::Point2d(area.x + (x - x0) / (x1 - x0) * area.width, area.y + area.height - (v - y0) / (y1 - y0) * area.height);
  };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (int k = 0; k <= 5; ++k) {
    const double fx = x0 + (x1 - x0) * k / 5.0, fy = y0 + (y1 - y0) * k / 5.0;
    const int px = area.x + area.width * k / 5, py = area.y + area.height - area.height * k / 5;
    cv::line(image, {px, area.y}, {px, area.y + area.height}, cv::Scalar(230, 230, 230));
    cv::line(image, {area.x, py}, {area.x + area.width, py}, cv::Scalar(230, 230, 230));
    cv::putText(image, Label(fx), {px - 15, area.y + area.height + 20}, font, 0.45, cv::Scalar(0, 0, 0));
    cv::putText(image, Label(options.log_y ? std::pow(10.0, fy) : fy), {5, py + 5}, font, 0.45, cv::Scalar(0, 0, 0));
  }
  cv::rectangle(image, area, cv::Scalar(0, 0, 0));
  cv::putText(image, options.title, {left, 25}, font, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(image, options.x_label, {area.x + area.width / 2 - 40, options.height - 15}, font, 0.5, cv::Scalar(0, 0, 0));
  cv::putText(image, options.y_label, {5, top - 8}, font, 0.5, cv::Scalar(0, 0, 0));
  for (size_t c = 0; c < curves.size(); ++c) {
    const cv::Scalar colour = kColours[c % (sizeof(kColours) / sizeof(kColours[0]))];
    std::vector<cv::Point> points;
    for (size_t i = 0; i < curves[c].x.size() && i < curves[c].y.size(); ++i) {
      if (Usable(curves[c].x[i], curves[c].y[i], options.log_y)) points.push_back(to_pixel(curves[c].x[i], curves[c].y[i]));
    }
    if (points.size() == 1) cv::circle(image, points[0], 3, colour, cv::FILLED);
    if (points.size() > 1) cv::polylines(image, points, false, colour, 2, cv::LINE_AA);
    const int ly = area.y + 20 + 20 * static_cast<int>(c);
    cv::line(image, {area.x + area.width - 280, ly - 5}, {area.x + area.width - 255, ly - 5}, colour, 2);
    cv::putText(image, curves[c].label, {area.x + area.width - 250, ly}, font, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  WriteImageOutput(path, image, "the plot");
}

}  // namespace cgmatch
