#include "plugin/refinement_evidence.h"

#include <cmath>
#include <stdexcept>

#include "localization/epipolar_evidence.h"

namespace cgmatch {

EvidenceFilter RefinementEvidence(double max_error_px) {
  if (!(max_error_px >= 0) || !std::isfinite(max_error_px)) {
    throw std::invalid_argument("--refine_epipolar_px must be >= 0 (0: every raw match is evidence)");
  }
  if (max_error_px == 0) {
    return {"all", [](const std::vector<RawMatch>& raw) { return std::vector<uint8_t>(raw.size(), 1); }};
  }
  EpipolarEvidenceOptions epipolar;
  epipolar.max_error_px = max_error_px;
  return EpipolarEvidence(epipolar);
}

MatchImportOptions WithRefinementEvidence(MatchImportOptions options) {
  if (options.refine_keypoints && !options.refinement.evidence.inliers) {
    options.refinement.evidence = RefinementEvidence(kDefaultRefineEpipolarPx);
  }
  return options;
}

}  // namespace cgmatch
