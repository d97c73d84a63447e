// A matching job the size of a benchmark run, without images or a network: the cheap
// stand-in that measures cgmatch's side of a large job (the import, the database, the MPI
// ranks) at Aachen scale (`cgmatch bench job`).
//
// N pinhole cameras on a line, facing a wall, each paired with its `neighbours` nearest (a
// covisibility graph as hloc's pairs_from_covisibility makes for a street). A pair's raw
// matches are points of the wall both cameras see, projected with Gaussian noise, plus
// outliers anywhere in both images — drawn from a seed of the pair's names alone, so every
// rank and every order of the job gives the same matches.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/match_source.h"
#include "db_io/pairs.h"

namespace cgmatch {

struct SyntheticJobOptions {
  size_t num_images = 1000;
  size_t neighbours = 20;           // Pairs per image (its nearest on the line).
  size_t matches_per_pair = 2000;   // Inliers and outliers together.
  double outlier_ratio = 0.2;       // Of the matches.
  double noise_px = 0.5;            // Standard deviation of the inliers' pixel noise.
  int width = 640, height = 480;
  double focal = 600;
  uint64_t seed = 0;
  bool shuffle_pairs = true;        // A pairs file in no useful order (the job orders it).
  void Check() const;
};

struct SyntheticJob {
  std::vector<std::string> names;  // Image names, "cam000123.jpg".
  std::vector<ImagePair> pairs;
};

SyntheticJob MakeSyntheticJob(const SyntheticJobOptions& options);

// The job's images, each with its PINHOLE camera, into the database in one transaction (as
// `database create` would add images of that size).
void AddSyntheticImages(ColmapDatabase* database, const SyntheticJob& job, const SyntheticJobOptions& options);

class SyntheticMatchSource : public MatchSource {
 public:
  explicit SyntheticMatchSource(SyntheticJobOptions options);
  std::vector<RawMatch> Load(const ImagePair& pair) override;

 private:
  SyntheticJobOptions options_;
};

}  // namespace cgmatch
