#include "localization/synthetic/synthetic_job.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "db_io/camera_models.h"
#include "db_io/fnv1a.h"
#include "db_io/sqlite_handle.h"

namespace cgmatch {
namespace {

constexpr double kWallDistance = 10.0;

std::string CameraName(size_t i) {
  char name[32];
  std::snprintf(name, sizeof(name), "cam%06zu.jpg", i);
  return name;
}

// The camera's position along the line: neighbours/2 steps apart still see half of the
// same wall.
double CameraX(size_t i, const SyntheticJobOptions& o) {
  const double view = kWallDistance * o.width / o.focal;
  return static_cast<double>(i) * view / static_cast<double>(std::max<size_t>(o.neighbours, 2));
}

size_t CameraIndex(const std::string& name) {
  size_t i = 0;
  if (std::sscanf(name.c_str(), "cam%zu.jpg", &i) != 1) throw PairSourceError("not a synthetic image: '" + name + "'");
  return i;
}

uint64_t PairSeed(uint64_t seed, const std::string& a, const std::string& b) {
  uint64_t h = kFnv1aOffset ^ seed;
  for (const std::string* s : {&a, &b}) h = Fnv1a("\n", Fnv1a(*s, h));
  return h;
}

}  // namespace

void SyntheticJobOptions::Check() const {
  if (num_images < 2 || neighbours < 1 || width < 16 || height < 16 || focal <= 0 || noise_px < 0 ||
      outlier_ratio < 0 || outlier_ratio > 1) {
    throw std::invalid_argument("synthetic job: needs >= 2 images, >= 1 neighbour, images of >= 16 px, focal > 0, "
                                "noise >= 0 and an outlier ratio in [0, 1]");
  }
}

SyntheticJob MakeSyntheticJob(const SyntheticJobOptions& options) {
  options.Check();
  SyntheticJob job;
  for (size_t i = 0; i < options.num_images; ++i) job.names.push_back(CameraName(i));
  const size_t half = std::max<size_t>(options.neighbours / 2, 1);
  for (size_t i = 0; i < options.num_images; ++i) {
    for (size_t j = i + 1; j <= i + half && j < options.num_images; ++j) job.pairs.push_back({job.names[i], job.names[j]});
  }
  if (options.shuffle_pairs) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(job.pairs.begin(), job.pairs.end(), rng);
    for (auto& p : job.pairs) {
      if (rng() % 2) std::swap(p.name0, p.name1);
    }
  }
  return job;
}

void AddSyntheticImages(ColmapDatabase* database, const SyntheticJob& job, const SyntheticJobOptions& options) {
  SqliteTransaction txn(database->connection());
  for (const auto& name : job.names) {
    Camera camera;
    camera.model_id = CameraModelByName("PINHOLE").id;
    camera.width = static_cast<uint64_t>(options.width);
    camera.height = static_cast<uint64_t>(options.height);
    camera.params = {options.focal, options.focal, options.width / 2.0, options.height / 2.0};
    database->AddImage(name, database->AddCamera(camera));
  }
  txn.Commit();
}

SyntheticMatchSource::SyntheticMatchSource(SyntheticJobOptions options) : options_(std::move(options)) {
  options_.Check();
}

std::vector<RawMatch> SyntheticMatchSource::Load(const ImagePair& pair) {
  const SyntheticJobOptions& o = options_;
  const double x0 = CameraX(CameraIndex(pair.name0), o), x1 = CameraX(CameraIndex(pair.name1), o);
  // The wall both see (x), and its height in view (y).
  const double half_w = kWallDistance * o.width / (2 * o.focal), half_h = kWallDistance * o.height / (2 * o.focal);
  const double lo = std::max(x0, x1) - half_w, hi = std::min(x0, x1) + half_w;
  std::mt19937_64 rng(PairSeed(o.seed, pair.name0, pair.name1));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const auto noise = [&](std::mt19937_64& r) { return o.noise_px * gauss(r); };
  // hloc's convention: pixel centres at integers, the image spans [-0.5, size - 0.5].
  const auto inside = [&](double u, double v) { return u >= -0.5 && u <= o.width - 0.5 && v >= -0.5 && v <= o.height - 0.5; };
  const auto project = [&](double camera_x, double X, double Y, double* u, double* v) {
    *u = o.focal * (X - camera_x) / kWallDistance + o.width / 2.0 - 0.5;
    *v = o.focal * Y / kWallDistance + o.height / 2.0 - 0.5;
  };
  std::vector<RawMatch> matches;
  const auto num_outliers = static_cast<size_t>(std::lround(o.outlier_ratio * static_cast<double>(o.matches_per_pair)));
  while (hi > lo && matches.size() < o.matches_per_pair - num_outliers) {
    const double X = lo + (hi - lo) * unit(rng), Y = half_h * (2 * unit(rng) - 1);
    double u0, v0, u1, v1;
    project(x0, X, Y, &u0, &v0);
    project(x1, X, Y, &u1, &v1);
    u0 += noise(rng), v0 += noise(rng), u1 += noise(rng), v1 += noise(rng);
    if (!inside(u0, v0) || !inside(u1, v1)) continue;
    matches.push_back({static_cast<float>(u0), static_cast<float>(v0), static_cast<float>(u1), static_cast<float>(v1),
                       static_cast<float>(0.5 + 0.5 * unit(rng))});
  }
  while (matches.size() < o.matches_per_pair) {
    const auto at = [&](int size) { return static_cast<float>((size - 1) * unit(rng)); };
    matches.push_back({at(o.width), at(o.height), at(o.width), at(o.height), static_cast<float>(0.5 * unit(rng))});
  }
  return matches;
}

}  // namespace cgmatch
