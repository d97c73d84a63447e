#include "plugin/reconstruct.h"
#include "plugin/retrieval_step.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include "db_io/atomic_file.h"
#include "db_io/colmap_database.h"
#include "plugin/refinement_evidence.h"

namespace cgmatch {

namespace {

namespace fs = std::filesystem;

const char* const kStages[] = {"database", "pairs", "match", "verify", "map"};

std::string RotationsText(const MatcherOptions& m) {
  std::string text;
  for (int r : m.rotations) text += std::to_string(r) + ",";
  return text + RotationChoiceName(m.rotation_choice);
}

// What a resumed run must share with the run it continues (the match job checks its own
// pairs and options again; this covers the stages around it).
std::string Fingerprint(const ReconstructOptions& o) {
  std::ostringstream s;
  s << "cgmatch reconstruct: image_path=" << fs::absolute(o.image_path).lexically_normal().string()
    << " pairs=" << o.pairs << " keep_top_k=" << o.keep_top_k
    << (o.pairs == "retrieval" || o.pairs == "auto" ? " retrieval_num_matched=" + std::to_string(o.retrieval_num_matched) : std::string())
    << (o.pairs == "auto" ? " auto_retrieval_above=" + std::to_string(o.auto_retrieval_above) : std::string()) << " refine_keypoints=" << o.refine_keypoints << " camera_model=" << o.images.camera_model
    << " camera_mode=" << CameraModeName(o.images.camera_mode) << " camera_params=" << o.images.camera_params.size()
    << " rotations=" << RotationsText(o.matcher)
    << " verify=" << o.verification.max_error << "," << o.verification.min_num_inliers
    << " map=" << o.mapper.min_num_matches << "," << o.mapper.min_model_size << "," << o.mapper.refine_intrinsics
    << "," << o.mapper.abs_pose_min_num_inliers;
  return s.str();
}

// OUTPUT/stages.txt: the fingerprint, then one finished stage per line.
class StageLog {
 public:
  StageLog(const std::string& output_path, const std::string& fingerprint, bool resume)
      : path_((fs::path(output_path) / "stages.txt").string()), fingerprint_(fingerprint) {
    const bool earlier = fs::exists(path_) || fs::exists(fs::path(output_path) / "database.db");
    if (earlier && !resume) {
      throw std::invalid_argument(output_path + " holds an earlier reconstruction: --resume continues it (same "
                                  "options), or give another --output_path");
    }
    std::ifstream in(path_);
    std::string line;
    if (std::getline(in, line) && line != fingerprint_) {
      throw std::invalid_argument(path_ + ": --resume given, but the earlier run had other options (" + line + ")");
    }
    while (std::getline(in, line)) done_.insert(line);
  }
  bool Done(const std::string& stage) const { return done_.count(stage) > 0; }
  void Finish(const std::string& stage) {
    done_.insert(stage);
    std::string text = fingerprint_ + "\n";
    for (const char* s : kStages) {
      if (done_.count(s)) text += std::string(s) + "\n";
    }
    WriteOutputFile(path_, text);
  }

 private:
  std::string path_, fingerprint_;
  std::set<std::string> done_;
};

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void ReconstructOptions::Check() const {
  if (image_path.empty()) throw std::invalid_argument("--image_path is required");
  if (!fs::is_directory(image_path)) throw std::invalid_argument(image_path + ": not a folder of images");
  if (output_path.empty()) throw std::invalid_argument("--output_path is required");
  if (pairs.empty()) throw std::invalid_argument("--pairs: auto, exhaustive, retrieval or a pairs file");
  if (pairs != "auto" && pairs != "exhaustive" && pairs != "retrieval" && !fs::is_regular_file(pairs)) {
    throw std::invalid_argument("--pairs " + pairs + ": neither auto, exhaustive, retrieval nor a pairs file");
  }
  if (keep_top_k < 1) throw std::invalid_argument("--keep_top_k must be at least 1");
  if (auto_retrieval_above < 2) throw std::invalid_argument("--auto_retrieval_above must be at least 2");
  if (retrieval_num_matched < 1) throw std::invalid_argument("--retrieval_num_matched must be at least 1");
  images.Check();
  verification.Check();
  mapper.Check();
}

ReconstructResult Reconstruct(const ReconstructOptions& options, const StepCallbacks& callbacks,
                              const std::function<void(const std::string& stage)>& starting) {
  options.Check();
  fs::create_directories(options.output_path);
  const std::string database_path = (fs::path(options.output_path) / "database.db").string();
  const std::string pairs_path = (fs::path(options.output_path) / "pairs.txt").string();
  const std::string sparse_path = (fs::path(options.output_path) / "sparse").string();
  StageLog log(options.output_path, Fingerprint(options), options.resume);
  ReconstructResult result;
  auto run = [&](const char* stage, const std::function<void()>& body) {
    ReconstructStage record{stage, 0, log.Done(stage)};
    if (!record.resumed) {
      if (starting) starting(stage);
      const auto start = std::chrono::steady_clock::now();
      body();
      record.seconds = SecondsSince(start);
      log.Finish(stage);
    }
    result.stages.push_back(record);
  };

  run("database", [&] {
    const auto names = ListImages(options.image_path);
    if (names.empty()) throw std::invalid_argument(options.image_path + ": no images (PNG, JPEG, ... files) in it");
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kCreateIfMissing);
    result.skipped_images = AddImagesToDatabase(&db, options.image_path, names, options.images).skipped;
  });
  std::vector<std::string> names;
  {
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
    for (const auto& image : db.ReadImages()) names.push_back(image.name);
  }
  result.num_images = names.size();
  if (names.size() < 2) throw std::invalid_argument(options.image_path + ": fewer than two readable images");

  // "auto" resolved by the collection's size: the same on a resumed run (the same images).
  const bool prepass = options.pairs == "auto" && static_cast<int>(names.size()) <= options.auto_retrieval_above;
  const bool retrieval = options.pairs == "retrieval" || (options.pairs == "auto" && !prepass);
  result.pair_strategy = prepass      ? "co-visibility top " + std::to_string(options.keep_top_k) + " of every pair"
                         : retrieval  ? "retrieval top " + std::to_string(options.retrieval_num_matched)
                         : options.pairs == "exhaustive" ? "exhaustive"
                                                         : "pairs file " + options.pairs;
  run("pairs", [&] {
    std::vector<ImagePair> pairs;
    if (prepass || options.pairs == "exhaustive") {
      pairs = ExhaustivePairs(names);
    } else if (retrieval) {
      RetrievalOptions retrieval;
      retrieval.image_path = options.image_path;
      retrieval.database_images = names;
      retrieval.query_images = names;
      retrieval.num_matched = options.retrieval_num_matched;
      retrieval.descriptors_path = database_path;
      retrieval.matcher = options.matcher;
      // (a, b) and (b, a) are one pair to match.
      pairs = DeduplicatePairs(RetrieveImagePairs(retrieval, callbacks).pairs);
    } else {
      pairs = ReadPairsFile(options.pairs, std::set<std::string>(names.begin(), names.end()));
    }
    WritePairsFile(pairs_path, pairs);
  });
  const std::vector<ImagePair> pairs = ReadPairsFile(pairs_path, std::set<std::string>(names.begin(), names.end()));
  result.num_pairs = pairs.size();

  run("match", [&] {
    MatchImagesOptions match;
    match.database_path = database_path;
    match.image_path = options.image_path;
    match.pairs = pairs;
    match.cache_bytes = options.cache_bytes;
    match.images = options.images;
    // A job that was never registered starts; an interrupted one continues pair by pair.
    match.job.resume = true;
    match.job.refine_keypoints = options.refine_keypoints;
    match.job = WithRefinementEvidence(match.job);
    match.matcher = options.matcher;
    if (prepass) match.covisibility = PairSelection{0.0, options.keep_top_k};
    result.matcher = MatchImagesIntoDatabase(match, callbacks).matcher;
  });
  {
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
    result.num_pairs_matched = db.ReadMatchedPairs().size();
  }

  run("verify", [&] {
    ColmapDatabase db(database_path, ColmapDatabase::Mode::kOpenExisting);
    result.verification = VerifyPairs(&db, options.verification);
    if (result.verification.num_verified == 0) {
      throw std::runtime_error(database_path + ": no pair passed geometric verification (" +
                               std::to_string(result.verification.num_pairs) +
                               " matched pairs): the images may not overlap");
    }
  });

  run("map", [&] {
    // A map stage cut short leaves partial models: the stage starts again from none.
    fs::remove_all(sparse_path);
    fs::create_directories(sparse_path);
    MapFromScratch(database_path, options.image_path, sparse_path, options.mapper);
  });
  // Every model the mapper wrote, largest first (ties in the mapper's order).
  std::vector<std::pair<std::string, ModelStats>> models;
  for (const auto& entry : fs::directory_iterator(sparse_path)) {
    if (entry.is_directory()) models.emplace_back(entry.path().string(), ModelStats{});
  }
  std::sort(models.begin(), models.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [path, stats] : models) stats = AnalyzeModel(path);
  std::stable_sort(models.begin(), models.end(),
                   [](const auto& a, const auto& b) { return a.second.num_registered > b.second.num_registered; });
  if (models.empty()) throw std::runtime_error(sparse_path + ": the mapper left no model");
  for (const auto& [path, stats] : models) {
    result.model_paths.push_back(path);
    result.models.push_back(stats);
  }
  return result;
}

}  // namespace cgmatch
