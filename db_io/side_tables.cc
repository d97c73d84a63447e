#include "db_io/side_tables.h"

#include <algorithm>
#include <cstring>
#include <string>

#include "db_io/sqlite_handle.h"

namespace cgmatch {

namespace {

constexpr const char* kSchema = R"SQL(
CREATE TABLE IF NOT EXISTS cgmatch_job
  (id INTEGER PRIMARY KEY CHECK(id = 1), fingerprint TEXT NOT NULL, complete INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_pair_state
  (pair_index INTEGER PRIMARY KEY NOT NULL, state INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_staged_matches
  (pair_index INTEGER PRIMARY KEY NOT NULL, image_id0 INTEGER NOT NULL,
   image_id1 INTEGER NOT NULL, data BLOB NOT NULL);
CREATE INDEX IF NOT EXISTS cgmatch_staged_image0 ON cgmatch_staged_matches(image_id0);
CREATE INDEX IF NOT EXISTS cgmatch_staged_image1 ON cgmatch_staged_matches(image_id1);
CREATE TABLE IF NOT EXISTS cgmatch_keypoint_scores
  (image_id INTEGER PRIMARY KEY NOT NULL, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_match_scores
  (pair_id INTEGER PRIMARY KEY NOT NULL, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_hloc_keypoints
  (image_id INTEGER PRIMARY KEY NOT NULL, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_pair_orientation
  (pair_id INTEGER PRIMARY KEY NOT NULL, image_id0 INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS cgmatch_track_observations
  (pair_index INTEGER PRIMARY KEY NOT NULL, image_id0 INTEGER NOT NULL,
   image_id1 INTEGER NOT NULL, data BLOB NOT NULL);
)SQL";

}  // namespace

std::vector<uint8_t> FloatsToBytes(const float* values, size_t n) {
  std::vector<uint8_t> bytes(n * sizeof(float));
  if (n) std::memcpy(bytes.data(), values, bytes.size());
  return bytes;
}

std::vector<float> FloatsFromBytes(const std::vector<uint8_t>& bytes) {
  std::vector<float> values(bytes.size() / sizeof(float));
  if (!values.empty()) std::memcpy(values.data(), bytes.data(), values.size() * sizeof(float));
  return values;
}

std::vector<RawMatch> RawMatchesFromBytes(const std::vector<uint8_t>& bytes) {
  static_assert(sizeof(RawMatch) == 5 * sizeof(float));
  std::vector<RawMatch> matches(bytes.size() / sizeof(RawMatch));
  if (!matches.empty()) std::memcpy(matches.data(), bytes.data(), matches.size() * sizeof(RawMatch));
  return matches;
}

// Keypoints in hloc's convention exactly as the quantizer made them (or, after
// --refine_keypoints, as the refinement moved them): COLMAP's table holds x + 0.5 in float32,
// which does not always give x back.
// Stored as (x float32, y float32, score float64) records.
std::vector<ScoredKeypoint> HlocKeypointsFromBytes(const std::vector<uint8_t>& bytes) {
  constexpr size_t kRecord = 2 * sizeof(float) + sizeof(double);
  std::vector<ScoredKeypoint> keypoints(bytes.size() / kRecord);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    const uint8_t* r = bytes.data() + i * kRecord;
    std::memcpy(&keypoints[i].x, r, 4);
    std::memcpy(&keypoints[i].y, r + 4, 4);
    std::memcpy(&keypoints[i].score, r + 8, 8);
  }
  return keypoints;
}

std::vector<uint8_t> HlocKeypointsToBytes(const std::vector<ScoredKeypoint>& keypoints) {
  constexpr size_t kRecord = 2 * sizeof(float) + sizeof(double);
  std::vector<uint8_t> bytes(keypoints.size() * kRecord);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    uint8_t* r = bytes.data() + i * kRecord;
    std::memcpy(r, &keypoints[i].x, 4);
    std::memcpy(r + 4, &keypoints[i].y, 4);
    std::memcpy(r + 8, &keypoints[i].score, 8);
  }
  return bytes;
}

void CreateSideTables(ColmapDatabase& database) { database.connection().Execute(kSchema); }

void WriteImageKeypoints(ColmapDatabase& database, image_t image_id, const std::vector<ScoredKeypoint>& scored) {
  auto& conn = database.connection();
  std::vector<Keypoint> keypoints;
  std::vector<float> scores;
  for (const auto& k : scored) {
    keypoints.push_back(HlocToColmap({k.x, k.y}));
    scores.push_back(static_cast<float>(k.score));
  }
  database.WriteKeypoints(image_id, keypoints);
  const auto score_bytes = FloatsToBytes(scores.data(), scores.size());
  const auto hloc_bytes = HlocKeypointsToBytes(scored);
  for (const auto& [table, bytes] : {std::make_pair("cgmatch_keypoint_scores", &score_bytes),
                                     std::make_pair("cgmatch_hloc_keypoints", &hloc_bytes)}) {
    SqliteStatement save(conn, std::string("INSERT OR REPLACE INTO ") + table + "(image_id, data) VALUES(?, ?);");
    save.BindInt64(1, image_id);
    save.BindBlob(2, bytes->data(), bytes->size());
    save.Step();
  }
}

void WritePairMatches(ColmapDatabase& database, image_t image_id0, image_t image_id1, AssignedMatches matches) {
  auto& conn = database.connection();
  // COLMAP keeps a pair with the smaller image id first.
  if (image_id0 > image_id1) {
    std::vector<size_t> order(matches.matches.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return matches.matches[a].idx2 < matches.matches[b].idx2; });
    AssignedMatches swapped;
    for (size_t i : order) {
      swapped.matches.push_back({matches.matches[i].idx2, matches.matches[i].idx1});
      swapped.scores.push_back(matches.scores[i]);
    }
    matches = std::move(swapped);
  }
  const image_t low = std::min(image_id0, image_id1), high = std::max(image_id0, image_id1);
  database.WriteMatches(low, high, matches.matches);
  const auto pair_id = static_cast<int64_t>(ImagePairToPairId(low, high));
  SqliteStatement save(conn, "INSERT OR REPLACE INTO cgmatch_match_scores(pair_id, data) VALUES(?, ?);");
  save.BindInt64(1, pair_id);
  const auto bytes = FloatsToBytes(matches.scores.data(), matches.scores.size());
  save.BindBlob(2, bytes.data(), bytes.size());
  save.Step();
  SqliteStatement orient(conn, "INSERT OR REPLACE INTO cgmatch_pair_orientation(pair_id, image_id0) VALUES(?, ?);");
  orient.BindInt64(1, pair_id);
  orient.BindInt64(2, image_id0);
  orient.Step();
}

std::vector<float> ReadKeypointScores(const ColmapDatabase& database, image_t image_id) {
  if (!database.connection().TableExists("cgmatch_keypoint_scores")) return {};
  SqliteStatement stmt(database.connection(), "SELECT data FROM cgmatch_keypoint_scores WHERE image_id = ?;");
  stmt.BindInt64(1, image_id);
  return stmt.Step() ? FloatsFromBytes(stmt.ColumnBlob(0)) : std::vector<float>{};
}

std::vector<ScoredKeypoint> ReadHlocKeypoints(const ColmapDatabase& database, image_t image_id) {
  if (!database.connection().TableExists("cgmatch_hloc_keypoints")) return {};
  SqliteStatement stmt(database.connection(), "SELECT data FROM cgmatch_hloc_keypoints WHERE image_id = ?;");
  stmt.BindInt64(1, image_id);
  return stmt.Step() ? HlocKeypointsFromBytes(stmt.ColumnBlob(0)) : std::vector<ScoredKeypoint>{};
}

std::optional<image_t> ReadPairImage0(const ColmapDatabase& database, image_t image_id1, image_t image_id2) {
  if (!database.connection().TableExists("cgmatch_pair_orientation")) return std::nullopt;
  SqliteStatement stmt(database.connection(), "SELECT image_id0 FROM cgmatch_pair_orientation WHERE pair_id = ?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  if (!stmt.Step()) return std::nullopt;
  return static_cast<image_t>(stmt.ColumnInt64(0));
}

std::vector<float> ReadMatchScores(const ColmapDatabase& database, image_t image_id1, image_t image_id2) {
  if (!database.connection().TableExists("cgmatch_match_scores")) return {};
  SqliteStatement stmt(database.connection(), "SELECT data FROM cgmatch_match_scores WHERE pair_id = ?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  return stmt.Step() ? FloatsFromBytes(stmt.ColumnBlob(0)) : std::vector<float>{};
}

std::optional<MatchJobState> ReadMatchJobState(const ColmapDatabase& database) {
  if (!database.connection().TableExists("cgmatch_job")) return std::nullopt;
  SqliteStatement stmt(database.connection(), "SELECT complete FROM cgmatch_job WHERE id = 1;");
  if (!stmt.Step()) return std::nullopt;
  MatchJobState state;
  state.complete = stmt.ColumnInt64(0) != 0;
  state.num_staged_pairs =
      database.connection().TableExists("cgmatch_staged_matches") ? database.CountRows("cgmatch_staged_matches") : 0;
  return state;
}

}  // namespace cgmatch
