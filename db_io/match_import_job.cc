#include "db_io/match_import_job.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace cgmatch {
namespace {

constexpr const char* kJobSchema = R"SQL(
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
)SQL";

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

uint64_t Fnv1a(const std::string& text, uint64_t hash = 1469598103934665603ull) {
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

std::string PairName(const ImagePair& p) { return "'" + p.name0 + " " + p.name1 + "'"; }

}  // namespace

void MatchImportOptions::Check() const {
  quantizer.Check();
  for (const auto& name : fixed_images) {
    if (raw_images.count(name)) {
      throw std::invalid_argument("image '" + name + "' cannot be both fixed and raw");
    }
  }
}

MatchImportJob::MatchImportJob(ColmapDatabase* database, std::vector<ImagePair> pairs,
                               MatchImportOptions options)
    : db_(database), pairs_(DeduplicatePairs(pairs)), options_(std::move(options)) {
  options_.Check();
  std::map<camera_t, std::pair<uint64_t, uint64_t>> camera_sizes;
  for (const auto& camera : db_->ReadCameras()) camera_sizes[camera.camera_id] = {camera.width, camera.height};
  auto lookup = [&](const std::string& name) {
    const auto image = db_->FindImage(name);
    if (!image) throw std::invalid_argument("image '" + name + "' is not in " + db_->path());
    image_size_[image->image_id] = camera_sizes.at(image->camera_id);
    mode_[image->image_id] = options_.fixed_images.count(name) ? ImageMode::kFixed
                             : options_.raw_images.count(name) ? ImageMode::kRaw
                                                                : ImageMode::kQuantized;
    return image->image_id;
  };
  for (const auto& p : pairs_) {
    if (p.name0 == p.name1) throw std::invalid_argument("self-pair " + PairName(p));
    pair_ids_.push_back({lookup(p.name0), lookup(p.name1)});
  }
}

void MatchImportJob::CreateJobTables() { db_->connection().Execute(kJobSchema); }

std::string MatchImportJob::Fingerprint() const {
  std::ostringstream s;
  s << "cell=" << options_.quantizer.cell_size << " max_error=" << options_.quantizer.max_error
    << " max_kps=" << options_.quantizer.max_keypoints;
  uint64_t hash = Fnv1a("pairs");
  for (const auto& p : pairs_) hash = Fnv1a(p.name0 + '\n' + p.name1 + '\n', hash);
  for (const auto& n : options_.fixed_images) hash = Fnv1a("fixed " + n + '\n', hash);
  for (const auto& n : options_.raw_images) hash = Fnv1a("raw " + n + '\n', hash);
  s << " pairs=" << pairs_.size() << " hash=" << std::hex << hash;
  return s.str();
}

void MatchImportJob::StartOrResume() {
  auto& conn = db_->connection();
  SqliteTransaction txn(conn);
  CreateJobTables();
  const std::string fingerprint = Fingerprint();
  bool have_job = false, same = false, complete = false;
  {
    SqliteStatement stmt(conn, "SELECT fingerprint, complete FROM cgmatch_job WHERE id = 1;");
    if (stmt.Step()) {
      have_job = true;
      same = stmt.ColumnText(0) == fingerprint;
      complete = stmt.ColumnInt64(1) != 0;
    }
  }
  // --resume of a job that was never registered (killed before its first commit, or a
  // retry loop's first run) starts it: a retry-with-resume loop must always finish.
  if (options_.resume && have_job) {
    if (!same) {
      throw std::runtime_error(db_->path() + ": --resume given but the database holds a job with other pairs or options");
    }
    txn.Commit();
    return;
  }
  if (have_job && !complete && !options_.overwrite) {
    throw std::runtime_error(db_->path() +
                             ": an interrupted cgmatch job is in this database; rerun with --resume "
                             "(same pairs and options) or --overwrite to start again");
  }
  conn.Execute("DELETE FROM cgmatch_job; DELETE FROM cgmatch_pair_state; DELETE FROM cgmatch_staged_matches;");
  for (const auto& [image_id, mode] : mode_) {
    const bool has = db_->ExistsKeypoints(image_id);
    if (mode == ImageMode::kFixed) {
      if (!has) throw std::runtime_error("fixed image " + std::to_string(image_id) + " has no keypoints");
      continue;
    }
    if (!has) continue;
    if (!options_.overwrite) {
      std::string name;
      for (const auto& img : db_->ReadImages()) {
        if (img.image_id == image_id) name = img.name;
      }
      throw std::runtime_error(db_->path() + ": image '" + name +
                               "' already has keypoints (from another extractor or an earlier job); "
                               "pass --overwrite to replace them and their matches");
    }
    db_->DeleteFeatures(image_id);
    SqliteStatement del(conn, "DELETE FROM cgmatch_keypoint_scores WHERE image_id = ?;");
    del.BindInt64(1, image_id);
    del.Step();
  }
  SqliteStatement insert(conn, "INSERT INTO cgmatch_job(id, fingerprint, complete) VALUES(1, ?, 0);");
  insert.BindText(1, fingerprint);
  insert.Step();
  txn.Commit();
}

void MatchImportJob::LoadState() {
  auto& conn = db_->connection();
  state_.assign(pairs_.size(), kPending);
  {
    SqliteStatement stmt(conn, "SELECT pair_index, state FROM cgmatch_pair_state;");
    while (stmt.Step()) {
      const auto index = static_cast<size_t>(stmt.ColumnInt64(0));
      if (index < state_.size()) state_[index] = static_cast<PairState>(stmt.ColumnInt64(1));
    }
  }
  remaining_.clear();
  for (const auto& [image_id, mode] : mode_) remaining_[image_id] = 0;
  for (size_t i = 0; i < pairs_.size(); ++i) {
    if (state_[i] != kPending) {
      ++stats_.num_pairs_resumed;
      continue;
    }
    ++remaining_[pair_ids_[i].first];
    ++remaining_[pair_ids_[i].second];
  }
  final_.clear();
  SqliteStatement scored(conn, "SELECT 1 FROM cgmatch_keypoint_scores WHERE image_id = ?;");
  for (const auto& [image_id, mode] : mode_) {
    scored.Reset();
    scored.BindInt64(1, image_id);
    if (mode == ImageMode::kFixed || scored.Step()) final_.insert(image_id);
  }
}

bool MatchImportJob::IsFinal(image_t image_id) const { return final_.count(image_id) > 0; }

void MatchImportJob::ValidateMatches(size_t index, const std::vector<RawMatch>& matches) const {
  const ImagePair& pair = pairs_[index];
  const auto [w0, h0] = image_size_.at(pair_ids_[index].first);
  const auto [w1, h1] = image_size_.at(pair_ids_[index].second);
  for (size_t i = 0; i < matches.size(); ++i) {
    const auto& m = matches[i];
    const bool finite = std::isfinite(m.x0) && std::isfinite(m.y0) && std::isfinite(m.x1) &&
                        std::isfinite(m.y1) && std::isfinite(m.score) && m.score >= 0;
    const bool inside = m.x0 >= 0 && m.y0 >= 0 && m.x0 <= w0 && m.y0 <= h0 && m.x1 >= 0 &&
                        m.y1 >= 0 && m.x1 <= w1 && m.y1 <= h1;
    if (!finite || !inside) {
      std::ostringstream s;
      s << "pair " << PairName(pair) << ", match " << i << " (" << m.x0 << ", " << m.y0 << ") -> ("
        << m.x1 << ", " << m.y1 << ") score " << m.score
        << (finite ? " lies outside the images" : " is not finite/non-negative");
      throw PairSourceError(s.str());
    }
  }
}

void MatchImportJob::StagePair(size_t index, const std::vector<RawMatch>& matches) {
  auto& conn = db_->connection();
  SqliteTransaction txn(conn);
  SqliteStatement stage(conn,
                        "INSERT OR REPLACE INTO cgmatch_staged_matches(pair_index, image_id0, image_id1, data) "
                        "VALUES(?, ?, ?, ?);");
  stage.BindInt64(1, static_cast<int64_t>(index));
  stage.BindInt64(2, pair_ids_[index].first);
  stage.BindInt64(3, pair_ids_[index].second);
  stage.BindBlob(4, matches.data(), matches.size() * sizeof(RawMatch));
  stage.Step();
  SetPairState(index, kStaged);
  txn.Commit();
}

void MatchImportJob::SetPairState(size_t index, PairState state) {
  SqliteStatement mark(db_->connection(), "INSERT OR REPLACE INTO cgmatch_pair_state(pair_index, state) VALUES(?, ?);");
  mark.BindInt64(1, static_cast<int64_t>(index));
  mark.BindInt64(2, state);
  mark.Step();
  state_[index] = state;
}

void MatchImportJob::MarkFailed(size_t index) {
  SetPairState(index, kFailed);
  ++stats_.num_pairs_failed;
}

void MatchImportJob::FinalizeImage(image_t image_id) {
  auto& conn = db_->connection();
  SqliteTransaction txn(conn);
  // Staged pairs in the order of the partner's image id, so the sums do not depend on
  // the order of the pair list.
  SqliteStatement stmt(conn,
                       "SELECT image_id0, image_id1, data FROM cgmatch_staged_matches "
                       "WHERE image_id0 = ?1 OR image_id1 = ?1 "
                       "ORDER BY CASE WHEN image_id0 = ?1 THEN image_id1 ELSE image_id0 END;");
  stmt.BindInt64(1, image_id);
  CellAccumulator cells(options_.quantizer);
  std::vector<std::pair<Keypoint, float>> points;
  const bool raw = mode_.at(image_id) == ImageMode::kRaw;
  while (stmt.Step()) {
    const bool first = static_cast<image_t>(stmt.ColumnInt64(0)) == image_id;
    for (const auto& m : RawMatchesFromBytes(stmt.ColumnBlob(2))) {
      const Keypoint p = first ? Keypoint{m.x0, m.y0} : Keypoint{m.x1, m.y1};
      if (raw) {
        points.push_back({p, m.score});
      } else {
        cells.Add(p.x, p.y, m.score);
      }
    }
  }
  const std::vector<ScoredKeypoint> scored = raw ? DistinctPoints(points) : cells.Finalize();
  std::vector<Keypoint> keypoints;
  std::vector<float> scores;
  for (const auto& k : scored) {
    keypoints.push_back(k.point);
    scores.push_back(k.score);
  }
  db_->WriteKeypoints(image_id, keypoints);
  SqliteStatement save(conn, "INSERT OR REPLACE INTO cgmatch_keypoint_scores(image_id, data) VALUES(?, ?);");
  save.BindInt64(1, image_id);
  const auto bytes = FloatsToBytes(scores.data(), scores.size());
  save.BindBlob(2, bytes.data(), bytes.size());
  save.Step();
  txn.Commit();
  final_.insert(image_id);
  ++stats_.num_images_written;
}

void MatchImportJob::FinalizePair(size_t index) {
  auto& conn = db_->connection();
  auto [id0, id1] = pair_ids_[index];
  SqliteTransaction txn(conn);
  std::vector<RawMatch> raw;
  {
    SqliteStatement stmt(conn, "SELECT data FROM cgmatch_staged_matches WHERE pair_index = ?;");
    stmt.BindInt64(1, static_cast<int64_t>(index));
    if (!stmt.Step()) return;
    raw = RawMatchesFromBytes(stmt.ColumnBlob(0));
  }
  // Assign in the orientation of ascending image ids, so that the one-to-one tie-breaks
  // do not depend on how the pair list orders the pair.
  if (id0 > id1) {
    std::swap(id0, id1);
    for (auto& m : raw) {
      std::swap(m.x0, m.x1);
      std::swap(m.y0, m.y1);
    }
  }
  const KeypointIndex index0(db_->ReadKeypoints(id0), options_.quantizer.max_error);
  const KeypointIndex index1(db_->ReadKeypoints(id1), options_.quantizer.max_error);
  const AssignedMatches assigned = AssignMatches(raw, index0, index1);
  db_->WriteMatches(id0, id1, assigned.matches);
  SqliteStatement save(conn, "INSERT OR REPLACE INTO cgmatch_match_scores(pair_id, data) VALUES(?, ?);");
  save.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(id0, id1)));
  const auto bytes = FloatsToBytes(assigned.scores.data(), assigned.scores.size());
  save.BindBlob(2, bytes.data(), bytes.size());
  save.Step();
  SqliteStatement del(conn, "DELETE FROM cgmatch_staged_matches WHERE pair_index = ?;");
  del.BindInt64(1, static_cast<int64_t>(index));
  del.Step();
  SetPairState(index, kWritten);
  txn.Commit();
  stats_.num_matches_written += assigned.matches.size();
}

void MatchImportJob::FinalizeReadyPairs(image_t image_id) {
  std::vector<size_t> ready;
  {
    SqliteStatement stmt(db_->connection(),
                         "SELECT pair_index, image_id0, image_id1 FROM cgmatch_staged_matches "
                         "WHERE image_id0 = ?1 OR image_id1 = ?1 ORDER BY pair_index;");
    stmt.BindInt64(1, image_id);
    while (stmt.Step()) {
      const auto a = static_cast<image_t>(stmt.ColumnInt64(1));
      const auto b = static_cast<image_t>(stmt.ColumnInt64(2));
      if (IsFinal(a) && IsFinal(b)) ready.push_back(static_cast<size_t>(stmt.ColumnInt64(0)));
    }
  }
  for (size_t index : ready) FinalizePair(index);
}

void MatchImportJob::ImageProcessed(image_t image_id) {
  if (remaining_.at(image_id) != 0) return;
  if (!IsFinal(image_id)) FinalizeImage(image_id);
  FinalizeReadyPairs(image_id);
}

MatchImportStats MatchImportJob::Run(MatchSource& source, const ProgressFn& progress, const WarningFn& warn) {
  stats_ = MatchImportStats{};
  stats_.num_pairs = pairs_.size();
  StartOrResume();
  LoadState();
  // Work an interrupted run left between its last commits (an image whose last pair was
  // staged but whose keypoints were not yet written, pairs ready to be written).
  for (const auto& [image_id, mode] : mode_) ImageProcessed(image_id);
  size_t done = stats_.num_pairs_resumed;
  if (progress) progress(done, pairs_.size());
  for (size_t i = 0; i < pairs_.size(); ++i) {
    if (state_[i] != kPending) continue;
    try {
      const std::vector<RawMatch> matches = source.Load(pairs_[i]);
      ValidateMatches(i, matches);
      StagePair(i, matches);
    } catch (const PairSourceError& e) {
      if (!options_.skip_failed_pairs) throw;
      if (warn) warn(std::string("skipping pair: ") + e.what());
      MarkFailed(i);
    }
    --remaining_[pair_ids_[i].first];
    --remaining_[pair_ids_[i].second];
    ImageProcessed(pair_ids_[i].first);
    ImageProcessed(pair_ids_[i].second);
    if (progress) progress(++done, pairs_.size());
  }
  db_->connection().Execute("UPDATE cgmatch_job SET complete = 1 WHERE id = 1;");
  return stats_;
}

std::vector<float> ReadKeypointScores(const ColmapDatabase& database, image_t image_id) {
  if (!database.connection().TableExists("cgmatch_keypoint_scores")) return {};
  SqliteStatement stmt(database.connection(), "SELECT data FROM cgmatch_keypoint_scores WHERE image_id = ?;");
  stmt.BindInt64(1, image_id);
  return stmt.Step() ? FloatsFromBytes(stmt.ColumnBlob(0)) : std::vector<float>{};
}

std::vector<float> ReadMatchScores(const ColmapDatabase& database, image_t image_id1, image_t image_id2) {
  if (!database.connection().TableExists("cgmatch_match_scores")) return {};
  SqliteStatement stmt(database.connection(), "SELECT data FROM cgmatch_match_scores WHERE pair_id = ?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  return stmt.Step() ? FloatsFromBytes(stmt.ColumnBlob(0)) : std::vector<float>{};
}

}  // namespace cgmatch
