// Aachen-style evaluation of estimated query poses against ground truth: the share of
// queries within each (position, rotation) threshold, per subset, and median errors. A
// query without an estimate counts as a failure (infinite error), as the benchmark does.
#pragma once

#include <limits>
#include <map>
#include <string>
#include <vector>

#include "db_io/query_list.h"

namespace cgmatch {

struct PoseError {
  double position = std::numeric_limits<double>::infinity();  // Camera-centre distance (model units, m).
  double rotation_deg = std::numeric_limits<double>::infinity();  // Geodesic angle of R_est * R_gt^T.
};

PoseError ComparePoses(const CameraPose& estimate, const CameraPose& ground_truth);

// The median (mean of the middle two for an even count; infinite values allowed; 0 if empty).
double Median(std::vector<double> values);

struct PoseThreshold {
  double position = 0;
  double rotation_deg = 0;
};

struct LocalizationEvaluationOptions {
  // The Aachen day/night bins.
  std::vector<PoseThreshold> thresholds = {{0.25, 2}, {0.5, 5}, {5, 10}};
  void Check() const;
};

struct QuerySubset {
  std::string name;
  std::vector<std::string> queries;
};

struct SubsetEvaluation {
  std::string name;
  size_t num_queries = 0;
  size_t num_missing = 0;        // No estimate in the pose file.
  std::vector<double> recall;    // Per threshold, in [0, 1].
  double median_position = 0;    // Over all queries of the subset (missing ones infinite).
  double median_rotation_deg = 0;
};

// Throws naming the query when a subset holds a query without ground truth.
std::vector<SubsetEvaluation> EvaluateLocalization(const std::map<std::string, CameraPose>& estimates,
                                                   const std::map<std::string, CameraPose>& ground_truth,
                                                   const std::vector<QuerySubset>& subsets,
                                                   const LocalizationEvaluationOptions& options);

// Ground-truth poses from a COLMAP model folder or an Aachen-format pose file.
std::map<std::string, CameraPose> ReadGroundTruthPoses(const std::string& path);

// "0.25,2;0.5,5;5,10" -> thresholds; throws on malformed text.
std::vector<PoseThreshold> ParsePoseThresholds(const std::string& text);

}  // namespace cgmatch
