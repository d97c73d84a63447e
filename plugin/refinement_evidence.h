// What `--refine_keypoints` takes as evidence in the plugin's commands, library calls and
// Python module: a pair's raw matches within 1 px of its epipolar geometry, as COLMAP's
// LO-RANSAC estimates it (localization/epipolar_evidence.h). db_io estimates no geometry, so
// its own default is every raw match; `--refine_epipolar_px 0` asks for that here.
#pragma once

#include "db_io/match_import_job.h"

namespace cgmatch {

constexpr double kDefaultRefineEpipolarPx = 1.0;

// The filter for a threshold: epipolar within `max_error_px`, or every raw match for 0.
// Throws std::invalid_argument for a negative or non-finite threshold.
EvidenceFilter RefinementEvidence(double max_error_px);

// `options` with the plugin's default evidence filled in where refinement is asked for and the
// caller chose none.
MatchImportOptions WithRefinementEvidence(MatchImportOptions options);

}  // namespace cgmatch
