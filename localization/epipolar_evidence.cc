#include "localization/epipolar_evidence.h"

#include <estimators/fundamental_matrix.h>
#include <optim/loransac.h>
#include <util/random.h>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace cgmatch {
namespace {

// Any fixed seed: what matters is that every pair starts from the same one.
constexpr unsigned kSamplerSeed = 0;

}  // namespace

void EpipolarEvidenceOptions::Check() const {
  if (!(max_error_px > 0) || !std::isfinite(max_error_px)) {
    throw std::invalid_argument("epipolar evidence: max_error_px must be positive");
  }
  if (!(confidence > 0 && confidence < 1)) throw std::invalid_argument("epipolar evidence: confidence must be in (0, 1)");
  if (max_num_trials < 1) throw std::invalid_argument("epipolar evidence: max_num_trials must be >= 1");
  if (min_num_inliers < 8) throw std::invalid_argument("epipolar evidence: min_num_inliers must be >= 8");
}

std::vector<uint8_t> EpipolarInliers(const std::vector<RawMatch>& raw, const EpipolarEvidenceOptions& options) {
  options.Check();  // COLMAP CHECKs its own options: ours are refused before it sees them.
  std::vector<uint8_t> mask(raw.size(), 0);
  std::vector<size_t> index;
  std::vector<Eigen::Vector2d> points0, points1;
  for (size_t i = 0; i < raw.size(); ++i) {
    const RawMatch& m = raw[i];
    if (!std::isfinite(m.x0) || !std::isfinite(m.y0) || !std::isfinite(m.x1) || !std::isfinite(m.y1)) continue;
    index.push_back(i);
    points0.emplace_back(m.x0, m.y0);
    points1.emplace_back(m.x1, m.y1);
  }
  if (index.size() < static_cast<size_t>(options.min_num_inliers)) return mask;
  colmap::RANSACOptions ransac;
  ransac.max_error = options.max_error_px;
  ransac.confidence = options.confidence;
  ransac.max_num_trials = static_cast<size_t>(options.max_num_trials);
  colmap::SetPRNGSeed(kSamplerSeed);
  colmap::LORANSAC<colmap::FundamentalMatrixSevenPointEstimator, colmap::FundamentalMatrixEightPointEstimator> estimator(
      ransac);
  const auto report = estimator.Estimate(points0, points1);
  if (!report.success || report.support.num_inliers < static_cast<size_t>(options.min_num_inliers)) return mask;
  for (size_t k = 0; k < index.size(); ++k) mask[index[k]] = report.inlier_mask[k] ? 1 : 0;
  return mask;
}

EvidenceFilter EpipolarEvidence(const EpipolarEvidenceOptions& options) {
  options.Check();
  std::ostringstream description;
  // Every digit: two thresholds that print alike must be the same job's.
  description << std::setprecision(17) << "epipolar" << options.max_error_px << "px";
  if (options.confidence != EpipolarEvidenceOptions{}.confidence || options.max_num_trials != EpipolarEvidenceOptions{}.max_num_trials ||
      options.min_num_inliers != EpipolarEvidenceOptions{}.min_num_inliers) {
    description << "," << options.confidence << "," << options.max_num_trials << "," << options.min_num_inliers;
  }
  return {description.str(), [options](const std::vector<RawMatch>& raw) { return EpipolarInliers(raw, options); }};
}

}  // namespace cgmatch
