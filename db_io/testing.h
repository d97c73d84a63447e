// Helpers shared by the db_io tests (header-only, test targets only).
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "db_io/colmap_database.h"
#include "db_io/match_import_job.h"
#include "db_io/side_tables.h"

namespace cgmatch::testing {

class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "cgmatch_test_XXXXXX").string();
    path_ = mkdtemp(tmpl.data());
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// A whole file's bytes ("" when it cannot be read).
inline std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

// Everything a COLMAP reader sees, keyed by image names so that two databases built in
// different orders compare equal when their contents are the same.
inline std::string CanonicalDump(const ColmapDatabase& db, bool with_keypoints = true) {
  std::ostringstream s;
  s.precision(9);
  std::map<image_t, std::string> names;
  for (const auto& image : db.ReadImages()) names[image.image_id] = image.name;
  std::map<std::string, image_t> ids;
  for (const auto& [id, name] : names) ids[name] = id;
  for (const auto& [name, id] : ids) {
    if (!with_keypoints) continue;
    s << "image " << name << "\n";
    for (const auto& k : db.ReadKeypoints(id)) s << "  kp " << k.x << " " << k.y << "\n";
  }
  std::map<std::pair<std::string, std::string>, std::pair<image_t, image_t>> pairs;
  for (const auto& [a, b] : db.ReadMatchedPairs()) {
    if (names[a] < names[b]) {
      pairs[{names[a], names[b]}] = {a, b};
    } else {
      pairs[{names[b], names[a]}] = {b, a};
    }
  }
  for (const auto& [key, ids2] : pairs) {
    s << "pair " << key.first << " " << key.second << "\n";
    const auto kp0 = db.ReadKeypoints(ids2.first);
    const auto kp1 = db.ReadKeypoints(ids2.second);
    for (const auto& m : db.ReadMatches(ids2.first, ids2.second)) {
      s << "  " << kp0.at(m.idx1).x << "," << kp0.at(m.idx1).y << " " << kp1.at(m.idx2).x << ","
        << kp1.at(m.idx2).y << "\n";
    }
  }
  return s.str();
}

// Everything, by id and bit for bit (hexadecimal floats): images with their ids and cameras,
// keypoints, matches as keypoint indices, and cgmatch's scores, hloc keypoints and pair
// orientations. Equal dumps: the same database for COLMAP, hloc export and a resume.
inline std::string ExactDump(const ColmapDatabase& db) {
  std::ostringstream s;
  s << std::hexfloat;
  for (const auto& image : db.ReadImages()) {
    s << "image " << image.image_id << " " << image.name << " camera " << image.camera_id << "\n";
    for (const auto& k : db.ReadKeypoints(image.image_id)) s << "  kp " << k.x << " " << k.y << "\n";
    for (float v : ReadKeypointScores(db, image.image_id)) s << "  score " << v << "\n";
    for (const auto& k : ReadHlocKeypoints(db, image.image_id)) s << "  hloc " << k.x << " " << k.y << " " << k.score << "\n";
  }
  for (const auto& [a, b] : db.ReadMatchedPairs()) {
    s << "pair " << a << " " << b << " image0 " << ReadPairImage0(db, a, b).value_or(0) << "\n";
    for (const auto& m : db.ReadMatches(a, b)) s << "  " << m.idx1 << " " << m.idx2 << "\n";
    for (float v : ReadMatchScores(db, a, b)) s << "  score " << v << "\n";
  }
  return s.str();
}

// gtest's diff of two large strings is quadratic: report the first differing line instead.
inline std::string FirstDifference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  for (int line = 1;; ++line) {
    const bool ga = static_cast<bool>(std::getline(sa, la)), gb = static_cast<bool>(std::getline(sb, lb));
    if (!ga && !gb) return "";
    if (!ga || !gb || la != lb) {
      return "line " + std::to_string(line) + ": '" + (ga ? la : "<end>") + "' vs '" + (gb ? lb : "<end>") + "'";
    }
  }
}

#define EXPECT_SAME_DUMP(a, b)                                  \
  do {                                                          \
    const std::string diff_ = ::cgmatch::testing::FirstDifference((a), (b)); \
    EXPECT_TRUE(diff_.empty()) << diff_;                        \
  } while (0)

}  // namespace cgmatch::testing
