// The streaming, resumable job that turns per-pair raw matches into quantized keypoints
// and matches in a COLMAP database.
//
// Every pair's raw matches are first staged in the database (one transaction per pair).
// When the last pair of an image has been staged, that image's keypoints are computed
// from all its staged matches and written (one transaction); when both images of a pair
// are final, the pair's matches are assigned to the keypoints, written, and its staged
// rows deleted (one transaction; with refine_keypoints, its track observations are kept in
// their place). After the last pair, the optional keypoint refinement moves the keypoints
// and drops the observations, and the job is marked complete (one transaction). The
// database is therefore valid after a kill at any point, memory stays bounded by the images
// still open (the refinement's: by the refined images' keypoints), and `resume` continues
// from the staged state to the same final database as an uninterrupted run.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/keypoint_refinement.h"
#include "db_io/match_source.h"
#include "db_io/pairs.h"
#include "db_io/quantizer.h"

namespace cgmatch {

struct MatchImportOptions {
  QuantizerOptions quantizer;
  bool resume = false;             // Continue an interrupted job (same pairs and options).
  bool overwrite = false;          // Recompute images that already have keypoints.
  bool skip_failed_pairs = false;  // Report a pair whose matches cannot be loaded and go on.
  // Images whose existing keypoints are kept; their matches snap to them within
  // max_error (the database side of localization).
  std::set<std::string> fixed_images;
  // Images whose keypoints are the exact match positions (localization queries).
  std::set<std::string> raw_images;
  // Move the quantized images' keypoints to sub-pixel positions that agree with the raw
  // matches of their tracks once every pair is written (db_io/keypoint_refinement.h).
  bool refine_keypoints = false;
  KeypointRefinementOptions refinement;
  void Check() const;
};

struct MatchImportStats {
  size_t num_pairs = 0;
  size_t num_pairs_resumed = 0;  // Already done by an earlier, interrupted run.
  size_t num_pairs_failed = 0;
  size_t num_images_written = 0;
  size_t num_matches_written = 0;
  // The most pairs (and bytes of raw matches) staged at once: what the database held for
  // images whose pairs had not all arrived.
  size_t most_staged_pairs = 0;
  size_t most_staged_bytes = 0;
  // --refine_keypoints: the raw matches of this call's written pairs, and those of them that
  // the evidence filter kept (KeypointRefinementOptions::evidence).
  size_t num_raw_matches_seen_as_evidence = 0;
  size_t num_raw_matches_kept_as_evidence = 0;
  bool refined = false;  // The keypoint refinement ran in this call (it runs once per job).
  KeypointRefinementStats refinement;
};

class MatchImportJob {
 public:
  using ProgressFn = std::function<void(size_t done, size_t total)>;
  using WarningFn = std::function<void(const std::string&)>;

  // All images named in `pairs` must already be in the database.
  MatchImportJob(ColmapDatabase* database, std::vector<ImagePair> pairs, MatchImportOptions options);
  // The pairs in PairProcessingOrder (db_io/pair_order.h), loaded one at a time.
  MatchImportStats Run(MatchSource& source, const ProgressFn& progress = {}, const WarningFn& warn = {});
  // The pairs in the stream's order of arrival: the same database.
  MatchImportStats Run(MatchStream& stream, const ProgressFn& progress = {}, const WarningFn& warn = {});

 private:
  enum PairState { kPending = 0, kStaged = 1, kWritten = 2, kFailed = 3 };
  enum class ImageMode { kQuantized, kFixed, kRaw };

  void CreateJobTables();
  std::string Fingerprint() const;
  void StartOrResume();
  void LoadState();
  void StagePair(size_t index, const std::vector<RawMatch>& matches);
  // In the caller's transaction when there is one (the state commits with the data).
  void SetPairState(size_t index, PairState state);
  void MarkFailed(size_t index);
  void ImageProcessed(image_t image_id);
  void FinalizeImage(image_t image_id);
  void FinalizeReadyPairs(image_t image_id);
  // `shared`: the assigner of `shared_id`, one of the pair's images.
  void FinalizePair(size_t index, image_t shared_id, const HlocKeypointAssigner& shared);
  // After the last pair, in the caller's transaction: the quantized images' keypoints
  // refined from the observations the pairs left, which are then deleted.
  void RefineWrittenKeypoints();
  void RankPairsAsHloc();
  std::vector<ScoredKeypoint> HlocKeypointsOf(image_t image_id) const;
  void ValidateMatches(size_t index, const std::vector<RawMatch>& matches) const;
  bool IsFinal(image_t image_id) const;

  ColmapDatabase* db_;
  std::vector<ImagePair> pairs_;
  MatchImportOptions options_;
  std::vector<std::pair<image_t, image_t>> pair_ids_;
  std::vector<PairState> state_;
  std::map<image_t, size_t> remaining_;  // Pairs of an image not yet staged or failed.
  std::map<image_t, ImageMode> mode_;
  std::map<image_t, std::pair<uint64_t, uint64_t>> image_size_;
  std::set<image_t> final_;
  std::vector<size_t> hloc_rank_;  // Position of each pair in hloc's processing order.
  size_t staged_pairs_ = 0, staged_bytes_ = 0;
  MatchImportStats stats_;
};

}  // namespace cgmatch
