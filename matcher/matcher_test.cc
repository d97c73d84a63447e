#include "matcher/matcher.h"

#include "matcher/image_rotation.h"
#include "matcher/model.h"
#include "matcher/safetensors.h"
#include "matcher/weights.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <thread>
#include <set>

namespace cgmatch {
namespace {

GrayImage RandomImage(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  GrayImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h)};
  for (auto& p : image.pixels) p = static_cast<uint8_t>(rng() % 256);
  return image;
}

TEST(Matcher, NetworkInputSizeIsMultipleOf32WithinResizeMax) {
  EXPECT_EQ(NetworkInputSize(640, 480, 1024), (std::pair<int64_t, int64_t>(640, 480)));
  EXPECT_EQ(NetworkInputSize(3072, 2048, 1024), (std::pair<int64_t, int64_t>(1024, 672)));
  EXPECT_EQ(NetworkInputSize(101, 75, 0), (std::pair<int64_t, int64_t>(96, 64)));
  EXPECT_EQ(NetworkInputSize(20, 20, 1024), (std::pair<int64_t, int64_t>(32, 32)));
}

TEST(Matcher, RandomWeightsRunEndToEndOnOddSizes) {
  MatcherOptions options;
  options.threshold = 0;  // Random weights give low confidences: keep every mutual neighbour.
  Matcher matcher(options);
  const GrayImage a = RandomImage(203, 157, 1), b = RandomImage(170, 250, 2);
  const MatchResult r = matcher.Match(a, b);
  EXPECT_GT(r.keypoints0.size(), 0u);
  ASSERT_EQ(r.keypoints0.size(), r.keypoints1.size());
  ASSERT_EQ(r.scores.size(), r.keypoints0.size());
  // Before the clamp to the image: at most half a network pixel outside (203/192 and 250/224
  // original pixels per network pixel here).
  EXPECT_LE(r.max_clamp_px, 0.5f * 250 / 224 + 1e-4f);
  // 203x157 -> 192x128 network input -> 24x16 coarse cells.
  EXPECT_EQ(r.confidence0.width, 24);
  EXPECT_EQ(r.confidence0.height, 16);
  EXPECT_EQ(r.confidence0.values.size(), 24u * 16u);
  EXPECT_GT(matcher.StageMilliseconds().count("transformer"), 0u);
  EXPECT_THROW(matcher.Extract(GrayImage{10, 10, {}}), std::invalid_argument);
}

TEST(Matcher, ConfigComesFromTheWeightsUnlessNamedOtherwise) {
  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_config_meta_test.safetensors").string();
  CgMatchModel lite(MatcherConfigByName("cgmatch_tiny_lite"));
  SaveWeights(*lite, path, {{"config", "cgmatch_tiny_lite"}});
  MatcherOptions options;
  options.weights = path;
  // The lite model's shapes load only into its own config: constructing is the check.
  EXPECT_EQ(Matcher(options).Match(RandomImage(96, 64, 1), RandomImage(96, 64, 2)).confidence0.width, 12);
  options.config = "cgmatch_tiny";
  try {
    Matcher wrong(options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trained for config 'cgmatch_tiny_lite', not 'cgmatch_tiny'"), std::string::npos)
        << e.what();
  }
  // A "config" that names no cgmatch config (the parity tensors say "full") is not ours.
  CgMatchModel tiny(MatcherConfigByName("cgmatch_tiny"));
  SaveWeights(*tiny, path, {{"config", "full"}});
  options.config.clear();
  EXPECT_EQ(Matcher(options).Match(RandomImage(96, 64, 1), RandomImage(96, 64, 2)).confidence0.width, 12);
  std::filesystem::remove(path);
}

// The stage-2 patch position is the weights' (metadata "subpixel_window"); without the key,
// ELoFTR's. It moves the sub-pixel offsets only: stage-1 keypoints stay.
TEST(Matcher, SubpixelWindowComesFromTheWeights) {
  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_window_meta_test.safetensors").string();
  torch::manual_seed(11);
  CgMatchModel tiny(MatcherConfigByName("cgmatch_tiny"));
  MatcherOptions options;
  options.weights = path;
  options.threshold = 0;
  const GrayImage a = RandomImage(128, 96, 5), b = RandomImage(128, 96, 6);
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}});
  const Matcher plain(options);
  const MatchResult x = plain.Match(a, b);
  EXPECT_FALSE(plain.config().fine.centred_subpixel_window);
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel_window", "centred"}});
  const Matcher centred(options);
  const MatchResult y = centred.Match(a, b);
  EXPECT_TRUE(centred.config().fine.centred_subpixel_window);
  ASSERT_EQ(x.keypoints0.size(), y.keypoints0.size());
  ASSERT_GT(x.keypoints0.size(), 0u);
  int moved = 0;
  for (size_t i = 0; i < x.keypoints0.size(); ++i) {
    EXPECT_EQ(x.keypoints0[i].x, y.keypoints0[i].x);
    moved += x.keypoints1[i].x != y.keypoints1[i].x || x.keypoints1[i].y != y.keypoints1[i].y;
  }
  EXPECT_GT(moved, 0);
  // The stage-2 temperature too (same stage-1 matches, other offsets).
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel_window", "centred"}, {"subpixel_temperature", "1"}});
  const MatchResult z = Matcher(options).Match(a, b);
  ASSERT_EQ(z.keypoints0.size(), y.keypoints0.size());
  int sharper = 0;
  for (size_t i = 0; i < y.keypoints1.size(); ++i) sharper += z.keypoints1[i].x != y.keypoints1[i].x;
  EXPECT_GT(sharper, 0);
  // The sub-pixel method: the metadata's unless the options name one.
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel", "quadratic"}});
  EXPECT_TRUE(Matcher(options).config().fine.quadratic_subpixel);
  options.subpixel = SubpixelFit::kExpectation;
  EXPECT_FALSE(Matcher(options).config().fine.quadratic_subpixel);
  EXPECT_THROW(SubpixelFitFromString("cubic"), std::invalid_argument);
  options.subpixel.reset();
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel", "cubic"}});
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel_window", "sideways"}});
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"subpixel_temperature", "warm"}});
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
}

// A smooth texture shifted by (dx, dy): the trained weights find many matches in it, with
// stage-1 peaks of many heights.
GrayImage Texture(int w, int h, double dx, double dy) {
  GrayImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h)};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double u = x + dx, v = y + dy;
      const double t = std::sin(u * 0.21) * std::cos(v * 0.17) + 0.6 * std::sin((u + 2 * v) * 0.09) +
                       0.4 * std::cos(u * v * 0.0013);
      image.pixels[static_cast<size_t>(y) * w + x] = static_cast<uint8_t>(std::clamp(128 + 60 * t, 0.0, 255.0));
    }
  }
  return image;
}

// The shipped file's metadata selects the quadratic sub-pixel fit, the patch refinement and the
// scale search 1.4,2 (its bytes are pinned by weights/SHA256SUMS, ctest WeightsMatchTheirChecksums).
TEST(ShippedWeights, SelectTheQuadraticFitPatchRefinementAndScaleSearch) {
  const SafetensorsFile shipped = ReadSafetensors(std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors");
  EXPECT_EQ(shipped.metadata.at("subpixel"), "quadratic");
  EXPECT_EQ(shipped.metadata.at("refinement"), "patch");
  EXPECT_EQ(shipped.metadata.at("config"), "cgmatch_tiny");
  EXPECT_EQ(shipped.metadata.at("scale_search"), "1.4,2");
  MatcherOptions options;
  options.weights = std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors";
  const Matcher matcher(options);
  EXPECT_TRUE(matcher.config().fine.quadratic_subpixel);
  EXPECT_EQ(matcher.refinement(), Refinement::kPatch);
  EXPECT_EQ(matcher.config().name, "cgmatch_tiny");
  EXPECT_NE(matcher.Describe().find("scale search 1.4,2"), std::string::npos);
  options.scale_search = std::vector<double>{1};  // `--scale_search 1`: off.
  EXPECT_EQ(Matcher(options).Describe().find("scale search"), std::string::npos);
}

// Patch refinement is the weights' (metadata "refinement") unless the options name it; on a
// texture shifted by a known sub-pixel amount it brings the second points onto the shift.
TEST(Matcher, PatchRefinementComesFromTheWeightsAndFindsTheShift) {
  const double dx = 2.3, dy = 1.1;
  const GrayImage a = Texture(256, 192, 0, 0), b = Texture(256, 192, dx, dy);
  auto median_error = [&](const MatchResult& r) {
    std::vector<double> e;
    for (size_t i = 0; i < r.keypoints0.size(); ++i) {
      e.push_back(std::hypot(r.keypoints1[i].x - (r.keypoints0[i].x - dx), r.keypoints1[i].y - (r.keypoints0[i].y - dy)));
    }
    std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
    return e.empty() ? 1e9 : e[e.size() / 2];
  };
  // The shipped tensors without the metadata's refinement key: a fixture made here.
  SafetensorsFile fixture = ReadSafetensors(std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors");
  fixture.metadata.erase("refinement");
  const std::string unrefined =
      (std::filesystem::temp_directory_path() / "cgmatch_no_refinement_test.safetensors").string();
  WriteSafetensors(unrefined, fixture);
  MatcherOptions options;
  options.weights = unrefined;
  options.subpixel = SubpixelFit::kQuadratic;
  const Matcher plain(options);
  EXPECT_EQ(plain.refinement(), Refinement::kNone);
  const MatchResult network = plain.Match(a, b);
  options.refinement = Refinement::kPatch;
  const Matcher refined(options);
  EXPECT_EQ(refined.refinement(), Refinement::kPatch);
  const MatchResult patch = refined.Match(a, b);
  ASSERT_EQ(network.keypoints0.size(), patch.keypoints0.size());
  ASSERT_GT(network.keypoints0.size(), 100u);
  for (size_t i = 0; i < network.keypoints0.size(); ++i) {
    EXPECT_EQ(network.keypoints0[i].x, patch.keypoints0[i].x);  // The first points stay.
    EXPECT_EQ(network.keypoints0[i].y, patch.keypoints0[i].y);
  }
  std::printf("median error: network %.3f px, patch refinement %.3f px\n", median_error(network), median_error(patch));
  EXPECT_LT(median_error(patch), 0.1);
  EXPECT_LT(median_error(patch), 0.5 * median_error(network));

  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_refinement_meta_test.safetensors").string();
  torch::manual_seed(12);
  CgMatchModel tiny(MatcherConfigByName("cgmatch_tiny"));
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"refinement", "patch"}});
  MatcherOptions from_file;
  from_file.weights = path;
  EXPECT_EQ(Matcher(from_file).refinement(), Refinement::kPatch);
  from_file.refinement = Refinement::kNone;
  EXPECT_EQ(Matcher(from_file).refinement(), Refinement::kNone);
  EXPECT_THROW(RefinementFromString("lk"), std::invalid_argument);
  from_file.refinement.reset();
  SaveWeights(*tiny, path, {{"config", "cgmatch_tiny"}, {"refinement", "sometimes"}});
  EXPECT_THROW(Matcher{from_file}, std::invalid_argument);
}

TEST(Matcher, MinFineConfidenceKeepsASubsetOfTheMatches) {
  MatcherOptions options;
  options.weights = std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors";
  const GrayImage a = Texture(256, 192, 0, 0), b = Texture(256, 192, 2.3, 1.1);
  const MatchResult all = Matcher(options).Match(a, b);
  ASSERT_GT(all.keypoints0.size(), 10u);
  std::set<std::array<float, 4>> full;
  for (size_t i = 0; i < all.keypoints0.size(); ++i) {
    full.insert({all.keypoints0[i].x, all.keypoints0[i].y, all.keypoints1[i].x, all.keypoints1[i].y});
  }
  size_t previous = all.keypoints0.size();
  bool dropped_some = false;
  for (double t : {0.01, 0.05, 0.1, 0.2, 0.4}) {
    options.min_fine_confidence = t;
    const MatchResult kept = Matcher(options).Match(a, b);
    EXPECT_LE(kept.keypoints0.size(), previous) << t;
    dropped_some = dropped_some || (kept.keypoints0.size() < all.keypoints0.size() && !kept.keypoints0.empty());
    for (size_t i = 0; i < kept.keypoints0.size(); ++i) {
      EXPECT_EQ(full.count({kept.keypoints0[i].x, kept.keypoints0[i].y, kept.keypoints1[i].x, kept.keypoints1[i].y}), 1u);
    }
    std::printf("min_fine_confidence %g: %zu of %zu\n", t, kept.keypoints0.size(), all.keypoints0.size());
    previous = kept.keypoints0.size();
  }
  EXPECT_TRUE(dropped_some);
  options.min_fine_confidence = 1;
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
}

MatcherOptions ShippedWeights() {
  MatcherOptions options;
  options.weights = std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors";
  return options;
}

void ExpectSameMatches(const MatchResult& x, const MatchResult& y) {
  ASSERT_EQ(x.keypoints0.size(), y.keypoints0.size());
  for (size_t i = 0; i < x.keypoints0.size(); ++i) {
    EXPECT_EQ(x.keypoints0[i].x, y.keypoints0[i].x);
    EXPECT_EQ(x.keypoints0[i].y, y.keypoints0[i].y);
    EXPECT_EQ(x.keypoints1[i].x, y.keypoints1[i].x);
    EXPECT_EQ(x.keypoints1[i].y, y.keypoints1[i].y);
    EXPECT_EQ(x.scores[i], y.scores[i]);
  }
}

TEST(Matcher, CachedFeaturesGiveTheSameMatches) {
  const Matcher matcher(ShippedWeights());
  const GrayImage a = Texture(256, 192, 0, 0), b = Texture(256, 192, 2.3, 1.1);
  const auto fa = matcher.Extract(a), fb = matcher.Extract(b);
  EXPECT_GT(fa->NumBytes(), 0u);
  const MatchResult x = matcher.Match(*fa, *fb), y = matcher.Match(a, b);
  ASSERT_GT(x.keypoints0.size(), 100u);
  ExpectSameMatches(x, y);
}

// One Matcher shared by two threads gives each call the matches it gives alone.
TEST(Matcher, MatchIsSafeFromTwoThreadsOnOneObject) {
  const Matcher matcher(ShippedWeights());
  const GrayImage a = Texture(256, 192, 0, 0), b = Texture(256, 192, 2.3, 1.1), c = Texture(256, 192, -1.7, 0.6);
  const MatchResult ab = matcher.Match(a, b), ac = matcher.Match(a, c);
  ASSERT_GT(ab.keypoints0.size(), 100u);
  ASSERT_GT(ac.keypoints0.size(), 100u);
  std::vector<MatchResult> first(3), second(3);
  std::thread t1([&] {
    for (auto& r : first) r = matcher.Match(a, b);
  });
  std::thread t2([&] {
    for (auto& r : second) r = matcher.Match(a, c);
  });
  t1.join();
  t2.join();
  for (const auto& r : first) ExpectSameMatches(r, ab);
  for (const auto& r : second) ExpectSameMatches(r, ac);
  EXPECT_GT(matcher.StageMilliseconds().at("backbone"), 0.0);
}

// A randomly initialised Matcher is the same network every time, and building it leaves the
// process's torch generator where it was.
TEST(Matcher, RandomWeightsAreSeededWithoutTouchingTheTorchGenerator) {
  torch::manual_seed(5);
  const torch::Tensor expected = torch::rand({8});
  torch::manual_seed(5);
  MatcherOptions options;
  options.threshold = 0;
  const Matcher one(options);
  EXPECT_TRUE(torch::equal(torch::rand({8}), expected));
  const Matcher two(options);
  const GrayImage a = Texture(128, 96, 0, 0), b = Texture(128, 96, 1.5, 0.5);
  ExpectSameMatches(one.Match(a, b), two.Match(a, b));
}

MatcherOptions RotationOptions(std::vector<int> rotations) {
  MatcherOptions options;
  options.threshold = 0;
  options.confidence_maps = true;
  options.rotations = std::move(rotations);
  return options;
}

// Searching 180° on a half-turned second image undoes the turn exactly: the same matches as
// the unturned pair, with the second keypoints mapped into the turned image.
TEST(Matcher, RotationSearchMapsKeypointsIntoTheTurnedImage) {
  const GrayImage a = RandomImage(160, 96, 5), b = RandomImage(160, 96, 6);
  const MatchResult plain = Matcher(RotationOptions({0})).Match(a, b);
  const MatchResult turned = Matcher(RotationOptions({180})).Match(a, RotateClockwise(b, 2));
  EXPECT_EQ(turned.rotation_deg, 180);
  ASSERT_GT(plain.scores.size(), 0u);
  ASSERT_EQ(turned.scores.size(), plain.scores.size());
  for (size_t i = 0; i < plain.scores.size(); ++i) {
    EXPECT_EQ(turned.keypoints0[i].x, plain.keypoints0[i].x);
    EXPECT_EQ(turned.keypoints0[i].y, plain.keypoints0[i].y);
    EXPECT_FLOAT_EQ(turned.keypoints1[i].x, 160 - plain.keypoints1[i].x);
    EXPECT_FLOAT_EQ(turned.keypoints1[i].y, 96 - plain.keypoints1[i].y);
    EXPECT_EQ(turned.scores[i], plain.scores[i]);
  }
  // The second confidence map is turned back too.
  EXPECT_EQ(turned.confidence1.values, RotateClockwise(plain.confidence1, 2).values);
}

// With several angles the one with the most matches wins; a quarter turn of a non-square
// image also runs (the turned image has its sides swapped).
TEST(Matcher, RotationSearchKeepsTheAngleWithMostMatches) {
  const GrayImage a = RandomImage(160, 96, 7), b = RandomImage(128, 96, 8);
  std::vector<size_t> counts;
  for (int degrees : {0, 90, 180}) counts.push_back(Matcher(RotationOptions({degrees})).Match(a, b).scores.size());
  const MatchResult r = Matcher(RotationOptions({0, 90, 180})).Match(a, b);
  const size_t best = std::max_element(counts.begin(), counts.end()) - counts.begin();
  EXPECT_EQ(r.scores.size(), counts[best]);
  EXPECT_EQ(r.rotation_deg, static_cast<int>(90 * best));
  EXPECT_LE(r.max_clamp_px, 0.5f + 1e-4f);  // Sizes that are multiples of 32: one original pixel per network pixel.
  EXPECT_THROW(Matcher(RotationOptions({45})), std::invalid_argument);
  EXPECT_THROW(Matcher(RotationOptions({})), std::invalid_argument);
}


// RotationChoice::kCovisibility matches one turn, the one the co-visibility score prefers:
// for a second image that is the first turned upside down, the half turn (the search's view
// of it is the first image itself), with exactly the matches of searching that turn alone.
TEST(Matcher, CovisibilityRotationChoiceMatchesTheBestScoredTurnAlone) {
  const GrayImage a = RandomImage(160, 96, 9);
  const GrayImage b = RotateClockwise(a, 2);
  MatcherOptions options = RotationOptions({0, 180});
  options.rotation_choice = RotationChoice::kCovisibility;
  const Matcher choosing(options);
  const CovisibilityResult scored = choosing.Covisibility(*choosing.Extract(a), *choosing.Extract(b));
  EXPECT_EQ(scored.rotation_deg, 180);
  const MatchResult r = choosing.Match(a, b);
  EXPECT_EQ(r.rotation_deg, 180);
  ExpectSameMatches(r, Matcher(RotationOptions({180})).Match(a, b));
  // The scored turn given: the same match; a turn that is not searched is refused.
  const auto fa = choosing.Extract(a), fb = choosing.Extract(b);
  ExpectSameMatches(choosing.Match(*fa, *fb, scored.rotation_deg), r);
  EXPECT_THROW(choosing.Match(*fa, *fb, 90), std::invalid_argument);
  EXPECT_TRUE(choosing.ChoosesRotationByCovisibility());
  EXPECT_GT(choosing.StageMilliseconds().count("covisibility"), 0u);
  EXPECT_NE(choosing.Describe().find("rotations 0,180 (turn by co-visibility)"), std::string::npos);
  // One angle: nothing to choose, no score computed.
  MatcherOptions single = RotationOptions({0});
  single.rotation_choice = RotationChoice::kCovisibility;
  const Matcher one(single);
  ExpectSameMatches(one.Match(a, b), Matcher(RotationOptions({0})).Match(a, b));
  EXPECT_EQ(one.StageMilliseconds().count("covisibility"), 0u);
  EXPECT_FALSE(one.ChoosesRotationByCovisibility());
  EXPECT_EQ(RotationChoiceFromString("matches"), RotationChoice::kMostMatches);
  EXPECT_THROW(RotationChoiceFromString("best"), std::invalid_argument);
}

// The photo's pixels in [x, x + w) x [y, y + h), each output pixel the mean of a
// `bin` x `bin` block (bin 2: the region at half size, exactly).
GrayImage BinnedCrop(const cv::Mat& photo, int x, int y, int w, int h, int bin) {
  GrayImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h)};
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      int sum = 0;
      for (int i = 0; i < bin * bin; ++i) sum += photo.at<uint8_t>(y + r * bin + i / bin, x + c * bin + i % bin);
      image.pixels[static_cast<size_t>(r) * w + c] = static_cast<uint8_t>((sum + bin * bin / 2) / (bin * bin));
    }
  }
  return image;
}

// A scale search that finds nothing better returns the pair as given, bit for bit; whatever
// wins, the keypoints are in the original images' pixels and the count is the largest.
TEST(Matcher, ScaleSearchKeepsTheCandidateWithMostMatches) {
  const GrayImage a = RandomImage(256, 192, 9), b = RandomImage(192, 160, 10);
  MatcherOptions options = RotationOptions({0});
  const MatchResult plain = Matcher(options).Match(a, b);
  options.scale_search = std::vector<double>{2, 1, 2};  // 1s and repeats are dropped.
  options.scale_search_every_pair = true;
  const Matcher searching(options);
  EXPECT_NE(searching.Describe().find("scale search 2"), std::string::npos);
  const MatchResult r = searching.Match(a, b);
  EXPECT_TRUE(r.scale_searched);
  EXPECT_GE(r.scores.size(), plain.scores.size());
  EXPECT_TRUE(r.relative_scale == 1 || r.relative_scale == 2 || r.relative_scale == 0.5);
  if (r.relative_scale == 1) ExpectSameMatches(r, plain);
  for (size_t i = 0; i < r.scores.size(); ++i) {
    EXPECT_TRUE(r.keypoints0[i].x >= 0 && r.keypoints0[i].x <= 256 && r.keypoints0[i].y >= 0 && r.keypoints0[i].y <= 192);
    EXPECT_TRUE(r.keypoints1[i].x >= 0 && r.keypoints1[i].x <= 192 && r.keypoints1[i].y >= 0 && r.keypoints1[i].y <= 160);
  }
  options.scale_search = std::vector<double>{0.5};
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
  options.scale_search = std::vector<double>{9};
  EXPECT_THROW(Matcher{options}, std::invalid_argument);
}

// A zoom-out of 2 (the second image shows twice the extent at half the size; graf's first
// photo) is past what the network matches at one scale; the search downscales the first image
// by 2 and finds the geometry: far more matches within 3 px of the true map.
TEST(ShippedWeights, ScaleSearchMatchesAZoomOutOfTwo) {
  const char* env = std::getenv("CGMATCH_SHARED_DATA");
  const std::string path = std::string(env ? env : CGMATCH_DEFAULT_SHARED_DATA) + "/homography/oxford_graf/img1.png";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "shared data not found: " << path;
  const cv::Mat photo = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(photo.empty()) << path;
  // Image 1: the 768 x 576 region at (16, 32) at half size; image 0: its central 384 x 288 at
  // full size, so image-1 point c (COLMAP pixels) is image-0 point 2 c - (192, 144).
  const GrayImage a = BinnedCrop(photo, 16 + 192, 32 + 144, 384, 288, 1), b = BinnedCrop(photo, 16, 32, 384, 288, 2);
  auto correct = [](const MatchResult& r) {
    int n = 0;
    for (size_t i = 0; i < r.scores.size(); ++i) {
      n += std::hypot(r.keypoints0[i].x - (2 * r.keypoints1[i].x - 192), r.keypoints0[i].y - (2 * r.keypoints1[i].y - 144)) < 3;
    }
    return n;
  };
  MatcherOptions options;
  options.weights = std::string(CGMATCH_WEIGHTS_DIR) + "/cgmatch_tiny.safetensors";
  options.scale_search = std::vector<double>{};
  const MatchResult plain = Matcher(options).Match(a, b);
  options.scale_search = std::vector<double>{2};
  const Matcher searching(options);
  const auto fa = searching.Extract(a), fb = searching.Extract(b);
  const size_t extracted_bytes = fa->NumBytes();
  const MatchResult searched = searching.Match(*fa, *fb);
  // The downscaled views are computed for the searched pair, not before.
  EXPECT_GT(fa->NumBytes(), extracted_bytes);
  std::printf("correct within 3 px: %d of %zu at one scale, %d of %zu with the search (relative scale %g)\n",
              correct(plain), plain.scores.size(), correct(searched), searched.scores.size(), searched.relative_scale);
  EXPECT_TRUE(searched.scale_searched);
  EXPECT_EQ(searched.relative_scale, 2);
  EXPECT_GT(correct(searched), 150);
  EXPECT_GT(correct(searched), 0.9 * searched.scores.size());
  EXPECT_GT(correct(searched), 2 * correct(plain));
  // A pair at one scale (two overlapping crops) is not searched: the matches as given.
  const GrayImage c = BinnedCrop(photo, 16 + 192 + 40, 32 + 144 + 24, 384, 288, 1);
  const auto fc = searching.Extract(c);
  const size_t c_bytes = fc->NumBytes();
  const MatchResult same = searching.Match(*fa, *fc);
  EXPECT_FALSE(same.scale_searched);
  EXPECT_EQ(fc->NumBytes(), c_bytes);  // Nor are c's downscaled views computed.
  options.scale_search = std::vector<double>{};
  ExpectSameMatches(same, Matcher(options).Match(a, c));
}

}  // namespace
}  // namespace cgmatch
