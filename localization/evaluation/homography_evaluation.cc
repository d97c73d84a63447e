#include "localization/evaluation/homography_evaluation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

namespace cgmatch {

Matrix3 ReadOxfordHomography(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open homography file");
  Matrix3 H{};
  for (double& v : H) {
    if (!(in >> v)) throw std::runtime_error(path + ": expected 9 numbers");
  }
  return H;
}

std::array<double, 2> ApplyHomography(const Matrix3& H, double x, double y) {
  const double w = H[6] * x + H[7] * y + H[8];
  return {(H[0] * x + H[1] * y + H[2]) / w, (H[3] * x + H[4] * y + H[5]) / w};
}

HomographyPairResult EvaluateHomographyPair(const std::vector<PointMatch>& matches, const Matrix3& H, int width,
                                            int height, const HomographyEvalOptions& options) {
  HomographyPairResult r;
  r.num_matches = matches.size();
  r.mma.assign(options.mma_thresholds.size(), 0.0);
  // In H's convention (the originals' 0-based pixel centres).
  std::vector<PointMatch> hloc;
  hloc.reserve(matches.size());
  for (const auto& m : matches) hloc.push_back({ColmapToHloc(m.x0), ColmapToHloc(m.y0), ColmapToHloc(m.x1), ColmapToHloc(m.y1)});
  for (const auto& m : hloc) {
    const auto p = ApplyHomography(H, m.x0, m.y0);
    const double e = std::hypot(p[0] - m.x1, p[1] - m.y1);
    for (size_t t = 0; t < options.mma_thresholds.size(); ++t) r.mma[t] += e <= options.mma_thresholds[t];
  }
  for (double& v : r.mma) v = matches.empty() ? 0 : v / matches.size();
  if (matches.size() < 4) return r;
  std::vector<cv::Point2f> a, b;
  for (const auto& m : hloc) {
    a.emplace_back(static_cast<float>(m.x0), static_cast<float>(m.y0));
    b.emplace_back(static_cast<float>(m.x1), static_cast<float>(m.y1));
  }
  const cv::Mat est = cv::findHomography(a, b, cv::RANSAC, options.ransac_threshold, cv::noArray(), 10000, 0.999);
  if (est.empty()) return r;
  Matrix3 He{};
  for (int i = 0; i < 9; ++i) He[i] = est.at<double>(i / 3, i % 3);
  double sum = 0;
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{{0, 0}, {width - 1.0, 0}, {0, height - 1.0},
                                                                    {width - 1.0, height - 1.0}}) {
    const auto g = ApplyHomography(H, x, y), e = ApplyHomography(He, x, y);
    sum += std::hypot(g[0] - e[0], g[1] - e[1]);
  }
  r.corner_error = sum / 4;
  return r;
}

std::vector<double> ErrorAuc(std::vector<double> errors, const std::vector<double>& thresholds) {
  std::sort(errors.begin(), errors.end());
  std::vector<double> aucs;
  const double n = static_cast<double>(errors.size());
  for (double t : thresholds) {
    // Piecewise-linear recall curve through (0, 0), (e_i, (i+1)/n), cut at t.
    double area = 0, last_e = 0, last_r = 0;
    for (size_t i = 0; i < errors.size() && errors[i] < t; ++i) {
      area += (errors[i] - last_e) * last_r;
      last_e = errors[i];
      last_r = (i + 1) / n;
    }
    area += (t - last_e) * last_r;
    aucs.push_back(errors.empty() ? 0 : area / t);
  }
  return aucs;
}

}  // namespace cgmatch
