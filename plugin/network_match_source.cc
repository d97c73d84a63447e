#include "plugin/network_match_source.h"

#include <filesystem>

#include "plugin/image_loading.h"

namespace cgmatch {

NetworkMatchSource::NetworkMatchSource(const Matcher& matcher, std::string image_path, size_t cache_bytes)
    : matcher_(matcher), image_path_(std::move(image_path)), cache_bytes_(cache_bytes) {}

std::shared_ptr<const ImageFeatures> NetworkMatchSource::Features(const std::string& name) {
  const auto it = cache_.find(name);
  if (it != cache_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second.lru);
    return it->second.features;
  }
  GrayImage image;
  try {
    image = LoadGrayImage((std::filesystem::path(image_path_) / name).string());
  } catch (const std::runtime_error& e) {
    throw PairSourceError(e.what());
  }
  auto features = matcher_.Extract(image);
  ++num_extracted_;
  if (cache_bytes_ == 0) return features;  // No cache: every pair runs both backbones, as pair by pair.
  lru_.push_front(name);
  cache_[name] = {features, lru_.begin(), 0};
  Recount(name);
  EvictOverCap();
  return features;
}

void NetworkMatchSource::Recount(const std::string& name) {
  const auto it = cache_.find(name);
  if (it == cache_.end()) return;
  const size_t bytes = it->second.features->NumBytes();
  cached_bytes_ = cached_bytes_ - it->second.counted_bytes + bytes;
  it->second.counted_bytes = bytes;
}

void NetworkMatchSource::EvictOverCap() {
  while (cached_bytes_ > cache_bytes_ && lru_.size() > 2) {
    const auto victim = cache_.find(lru_.back());
    cached_bytes_ -= victim->second.counted_bytes;
    cache_.erase(victim);
    lru_.pop_back();
  }
}

MatchResult NetworkMatchSource::Match(const ImagePair& pair) {
  const auto f0 = Features(pair.name0);
  const auto f1 = Features(pair.name1);
  const auto scored = scored_rotations_.find({pair.name0, pair.name1});
  MatchResult result = scored == scored_rotations_.end() ? matcher_.Match(*f0, *f1) : matcher_.Match(*f0, *f1, scored->second);
  Recount(pair.name0);
  Recount(pair.name1);
  EvictOverCap();
  return result;
}

CovisibilityResult NetworkMatchSource::Covisibility(const ImagePair& pair) {
  const auto f0 = Features(pair.name0);
  const auto f1 = Features(pair.name1);
  CovisibilityResult result = matcher_.Covisibility(*f0, *f1);
  if (matcher_.ChoosesRotationByCovisibility()) scored_rotations_[{pair.name0, pair.name1}] = result.rotation_deg;
  return result;
}

std::vector<RawMatch> NetworkMatchSource::Load(const ImagePair& pair) {
  const MatchResult result = Match(pair);
  // hloc's convention exactly as hloc's match_dense computes it from the same network
  // output through cgmatch's hloc matcher: the module's ColmapToHloc, then hloc's rescaling by
  // 1 (x + 0.5) - 0.5 in float32, so that `cgmatch match` and hloc with cgmatch agree bit for bit.
  auto hloc = [](float colmap) { return ColmapToHloc(HlocToColmap(ColmapToHloc(colmap))); };
  std::vector<RawMatch> raw;
  raw.reserve(result.scores.size());
  for (size_t i = 0; i < result.scores.size(); ++i) {
    raw.push_back({hloc(result.keypoints0[i].x), hloc(result.keypoints0[i].y), hloc(result.keypoints1[i].x),
                   hloc(result.keypoints1[i].y), result.scores[i]});
  }
  return raw;
}

}  // namespace cgmatch
