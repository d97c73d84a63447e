#include "db_io/colmap_database.h"

#include <fcntl.h>  // AT_FDCWD
#include <stdio.h>  // renameat2, RENAME_NOREPLACE
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "db_io/atomic_file.h"

namespace cgmatch {
namespace {

// COLMAP 3.8's schema (src/base/database.cc), so that Debian's colmap 3.8 reads it.
constexpr const char* kColmap38Schema = R"SQL(
CREATE TABLE IF NOT EXISTS cameras
  (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
   model INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL,
   params BLOB, prior_focal_length INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS images
  (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
   name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL,
   prior_qw REAL, prior_qx REAL, prior_qy REAL, prior_qz REAL,
   prior_tx REAL, prior_ty REAL, prior_tz REAL,
   CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647),
   FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));
CREATE UNIQUE INDEX IF NOT EXISTS index_name ON images(name);
CREATE TABLE IF NOT EXISTS keypoints
  (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
   data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS descriptors
  (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
   data BLOB, FOREIGN KEY(image_id) REFERENCES images(image_id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS matches
  (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
   data BLOB);
CREATE TABLE IF NOT EXISTS two_view_geometries
  (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL,
   data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);
)SQL";

constexpr const char* kRequiredTables[] = {"cameras", "images", "keypoints", "matches",
                                           "two_view_geometries"};

// COLMAP's SensorType::CAMERA.
constexpr int kSensorTypeCamera = 0;

Blob ReadBlobColumns(const SqliteStatement& stmt, int first_col) {
  Blob blob;
  blob.rows = stmt.ColumnInt64(first_col);
  blob.cols = stmt.ColumnInt64(first_col + 1);
  blob.data = stmt.ColumnBlob(first_col + 2);
  return blob;
}

std::array<double, 9> Transpose3(const std::array<double, 9>& m) {
  return {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]};
}

std::array<double, 9> Inverse3(const std::array<double, 9>& m) {
  const double c00 = m[4] * m[8] - m[5] * m[7];
  const double c01 = m[5] * m[6] - m[3] * m[8];
  const double c02 = m[3] * m[7] - m[4] * m[6];
  const double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
  if (det == 0.0) return m;  // A degenerate H stays as stored, as COLMAP's Eigen inverse would give inf.
  const double s = 1.0 / det;
  return {c00 * s,
          (m[2] * m[7] - m[1] * m[8]) * s,
          (m[1] * m[5] - m[2] * m[4]) * s,
          c01 * s,
          (m[0] * m[8] - m[2] * m[6]) * s,
          (m[2] * m[3] - m[0] * m[5]) * s,
          c02 * s,
          (m[1] * m[6] - m[0] * m[7]) * s,
          (m[0] * m[4] - m[1] * m[3]) * s};
}

// Row-major rotation matrix of a unit quaternion (w, x, y, z).
std::array<double, 9> QuaternionToRotation(const std::array<double, 4>& q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  const double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

template <size_t N>
std::array<double, N> FixedFromBytes(const std::vector<uint8_t>& bytes, const std::array<double, N>& fallback,
                                     const std::string& what) {
  if (bytes.empty()) return fallback;
  const auto values = DoublesFromBytes(bytes, what);
  if (values.size() != N) {
    throw std::runtime_error(what + ": expected " + std::to_string(N) + " float64 values, got " +
                             std::to_string(values.size()));
  }
  std::array<double, N> out{};
  for (size_t i = 0; i < N; ++i) out[i] = values[i];
  return out;
}

template <size_t N>
std::vector<uint8_t> FixedToBytes(const std::array<double, N>& values) {
  return DoublesToBytes(std::vector<double>(values.begin(), values.end()));
}

std::string PairLabel(image_t a, image_t b) {
  return "image pair (" + std::to_string(a) + ", " + std::to_string(b) + ")";
}

}  // namespace

TwoViewGeometry TwoViewGeometry::Inverted() const {
  TwoViewGeometry inv = *this;
  for (auto& m : inv.inlier_matches) std::swap(m.idx1, m.idx2);
  inv.F = Transpose3(F);
  inv.E = Transpose3(E);
  inv.H = Inverse3(H);
  inv.qvec = {qvec[0], -qvec[1], -qvec[2], -qvec[3]};
  const auto R = QuaternionToRotation(qvec);
  for (int i = 0; i < 3; ++i) {
    inv.tvec[i] = -(R[0 * 3 + i] * tvec[0] + R[1 * 3 + i] * tvec[1] + R[2 * 3 + i] * tvec[2]);
  }
  return inv;
}

namespace {

void WriteSchema(SqliteConnection& db) {
  SqliteTransaction txn(db);
  db.Execute(kColmap38Schema);
  txn.Commit();
}

// A new database appears under its name only with its whole schema: it is written under a
// temporary name and linked into place. A kill while a database is being created (the
// first moments of every import or match job) would otherwise leave a file without tables
// that COLMAP and a resumed run's checks call "not a COLMAP database". Neither link() nor
// the no-replace rename that stands in where the file system has no hard links replaces a
// database that another process created meanwhile. Returns whether this call put it there.
bool CreateWithSchemaIfMissing(const std::string& path, ColmapDatabase::Mode mode) {
  namespace fs = std::filesystem;
  if (mode != ColmapDatabase::Mode::kCreateIfMissing) return false;
  // Also when the database exists: a creator killed between its link and its clean-up left
  // its temporary behind as a second name of the database.
  RemoveStaleTemporaries(path);
  std::error_code error;
  if (fs::exists(path, error)) return false;
  const std::string temporary = TemporaryPathFor(path);
  fs::remove(temporary, error);
  try {
    SqliteConnection db(temporary, true);
    WriteSchema(db);
  } catch (const DatabaseError& e) {
    // The user named `path`: the message does too (an unwritable folder, a full disk).
    fs::remove(temporary, error);
    fs::remove(temporary + "-journal", error);
    std::string message = e.what();
    for (size_t at = message.find(temporary); at != std::string::npos; at = message.find(temporary, at + path.size())) {
      message.replace(at, temporary.size(), path);
    }
    throw DatabaseError(message);
  }
  int link_error = link(temporary.c_str(), path.c_str()) == 0 ? 0 : errno;
  if (link_error == EPERM || link_error == ENOTSUP || link_error == EOPNOTSUPP || link_error == EMLINK) {
    link_error = renameat2(AT_FDCWD, temporary.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0 ? 0 : errno;
  }
  fs::remove(temporary, error);
  if (link_error == 0) return true;
  // Another process's database is in place (EEXIST), or another creator sharing this
  // process's temporary name (a thread) linked it first: either way there is one to open.
  if (fs::exists(path, error)) return false;
  throw DatabaseError("cannot create database " + path + ": " + std::strerror(link_error));
}

}  // namespace

ColmapDatabase::ColmapDatabase(const std::string& path, Mode mode)
    : created_(CreateWithSchemaIfMissing(path, mode)), db_(path, mode == Mode::kCreateIfMissing) {
  // An existing empty file (a user's `touch`, an older version's interrupted start) gets
  // the schema in place.
  if (mode == Mode::kCreateIfMissing && !db_.TableExists("images")) {
    CreateSchema();
  }
  for (const char* table : kRequiredTables) {
    if (!db_.TableExists(table)) {
      throw DatabaseError(path + ": not a COLMAP database (no table '" + table + "')");
    }
  }
  // Newer COLMAP may lack the descriptors table we delete from; create it harmlessly.
  db_.Execute(
      "CREATE TABLE IF NOT EXISTS descriptors (image_id INTEGER PRIMARY KEY NOT NULL, "
      "rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);");
  DetectFlavour();
}

void ColmapDatabase::CreateSchema() { WriteSchema(db_); }

void ColmapDatabase::DetectFlavour() {
  if (db_.TableExists("frames") && db_.TableExists("frame_data")) {
    flavour_ = SchemaFlavour::kColmap4;
  } else if (!db_.ColumnExists("images", "prior_qw")) {
    flavour_ = SchemaFlavour::kColmap39to311;
  } else {
    flavour_ = SchemaFlavour::kColmap38;
  }
}

camera_t ColmapDatabase::AddCamera(const Camera& camera) {
  const auto& model = CameraModelById(camera.model_id);
  if (static_cast<int>(camera.params.size()) != model.num_params) {
    throw std::invalid_argument(std::string("camera of model ") + model.name + " needs " +
                                std::to_string(model.num_params) + " parameters");
  }
  SqliteStatement stmt(db_,
                       "INSERT INTO cameras(camera_id, model, width, height, params, "
                       "prior_focal_length) VALUES(?, ?, ?, ?, ?, ?);");
  if (camera.camera_id != 0) {
    stmt.BindInt64(1, camera.camera_id);
  } else {
    stmt.BindNull(1);
  }
  stmt.BindInt64(2, camera.model_id);
  stmt.BindInt64(3, static_cast<int64_t>(camera.width));
  stmt.BindInt64(4, static_cast<int64_t>(camera.height));
  const auto bytes = DoublesToBytes(camera.params);
  stmt.BindBlob(5, bytes.data(), bytes.size());
  stmt.BindInt64(6, camera.has_prior_focal_length ? 1 : 0);
  stmt.Step();
  return static_cast<camera_t>(db_.LastInsertRowId());
}

std::vector<Camera> ColmapDatabase::ReadCameras() const {
  SqliteStatement stmt(db_,
                       "SELECT camera_id, model, width, height, params, prior_focal_length "
                       "FROM cameras ORDER BY camera_id;");
  std::vector<Camera> cameras;
  while (stmt.Step()) {
    Camera camera;
    camera.camera_id = static_cast<camera_t>(stmt.ColumnInt64(0));
    camera.model_id = static_cast<int>(stmt.ColumnInt64(1));
    camera.width = static_cast<uint64_t>(stmt.ColumnInt64(2));
    camera.height = static_cast<uint64_t>(stmt.ColumnInt64(3));
    camera.params =
        DoublesFromBytes(stmt.ColumnBlob(4), "camera " + std::to_string(camera.camera_id));
    camera.has_prior_focal_length = stmt.ColumnInt64(5) != 0;
    cameras.push_back(std::move(camera));
  }
  return cameras;
}

std::optional<Camera> ColmapDatabase::ReadCamera(camera_t camera_id) const {
  for (auto& camera : ReadCameras()) {
    if (camera.camera_id == camera_id) return camera;
  }
  return std::nullopt;
}

image_t ColmapDatabase::AddImage(const std::string& name, camera_t camera_id, image_t image_id) {
  if (name.empty()) throw std::invalid_argument("image with an empty name");
  if (FindImage(name)) throw std::invalid_argument("image '" + name + "' is already in " + path());
  SqliteStatement stmt(db_, "INSERT INTO images(image_id, name, camera_id) VALUES(?, ?, ?);");
  if (image_id != 0) {
    stmt.BindInt64(1, image_id);
  } else {
    stmt.BindNull(1);
  }
  stmt.BindText(2, name);
  stmt.BindInt64(3, camera_id);
  stmt.Step();
  const auto id = static_cast<image_t>(db_.LastInsertRowId());
  if (flavour_ == SchemaFlavour::kColmap4) AddFrameForImage(id, camera_id);
  return id;
}

// COLMAP 4 reads images through frames: give each camera a trivial rig (the camera as
// its reference sensor) and each image a frame of that rig, as COLMAP's importer does
// for single-camera rigs.
void ColmapDatabase::AddFrameForImage(image_t image_id, camera_t camera_id) {
  int64_t rig_id = 0;
  {
    SqliteStatement find(db_,
                         "SELECT rig_id FROM rigs WHERE ref_sensor_id=? AND ref_sensor_type=?;");
    find.BindInt64(1, camera_id);
    find.BindInt64(2, kSensorTypeCamera);
    if (find.Step()) rig_id = find.ColumnInt64(0);
  }
  if (rig_id == 0) {
    SqliteStatement add(db_, "INSERT INTO rigs(ref_sensor_id, ref_sensor_type) VALUES(?, ?);");
    add.BindInt64(1, camera_id);
    add.BindInt64(2, kSensorTypeCamera);
    add.Step();
    rig_id = db_.LastInsertRowId();
  }
  SqliteStatement frame(db_, "INSERT INTO frames(rig_id) VALUES(?);");
  frame.BindInt64(1, rig_id);
  frame.Step();
  const int64_t frame_id = db_.LastInsertRowId();
  SqliteStatement data(db_,
                       "INSERT INTO frame_data(frame_id, data_id, sensor_id, sensor_type) "
                       "VALUES(?, ?, ?, ?);");
  data.BindInt64(1, frame_id);
  data.BindInt64(2, image_id);
  data.BindInt64(3, camera_id);
  data.BindInt64(4, kSensorTypeCamera);
  data.Step();
}

std::optional<ImageRecord> ColmapDatabase::FindImage(const std::string& name) const {
  SqliteStatement stmt(db_, "SELECT image_id, name, camera_id FROM images WHERE name=?;");
  stmt.BindText(1, name);
  if (!stmt.Step()) return std::nullopt;
  return ImageRecord{static_cast<image_t>(stmt.ColumnInt64(0)), stmt.ColumnText(1),
                     static_cast<camera_t>(stmt.ColumnInt64(2))};
}

std::vector<ImageRecord> ColmapDatabase::ReadImages() const {
  SqliteStatement stmt(db_, "SELECT image_id, name, camera_id FROM images ORDER BY image_id;");
  std::vector<ImageRecord> images;
  while (stmt.Step()) {
    images.push_back({static_cast<image_t>(stmt.ColumnInt64(0)), stmt.ColumnText(1),
                      static_cast<camera_t>(stmt.ColumnInt64(2))});
  }
  return images;
}

bool ColmapDatabase::ExistsKeypoints(image_t image_id) const {
  SqliteStatement stmt(db_, "SELECT 1 FROM keypoints WHERE image_id=?;");
  stmt.BindInt64(1, image_id);
  return stmt.Step();
}

void ColmapDatabase::WriteKeypoints(image_t image_id, const std::vector<Keypoint>& keypoints) {
  const Blob blob = KeypointsToBlob(keypoints);
  SqliteStatement stmt(db_,
                       "INSERT OR REPLACE INTO keypoints(image_id, rows, cols, data) "
                       "VALUES(?, ?, ?, ?);");
  stmt.BindInt64(1, image_id);
  stmt.BindInt64(2, blob.rows);
  stmt.BindInt64(3, blob.cols);
  stmt.BindBlob(4, blob.data.data(), blob.data.size());
  stmt.Step();
}

std::vector<Keypoint> ColmapDatabase::ReadKeypoints(image_t image_id) const {
  SqliteStatement stmt(db_, "SELECT rows, cols, data FROM keypoints WHERE image_id=?;");
  stmt.BindInt64(1, image_id);
  if (!stmt.Step()) return {};
  return KeypointsFromBlob(ReadBlobColumns(stmt, 0),
                           path() + ": keypoints of image " + std::to_string(image_id));
}

size_t ColmapDatabase::NumKeypoints(image_t image_id) const {
  SqliteStatement stmt(db_, "SELECT rows FROM keypoints WHERE image_id=?;");
  stmt.BindInt64(1, image_id);
  return stmt.Step() ? static_cast<size_t>(stmt.ColumnInt64(0)) : 0;
}

void ColmapDatabase::WriteMatches(image_t image_id1, image_t image_id2,
                                  const std::vector<FeatureMatch>& matches) {
  if (image_id1 == image_id2) throw std::invalid_argument("matches of an image with itself");
  std::vector<FeatureMatch> stored = matches;
  if (SwapImagePair(image_id1, image_id2)) {
    for (auto& m : stored) std::swap(m.idx1, m.idx2);
  }
  const Blob blob = MatchesToBlob(stored);
  SqliteStatement stmt(db_,
                       "INSERT OR REPLACE INTO matches(pair_id, rows, cols, data) "
                       "VALUES(?, ?, ?, ?);");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  stmt.BindInt64(2, blob.rows);
  stmt.BindInt64(3, blob.cols);
  stmt.BindBlob(4, blob.data.data(), blob.data.size());
  stmt.Step();
}

std::vector<FeatureMatch> ColmapDatabase::ReadMatches(image_t image_id1, image_t image_id2) const {
  SqliteStatement stmt(db_, "SELECT rows, cols, data FROM matches WHERE pair_id=?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  if (!stmt.Step()) return {};
  auto matches = MatchesFromBlob(ReadBlobColumns(stmt, 0),
                                 path() + ": matches of " + PairLabel(image_id1, image_id2));
  if (SwapImagePair(image_id1, image_id2)) {
    for (auto& m : matches) std::swap(m.idx1, m.idx2);
  }
  return matches;
}

bool ColmapDatabase::ExistsMatches(image_t image_id1, image_t image_id2) const {
  SqliteStatement stmt(db_, "SELECT 1 FROM matches WHERE pair_id=?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  return stmt.Step();
}

std::vector<std::pair<image_t, image_t>> ColmapDatabase::ReadMatchedPairs() const {
  SqliteStatement stmt(db_, "SELECT pair_id FROM matches ORDER BY pair_id;");
  std::vector<std::pair<image_t, image_t>> pairs;
  while (stmt.Step()) pairs.push_back(PairIdToImagePair(static_cast<pair_id_t>(stmt.ColumnInt64(0))));
  return pairs;
}

void ColmapDatabase::WriteTwoViewGeometry(image_t image_id1, image_t image_id2,
                                          const TwoViewGeometry& geometry) {
  const TwoViewGeometry g = SwapImagePair(image_id1, image_id2) ? geometry.Inverted() : geometry;
  const Blob blob = MatchesToBlob(g.inlier_matches);
  SqliteStatement stmt(db_,
                       "INSERT OR REPLACE INTO two_view_geometries"
                       "(pair_id, rows, cols, data, config, F, E, H, qvec, tvec) "
                       "VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?);");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  stmt.BindInt64(2, blob.rows);
  stmt.BindInt64(3, blob.cols);
  stmt.BindBlob(4, blob.data.data(), blob.data.size());
  stmt.BindInt64(5, static_cast<int>(g.config));
  const std::vector<uint8_t> cols[] = {FixedToBytes(g.F), FixedToBytes(g.E), FixedToBytes(g.H),
                                       FixedToBytes(g.qvec), FixedToBytes(g.tvec)};
  for (int i = 0; i < 5; ++i) stmt.BindBlob(6 + i, cols[i].data(), cols[i].size());
  stmt.Step();
}

std::optional<TwoViewGeometry> ColmapDatabase::ReadTwoViewGeometry(image_t image_id1,
                                                                   image_t image_id2) const {
  SqliteStatement stmt(db_,
                       "SELECT rows, cols, data, config, F, E, H, qvec, tvec "
                       "FROM two_view_geometries WHERE pair_id=?;");
  stmt.BindInt64(1, static_cast<int64_t>(ImagePairToPairId(image_id1, image_id2)));
  if (!stmt.Step()) return std::nullopt;
  const std::string what = path() + ": two-view geometry of " + PairLabel(image_id1, image_id2);
  TwoViewGeometry g;
  g.inlier_matches = MatchesFromBlob(ReadBlobColumns(stmt, 0), what);
  g.config = static_cast<TwoViewConfig>(stmt.ColumnInt64(3));
  g.F = FixedFromBytes(stmt.ColumnBlob(4), g.F, what + " F");
  g.E = FixedFromBytes(stmt.ColumnBlob(5), g.E, what + " E");
  g.H = FixedFromBytes(stmt.ColumnBlob(6), g.H, what + " H");
  g.qvec = FixedFromBytes(stmt.ColumnBlob(7), g.qvec, what + " qvec");
  g.tvec = FixedFromBytes(stmt.ColumnBlob(8), g.tvec, what + " tvec");
  return SwapImagePair(image_id1, image_id2) ? g.Inverted() : g;
}

size_t ColmapDatabase::NumVerifiedPairs() const {
  SqliteStatement stmt(db_, "SELECT count(*) FROM two_view_geometries WHERE rows > 0;");
  stmt.Step();
  return static_cast<size_t>(stmt.ColumnInt64(0));
}

void ColmapDatabase::DeleteFeatures(image_t image_id) {
  for (const char* table : {"keypoints", "descriptors"}) {
    SqliteStatement stmt(db_, std::string("DELETE FROM ") + table + " WHERE image_id=?;");
    stmt.BindInt64(1, image_id);
    stmt.Step();
  }
  // pair_id = kMaxNumImages * min + max: the pairs of image_id are those whose min or max
  // component equals it.
  for (const char* table : {"matches", "two_view_geometries"}) {
    SqliteStatement stmt(db_, std::string("DELETE FROM ") + table +
                                  " WHERE pair_id % 2147483647 = ?1 OR pair_id / 2147483647 = ?1;");
    stmt.BindInt64(1, image_id);
    stmt.Step();
  }
  // cgmatch's rows beside them (db_io/match_import_job.h), which would otherwise outlive
  // the keypoints and matches they describe.
  for (const char* table : {"cgmatch_keypoint_scores", "cgmatch_hloc_keypoints"}) {
    if (!db_.TableExists(table)) continue;
    SqliteStatement stmt(db_, std::string("DELETE FROM ") + table + " WHERE image_id = ?;");
    stmt.BindInt64(1, image_id);
    stmt.Step();
  }
  for (const char* table : {"cgmatch_match_scores", "cgmatch_pair_orientation"}) {
    if (!db_.TableExists(table)) continue;
    SqliteStatement stmt(db_, std::string("DELETE FROM ") + table +
                                  " WHERE pair_id % 2147483647 = ?1 OR pair_id / 2147483647 = ?1;");
    stmt.BindInt64(1, image_id);
    stmt.Step();
  }
  if (db_.TableExists("cgmatch_track_observations")) {
    SqliteStatement stmt(db_, "DELETE FROM cgmatch_track_observations WHERE image_id0 = ?1 OR image_id1 = ?1;");
    stmt.BindInt64(1, image_id);
    stmt.Step();
  }
}

size_t ColmapDatabase::CountRows(const std::string& table) const {
  SqliteStatement stmt(db_, "SELECT count(*) FROM \"" + table + "\";");
  stmt.Step();
  return static_cast<size_t>(stmt.ColumnInt64(0));
}

}  // namespace cgmatch
