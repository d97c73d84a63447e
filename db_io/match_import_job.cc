#include "db_io/match_import_job.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <tuple>

#include "db_io/fnv1a.h"
#include "db_io/hloc_files.h"
#include "db_io/pair_order.h"
#include "db_io/side_tables.h"

namespace cgmatch {
namespace {



std::string PairName(const ImagePair& p) { return "'" + p.name0 + " " + p.name1 + "'"; }

}  // namespace

void MatchImportOptions::Check() const {
  quantizer.Check();
  refinement.Check();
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
  RankPairsAsHloc();
}

// aggregate_matches visits pairs sorted by (the smaller of the two images' pair counts,
// name0, name1); an image's cells are numbered, and its bins summed, in that order.
void MatchImportJob::RankPairsAsHloc() {
  std::map<std::string, size_t> count;
  for (const auto& p : pairs_) {
    ++count[p.name0];
    ++count[p.name1];
  }
  std::vector<size_t> order(pairs_.size()), smaller_count(pairs_.size());
  for (size_t i = 0; i < order.size(); ++i) {
    order[i] = i;
    smaller_count[i] = std::min(count[pairs_[i].name0], count[pairs_[i].name1]);
  }
  auto key = [&](size_t i) { return std::tie(smaller_count[i], pairs_[i].name0, pairs_[i].name1); };
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
  hloc_rank_.assign(pairs_.size(), 0);
  for (size_t r = 0; r < order.size(); ++r) hloc_rank_[order[r]] = r;
}

void MatchImportJob::CreateJobTables() { CreateSideTables(*db_); }

std::string MatchImportJob::Fingerprint() const {
  std::ostringstream s;
  s << "rule=" << (options_.quantizer.rule == QuantizationRule::kHloc ? "hloc" : "centroid")
    << " cell=" << options_.quantizer.cell_size << " max_error=" << options_.quantizer.max_error
    << " max_kps=" << options_.quantizer.max_keypoints;
  if (options_.refine_keypoints) {
    const KeypointRefinementOptions& r = options_.refinement;
    s << " refine=" << r.iterations << "," << r.prior_weight << "," << r.local_neighbours << "," << r.robust_scale;
    if (!r.evidence.description.empty()) s << " evidence=" << r.evidence.description;
  }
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
  if (options_.resume && have_job && (same || !complete)) {
    if (!same) {
      throw std::runtime_error(db_->path() +
                               ": --resume given but the database holds an interrupted job with other pairs or options; "
                               "rerun with that job's pairs and options, or --overwrite to start this one");
    }
    txn.Commit();
    return;
  }
  if (have_job && !complete && !options_.overwrite) {
    throw std::runtime_error(db_->path() +
                             ": an interrupted cgmatch job is in this database; rerun with --resume "
                             "(same pairs and options) or --overwrite to start again");
  }
  conn.Execute(
      "DELETE FROM cgmatch_job; DELETE FROM cgmatch_pair_state; DELETE FROM cgmatch_staged_matches; "
      "DELETE FROM cgmatch_track_observations;");
  for (const auto& [image_id, mode] : mode_) {
    const bool has = db_->ExistsKeypoints(image_id);
    if (mode == ImageMode::kFixed) {
      if (!has) throw std::runtime_error("fixed image " + std::to_string(image_id) + " has no keypoints");
      continue;
    }
    if (has && !options_.overwrite) {
      std::string name;
      for (const auto& img : db_->ReadImages()) {
        if (img.image_id == image_id) name = img.name;
      }
      if (have_job) {
        // A finished cgmatch job with other pairs or options (an interrupted one is refused
        // above): --resume only continues the same job.
        throw std::runtime_error(db_->path() + ": image '" + name +
                                 "' already has keypoints from an earlier cgmatch job with other pairs or options; "
                                 "--resume continues only the same job (same pairs and options), --overwrite "
                                 "replaces its keypoints and matches");
      }
      throw std::runtime_error(db_->path() + ": image '" + name +
                               "' already has keypoints (from another extractor or an earlier job); "
                               "pass --overwrite to replace them and their matches");
    }
    // Also when COLMAP's keypoints are gone: side rows left by an earlier job (keypoints
    // removed by another tool) must not make the image look final.
    db_->DeleteFeatures(image_id);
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
  {
    SqliteStatement staged(conn, "SELECT COUNT(*), COALESCE(SUM(LENGTH(data)), 0) FROM cgmatch_staged_matches;");
    staged.Step();
    staged_pairs_ = static_cast<size_t>(staged.ColumnInt64(0));
    staged_bytes_ = static_cast<size_t>(staged.ColumnInt64(1));
    stats_.most_staged_pairs = staged_pairs_;
    stats_.most_staged_bytes = staged_bytes_;
  }
  final_.clear();
  SqliteStatement scored(conn, "SELECT 1 FROM cgmatch_hloc_keypoints WHERE image_id = ?;");
  for (const auto& [image_id, mode] : mode_) {
    scored.Reset();
    scored.BindInt64(1, image_id);
    if (mode == ImageMode::kFixed || (scored.Step() && db_->ExistsKeypoints(image_id))) final_.insert(image_id);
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
    // hloc's convention: the image spans [-0.5, size - 0.5].
    auto within = [](float v, uint64_t size) {
      return v >= ColmapToHloc(0.0f) && v <= ColmapToHloc(static_cast<double>(size));
    };
    const bool inside = within(m.x0, w0) && within(m.y0, h0) && within(m.x1, w1) && within(m.y1, h1);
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
  ++staged_pairs_;
  staged_bytes_ += matches.size() * sizeof(RawMatch);
  stats_.most_staged_pairs = std::max(stats_.most_staged_pairs, staged_pairs_);
  stats_.most_staged_bytes = std::max(stats_.most_staged_bytes, staged_bytes_);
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
  struct Side {
    size_t rank;
    bool first;
    std::vector<RawMatch> matches;
  };
  std::vector<Side> sides;
  {
    SqliteStatement stmt(conn,
                         "SELECT pair_index, image_id0, data FROM cgmatch_staged_matches "
                         "WHERE image_id0 = ?1 OR image_id1 = ?1;");
    stmt.BindInt64(1, image_id);
    while (stmt.Step()) {
      sides.push_back({hloc_rank_.at(static_cast<size_t>(stmt.ColumnInt64(0))),
                       static_cast<image_t>(stmt.ColumnInt64(1)) == image_id, RawMatchesFromBytes(stmt.ColumnBlob(2))});
    }
  }
  std::sort(sides.begin(), sides.end(), [](const Side& a, const Side& b) { return a.rank < b.rank; });
  const auto binner = MakeKeypointBinner(options_.quantizer, mode_.at(image_id) == ImageMode::kRaw);
  for (const Side& side : sides) {
    for (const auto& m : side.matches) {
      if (side.first) {
        binner->Add(m.x0, m.y0, m.score);
      } else {
        binner->Add(m.x1, m.y1, m.score);
      }
    }
  }
  WriteImageKeypoints(*db_, image_id, binner->Finalize());
  txn.Commit();
  final_.insert(image_id);
  ++stats_.num_images_written;
}

std::vector<ScoredKeypoint> MatchImportJob::HlocKeypointsOf(image_t image_id) const {
  std::vector<ScoredKeypoint> exact = ReadHlocKeypoints(*db_, image_id);
  if (mode_.at(image_id) != ImageMode::kFixed || exact.size() == db_->NumKeypoints(image_id)) return exact;
  // Keypoints from another tool: COLMAP's table is all there is.
  std::vector<ScoredKeypoint> keypoints;
  for (const auto& k : db_->ReadKeypoints(image_id)) {
    const Keypoint p = ColmapToHloc(k);
    keypoints.push_back({p.x, p.y, 0.0});
  }
  return keypoints;
}

void MatchImportJob::FinalizePair(size_t index, image_t shared_id, const HlocKeypointAssigner& shared) {
  auto& conn = db_->connection();
  const auto [id0, id1] = pair_ids_[index];
  SqliteTransaction txn(conn);
  std::vector<RawMatch> raw;
  {
    SqliteStatement stmt(conn, "SELECT data FROM cgmatch_staged_matches WHERE pair_index = ?;");
    stmt.BindInt64(1, static_cast<int64_t>(index));
    if (!stmt.Step()) return;
    raw = RawMatchesFromBytes(stmt.ColumnBlob(0));
  }
  const size_t raw_bytes = raw.size() * sizeof(RawMatch);
  const double max_error = options_.quantizer.max_error;
  // The image whose pairs are being written has its tree built once for all of them.
  const HlocKeypointAssigner other(HlocKeypointsOf(id0 == shared_id ? id1 : id0), max_error);
  AssignedEnds ends;
  AssignedMatches assigned = AssignMatches(raw, id0 == shared_id ? shared : other, id0 == shared_id ? other : shared,
                                           options_.quantizer.rule, &ends);
  stats_.num_matches_written += assigned.matches.size();
  // Pairs with a fixed or raw image give no evidence: those keypoints do not move.
  const bool both_quantized = mode_.at(id0) == ImageMode::kQuantized && mode_.at(id1) == ImageMode::kQuantized;
  if (options_.refine_keypoints && both_quantized) {
    // Observed from the image with the smaller id, whatever the pair list's orientation: the
    // local maps are fitted in image 0's neighbourhoods, and a pair must give the same evidence
    // both ways round.
    std::vector<RawMatch> oriented = raw;
    std::vector<int64_t> ids0 = ends.ids0, ids1 = ends.ids1;
    std::vector<FeatureMatch> matches = assigned.matches;
    if (id0 > id1) {
      for (auto& m : oriented) m = {m.x1, m.y1, m.x0, m.y0, m.score};
      std::swap(ids0, ids1);
      for (auto& m : matches) std::swap(m.idx1, m.idx2);
    }
    stats_.num_raw_matches_seen_as_evidence += oriented.size();
    stats_.num_raw_matches_kept_as_evidence += KeepEvidence(options_.refinement.evidence, &oriented, &ids0, &ids1);
    const std::vector<TrackObservation> observations =
        TrackObservationsOf(oriented, ids0, ids1, matches, options_.refinement);
    SqliteStatement keep(conn,
                         "INSERT OR REPLACE INTO cgmatch_track_observations(pair_index, image_id0, image_id1, data) "
                         "VALUES(?, ?, ?, ?);");
    keep.BindInt64(1, static_cast<int64_t>(index));
    keep.BindInt64(2, std::min(id0, id1));
    keep.BindInt64(3, std::max(id0, id1));
    keep.BindBlob(4, observations.data(), observations.size() * sizeof(TrackObservation));
    keep.Step();
  }
  WritePairMatches(*db_, id0, id1, std::move(assigned));
  SqliteStatement del(conn, "DELETE FROM cgmatch_staged_matches WHERE pair_index = ?;");
  del.BindInt64(1, static_cast<int64_t>(index));
  del.Step();
  SetPairState(index, kWritten);
  txn.Commit();
  --staged_pairs_;
  staged_bytes_ -= raw_bytes;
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
  if (ready.empty()) return;
  const HlocKeypointAssigner shared(HlocKeypointsOf(image_id), options_.quantizer.max_error);
  for (size_t index : ready) FinalizePair(index, image_id, shared);
}

void MatchImportJob::ImageProcessed(image_t image_id) {
  if (remaining_.at(image_id) != 0) return;
  if (!IsFinal(image_id)) FinalizeImage(image_id);
  FinalizeReadyPairs(image_id);
}

namespace {

// A MatchSource asked for the pending pairs in the job's order.
class SourceInOrder : public MatchStream {
 public:
  explicit SourceInOrder(MatchSource& source) : source_(source) {}
  void Begin(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) override {
    pairs_ = &pairs;
    pending_ = pending;
  }
  Arrival Next() override {
    Arrival arrival;
    arrival.pair = pending_.at(next_++);
    try {
      arrival.matches = source_.Load((*pairs_)[arrival.pair]);
    } catch (const PairSourceError& e) {
      arrival.failure = e.what();
    }
    return arrival;
  }

 private:
  MatchSource& source_;
  const std::vector<ImagePair>* pairs_ = nullptr;
  std::vector<size_t> pending_;
  size_t next_ = 0;
};

}  // namespace

MatchImportStats MatchImportJob::Run(MatchSource& source, const ProgressFn& progress, const WarningFn& warn) {
  SourceInOrder stream(source);
  return Run(stream, progress, warn);
}

MatchImportStats MatchImportJob::Run(MatchStream& stream, const ProgressFn& progress, const WarningFn& warn) {
  stats_ = MatchImportStats{};
  stats_.num_pairs = pairs_.size();
  StartOrResume();
  LoadState();
  // Work an interrupted run left between its last commits (an image whose last pair was
  // staged but whose keypoints were not yet written, pairs ready to be written).
  for (const auto& [image_id, mode] : mode_) ImageProcessed(image_id);
  size_t done = stats_.num_pairs_resumed;
  if (progress) progress(done, pairs_.size());
  std::vector<size_t> pending;
  for (size_t i : PairProcessingOrder(pairs_)) {
    if (state_[i] == kPending) pending.push_back(i);
  }
  stream.Begin(pairs_, pending);
  std::vector<bool> arrived(pairs_.size(), false);
  for (size_t n = 0; n < pending.size(); ++n) {
    MatchStream::Arrival arrival = stream.Next();
    const size_t i = arrival.pair;
    if (i >= pairs_.size() || state_[i] != kPending || arrived[i]) {
      throw std::logic_error("the match stream delivered pair " + std::to_string(i) + ", which the job does not wait for");
    }
    arrived[i] = true;
    try {
      if (arrival.failure) throw PairSourceError(*arrival.failure);
      ValidateMatches(i, arrival.matches);
      StagePair(i, arrival.matches);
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
  SqliteTransaction txn(db_->connection());
  if (options_.refine_keypoints) RefineWrittenKeypoints();
  db_->connection().Execute("UPDATE cgmatch_job SET complete = 1 WHERE id = 1;");
  txn.Commit();
  return stats_;
}

void MatchImportJob::RefineWrittenKeypoints() {
  auto& conn = db_->connection();
  std::map<image_t, std::vector<ScoredKeypoint>> scored;
  {
    SqliteStatement images(conn,
                           "SELECT image_id0 FROM cgmatch_track_observations UNION "
                           "SELECT image_id1 FROM cgmatch_track_observations;");
    while (images.Step()) {
      const auto image_id = static_cast<image_t>(images.ColumnInt64(0));
      scored[image_id] = ReadHlocKeypoints(*db_, image_id);
    }
  }
  // A finished job's observations are gone: nothing is refined twice.
  if (scored.empty()) return;
  std::map<image_t, std::vector<Keypoint>> positions;
  for (const auto& [image_id, keypoints] : scored) {
    auto& p = positions[image_id];
    for (const auto& k : keypoints) p.push_back({k.x, k.y});
  }
  const ObservationScan scan = [&](const std::function<void(const PairObservations&)>& visit) {
    SqliteStatement stmt(conn,
                         "SELECT image_id0, image_id1, data FROM cgmatch_track_observations ORDER BY pair_index;");
    std::vector<TrackObservation> observations;
    while (stmt.Step()) {
      const std::vector<uint8_t> bytes = stmt.ColumnBlob(2);
      observations.resize(bytes.size() / sizeof(TrackObservation));
      if (!observations.empty()) {
        std::memcpy(observations.data(), bytes.data(), observations.size() * sizeof(TrackObservation));
      }
      visit({static_cast<image_t>(stmt.ColumnInt64(0)), static_cast<image_t>(stmt.ColumnInt64(1)), &observations});
    }
  };
  stats_.refinement = RefineKeypoints(positions, scan, options_.quantizer.max_error, options_.refinement);
  stats_.refined = true;
  for (auto& [image_id, keypoints] : scored) {
    const auto& p = positions.at(image_id);
    for (size_t k = 0; k < keypoints.size(); ++k) {
      keypoints[k].x = p[k].x;
      keypoints[k].y = p[k].y;
    }
    WriteImageKeypoints(*db_, image_id, keypoints);
  }
  conn.Execute("DELETE FROM cgmatch_track_observations;");
}

}  // namespace cgmatch
