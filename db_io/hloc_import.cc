#include "db_io/hloc_import.h"

#include <algorithm>
#include <map>
#include <stdexcept>

#include "db_io/sqlite_handle.h"

namespace cgmatch {

AssignedMatches ReadHlocPairMatches(const HlocMatchesFile& file, const ImagePair& pair, size_t num_keypoints0,
                                    size_t num_keypoints1) {
  std::vector<float> scores;
  const auto index_pairs = file.ReadPairs(pair.name0, pair.name1, &scores);
  const std::string name = "pair '" + pair.name0 + " " + pair.name1 + "'";
  if (!index_pairs) throw PairSourceError("hloc matches: no entry for " + name);
  AssignedMatches out;
  for (size_t i = 0; i < index_pairs->size(); ++i) {
    const auto [a, b] = (*index_pairs)[i];
    if (a >= num_keypoints0 || b >= num_keypoints1) {
      throw PairSourceError("hloc matches of " + name + " refer to keypoint " + std::to_string(a) + "/" +
                            std::to_string(b) + " beyond the keypoints in features file");
    }
    out.matches.push_back({a, b});
    out.scores.push_back(scores[i]);
  }
  return out;
}

namespace {

bool SameKeypoints(const std::vector<ScoredKeypoint>& a, const std::vector<ScoredKeypoint>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].x != b[i].x || a[i].y != b[i].y || a[i].score != b[i].score) return false;
  }
  return true;
}

// `stored` as COLMAP keeps it (smaller image id first, by its keypoint); `file` in the pair's
// orientation, swapped when image_id0 > image_id1.
bool SameMatches(std::vector<FeatureMatch> stored, const AssignedMatches& file, bool swapped) {
  std::vector<FeatureMatch> expected;
  for (const auto& m : file.matches) expected.push_back(swapped ? FeatureMatch{m.idx2, m.idx1} : m);
  auto by_ids = [](const FeatureMatch& a, const FeatureMatch& b) {
    return a.idx1 != b.idx1 ? a.idx1 < b.idx1 : a.idx2 < b.idx2;
  };
  std::sort(stored.begin(), stored.end(), by_ids);
  std::sort(expected.begin(), expected.end(), by_ids);
  return stored == expected;
}

}  // namespace

MatchImportStats ImportHlocFiles(ColmapDatabase* db, const std::string& features_path, const std::string& matches_path,
                                 const std::vector<ImagePair>& all_pairs, const MatchImportOptions& options,
                                 const std::function<void(size_t, size_t)>& progress,
                                 const std::function<void(const std::string&)>& warn) {
  const std::vector<ImagePair> pairs = DeduplicatePairs(all_pairs);
  const HlocFeaturesFile features(features_path, HlocFeaturesFile::Mode::kRead);
  const HlocMatchesFile matches(matches_path, HlocMatchesFile::Mode::kRead);
  MatchImportStats stats;
  stats.num_pairs = pairs.size();
  {
    SqliteTransaction txn(db->connection());
    CreateSideTables(*db);
    txn.Commit();
  }
  std::map<std::string, image_t> ids;
  std::map<std::string, size_t> num_keypoints;
  std::map<std::string, std::string> unreadable;  // Image -> why, for the pairs that need it.
  for (const auto& p : pairs) {
    for (const std::string* name : {&p.name0, &p.name1}) {
      if (ids.count(*name)) continue;
      const auto image = db->FindImage(*name);
      if (!image) throw std::invalid_argument("image '" + *name + "' is not in " + db->path());
      ids[*name] = image->image_id;
      HlocFeatures f;
      try {
        f = features.Read(*name);
      } catch (const PairSourceError& e) {
        if (!options.skip_failed_pairs) throw;
        unreadable[*name] = e.what();
        continue;
      }
      std::vector<ScoredKeypoint> keypoints(f.keypoints.size());
      for (size_t i = 0; i < keypoints.size(); ++i) {
        keypoints[i] = {f.keypoints[i].x, f.keypoints[i].y, f.scores.empty() ? 1.0 : f.scores[i]};
      }
      num_keypoints[*name] = keypoints.size();
      if (db->ExistsKeypoints(image->image_id)) {
        // --resume keeps an image only when it holds exactly the file's keypoints (an
        // interrupted import of the same files); anything else is replaced with --overwrite.
        if (options.resume && SameKeypoints(ReadHlocKeypoints(*db, image->image_id), keypoints)) continue;
        if (!options.overwrite) {
          throw std::runtime_error(db->path() + ": image '" + *name + "' already has other keypoints than " +
                                   features_path + "; pass --overwrite to replace them and their matches");
        }
      }
      SqliteTransaction txn(db->connection());
      if (db->ExistsKeypoints(image->image_id)) db->DeleteFeatures(image->image_id);
      WriteImageKeypoints(*db, image->image_id, keypoints);
      txn.Commit();
      ++stats.num_images_written;
    }
  }
  for (size_t i = 0; i < pairs.size(); ++i) {
    const ImagePair& p = pairs[i];
    const image_t id0 = ids.at(p.name0), id1 = ids.at(p.name1);
    if (progress) progress(i, pairs.size());
    try {
      for (const std::string* name : {&p.name0, &p.name1}) {
        if (unreadable.count(*name)) throw PairSourceError(unreadable.at(*name));
      }
      AssignedMatches m = ReadHlocPairMatches(matches, p, num_keypoints.at(p.name0), num_keypoints.at(p.name1));
      if (db->ExistsMatches(id0, id1)) {
        if (options.resume && SameMatches(db->ReadMatches(std::min(id0, id1), std::max(id0, id1)), m, id0 > id1)) {
          ++stats.num_pairs_resumed;
          continue;
        }
        if (!options.overwrite) {
          throw std::runtime_error(db->path() + ": pair '" + p.name0 + " " + p.name1 + "' already has other matches than " +
                                   matches_path + "; pass --overwrite to replace them");
        }
      }
      SqliteTransaction txn(db->connection());
      stats.num_matches_written += m.matches.size();
      WritePairMatches(*db, id0, id1, std::move(m));
      txn.Commit();
    } catch (const PairSourceError& e) {
      if (!options.skip_failed_pairs) throw;
      if (warn) warn(std::string("skipping pair: ") + e.what());
      ++stats.num_pairs_failed;
    }
  }
  if (progress) progress(pairs.size(), pairs.size());
  return stats;
}

}  // namespace cgmatch
