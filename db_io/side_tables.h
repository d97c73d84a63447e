// cgmatch's own tables in a COLMAP database, beside COLMAP's, and the byte codecs of their
// blobs: one schema that the import job (match_import_job.h), the hloc import and export and
// the tests all read.
//  - the job: cgmatch_job (fingerprint, complete), cgmatch_pair_state, cgmatch_staged_matches
//    (raw matches waiting for an image's quantization), cgmatch_track_observations;
//  - the results: cgmatch_keypoint_scores, cgmatch_match_scores, cgmatch_hloc_keypoints (the
//    keypoints in hloc's convention bit for bit), cgmatch_pair_orientation (hloc's matches0
//    orientation).
// Other steps keep tables of their own beside these (covisibility_scores.h,
// global_descriptor_store.h).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/points.h"
#include "db_io/quantizer.h"

namespace cgmatch {

// The byte layouts of the blobs (native float32 / float64, as every reader of these tables
// on the same machine writes them).
std::vector<uint8_t> FloatsToBytes(const float* values, size_t n);
std::vector<float> FloatsFromBytes(const std::vector<uint8_t>& bytes);
std::vector<RawMatch> RawMatchesFromBytes(const std::vector<uint8_t>& bytes);  // Staged raw matches: 5 float32 each.
std::vector<ScoredKeypoint> HlocKeypointsFromBytes(const std::vector<uint8_t>& bytes);
std::vector<uint8_t> HlocKeypointsToBytes(const std::vector<ScoredKeypoint>& keypoints);

// cgmatch's tables beside COLMAP's: keypoint and match scores, the keypoints in hloc's
// convention bit for bit, and each pair's orientation in the pair list (for hloc export).
void CreateSideTables(ColmapDatabase& database);
// An image's keypoints (hloc's convention) into COLMAP's table and cgmatch's, in the
// caller's transaction.
void WriteImageKeypoints(ColmapDatabase& database, image_t image_id, const std::vector<ScoredKeypoint>& keypoints);
// A pair's matches, image_id0's keypoints first as in the pair list, in the caller's
// transaction.
void WritePairMatches(ColmapDatabase& database, image_t image_id0, image_t image_id1, AssignedMatches matches);

// Scores cgmatch recorded next to the COLMAP tables (for hloc export); empty when the
// keypoints or matches came from elsewhere.
std::vector<float> ReadKeypointScores(const ColmapDatabase& database, image_t image_id);
std::vector<float> ReadMatchScores(const ColmapDatabase& database, image_t image_id1, image_t image_id2);
// The quantizer's keypoints in hloc's convention and their float64 scores, bit for bit
// (empty when the keypoints are not cgmatch's).
std::vector<ScoredKeypoint> ReadHlocKeypoints(const ColmapDatabase& database, image_t image_id);
// Which image of a pair was image0 in the pair list (hloc's matches0 orientation).
std::optional<image_t> ReadPairImage0(const ColmapDatabase& database, image_t image_id1, image_t image_id2);

// The match job's state, when a job has written this database: complete, or interrupted with
// this many pairs staged (a --resume finishes it).
struct MatchJobState {
  bool complete = false;
  size_t num_staged_pairs = 0;
};
std::optional<MatchJobState> ReadMatchJobState(const ColmapDatabase& database);

}  // namespace cgmatch
