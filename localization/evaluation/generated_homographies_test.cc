#include "localization/evaluation/generated_homographies.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "db_io/testing.h"
#include "localization/evaluation/benchmarks.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::ReadFileBytes;
using testing::TempDir;

// A large photo of blurred noise: smooth enough that bilinear samples agree between views.
std::string WritePhoto(const TempDir& dir, const std::string& name, int width, int height, unsigned seed) {
  cv::Mat noise(height, width, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 1);
  cv::Mat photo;
  cv::GaussianBlur(noise, photo, cv::Size(0, 0), 4.0);
  cv::normalize(photo, photo, 0, 255, cv::NORM_MINMAX);
  photo.convertTo(photo, CV_8U);
  const std::string path = dir.File(name);
  cv::imwrite(path, photo);
  return path;
}

GeneratedHomographyOptions Small(int num_pairs) {
  GeneratedHomographyOptions o;
  o.width = 160, o.height = 128, o.num_pairs = num_pairs;
  return o;
}

GeneratedHomographyOptions WithoutPhotometry(GeneratedHomographyOptions o) {
  o.max_gain = o.max_gamma = 1;
  o.max_shading = o.max_blur_sigma = o.max_noise_std = 0;
  return o;
}

TEST(GeneratedHomographies, TheSameSeedWritesTheSameFilesAndTheFileReadsBackExactly) {
  TempDir dir;
  const std::vector<std::string> photos{WritePhoto(dir, "a.png", 700, 500, 1), WritePhoto(dir, "b.png", 600, 600, 2)};
  const auto first = GenerateHomographyDataset(photos, dir.File("one"), Small(6));
  const auto second = GenerateHomographyDataset(photos, dir.File("two"), Small(6));
  ASSERT_EQ(first.size(), 6u);
  for (const char* name : {"homographies.txt", "pair_000_0.png", "pair_005_1.png"}) {
    EXPECT_EQ(ReadFileBytes(dir.File(std::string("one/") + name)), ReadFileBytes(dir.File(std::string("two/") + name)))
        << name;
  }
  EXPECT_FALSE(fs::exists(dir.File("one/homographies.txt.tmp")));
  const auto read = ReadGeneratedHomographies(dir.File("one/homographies.txt"));
  ASSERT_EQ(read.size(), first.size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].H, first[i].H);  // %.17g: the exact doubles.
    EXPECT_EQ(read[i].name1, first[i].name1);
    EXPECT_EQ(read[i].source, i % 2 == 0 ? "a.png" : "b.png");  // The photos in turn.
    EXPECT_NEAR(read[i].scale, first[i].scale, 1e-5 * first[i].scale);
  }
  GeneratedHomographyOptions other = Small(6);
  other.seed = 1;
  EXPECT_NE(GenerateHomographyDataset(photos, dir.File("three"), other)[0].H, first[0].H);
}

TEST(GeneratedHomographies, ParametersStayInTheirRangesAndCoverBothScaleDirections) {
  TempDir dir;
  const std::vector<std::string> photos{WritePhoto(dir, "a.png", 900, 700, 3)};
  const GeneratedHomographyOptions o = Small(40);
  const auto pairs = GenerateHomographyDataset(photos, dir.File("set"), o);
  int zoom_in = 0, zoom_out = 0;
  for (const GeneratedHomographyPair& p : pairs) {
    EXPECT_GE(p.scale, o.min_scale);
    EXPECT_LE(p.scale, o.max_scale);
    EXPECT_LE(std::abs(p.rotation_deg), o.max_rotation_deg);
    EXPECT_LE(std::max(p.tilt, 1 / p.tilt), o.max_tilt + 1e-9);
    EXPECT_LE(p.perspective, o.max_perspective + 1e-9);
    EXPECT_LE(std::max(p.gain, 1 / p.gain), o.max_gain + 1e-9);
    EXPECT_LE(p.blur_sigma, o.max_blur_sigma);
    zoom_in += p.scale > 1.41, zoom_out += p.scale < 0.71;
    // The overlap the generator promised, measured here on a finer grid.
    int inside = 0, total = 0;
    for (double y = 0.5; y < o.height; y += 4) {
      for (double x = 0.5; x < o.width; x += 4) {
        const auto q = ApplyHomography(p.H, x, y);
        inside += q[0] >= 0 && q[0] <= o.width - 1 && q[1] >= 0 && q[1] <= o.height - 1, ++total;
      }
    }
    EXPECT_GE(static_cast<double>(inside) / total, o.min_overlap - 0.05) << p.name0;
  }
  EXPECT_GE(zoom_in, 5);
  EXPECT_GE(zoom_out, 5);
}

// image1 at H(x) shows what image0 shows at x (no photometric change): H is the ground truth.
// A homography shifted by 3 px does not agree, so the check can fail.
TEST(GeneratedHomographies, TheSecondImageIsTheFirstSeenThroughH) {
  TempDir dir;
  const std::vector<std::string> photos{WritePhoto(dir, "a.png", 1000, 800, 4)};
  const auto pairs = GenerateHomographyDataset(photos, dir.File("set"), WithoutPhotometry(Small(5)));
  for (const GeneratedHomographyPair& p : pairs) {
    cv::Mat image0 = cv::imread(dir.File("set/" + p.name0), cv::IMREAD_GRAYSCALE);
    cv::Mat image1 = cv::imread(dir.File("set/" + p.name1), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image0.empty());
    ASSERT_FALSE(image1.empty());
    auto mean_difference = [&](double shift) {
      double sum = 0;
      int n = 0;
      for (int y = 8; y < image0.rows - 8; y += 3) {
        for (int x = 8; x < image0.cols - 8; x += 3) {
          const auto q = ApplyHomography(p.H, x, y);
          const double u = q[0] + shift, v = q[1];
          if (u < 1 || v < 1 || u > image1.cols - 2 || v > image1.rows - 2) continue;
          cv::Mat sample;
          cv::getRectSubPix(image1, cv::Size(1, 1), cv::Point2f(static_cast<float>(u), static_cast<float>(v)), sample,
                            CV_32F);
          sum += std::abs(sample.at<float>(0, 0) - image0.at<uint8_t>(y, x)), ++n;
        }
      }
      EXPECT_GT(n, 50) << p.name0;
      return sum / std::max(n, 1);
    };
    const double aligned = mean_difference(0), shifted = mean_difference(3);
    EXPECT_LT(aligned, 6.0) << p.name0 << " scale " << p.scale;
    EXPECT_GT(shifted, 2 * aligned) << p.name0;
  }
}

TEST(GeneratedHomographies, TheBenchmarkReadsTheSetAndScoresExactMatchesFully) {
  TempDir dir;
  const std::vector<std::string> photos{WritePhoto(dir, "a.png", 800, 600, 5)};
  const auto pairs = GenerateHomographyDataset(photos, dir.File("set"), Small(3));
  CheckHomographyDataset(dir.File("set"));
  size_t call = 0;
  const ImagePairMatcher oracle = [&](const std::string& image0, const std::string& image1) {
    const GeneratedHomographyPair& p = pairs.at(call++);
    EXPECT_EQ(fs::path(image0).filename(), p.name0);
    EXPECT_EQ(fs::path(image1).filename(), p.name1);
    std::vector<PointMatch> matches;
    for (double y = 4; y < 124; y += 9) {
      for (double x = 4; x < 156; x += 11) {
        const auto q = ApplyHomography(p.H, x, y);
        if (q[0] < 0 || q[1] < 0 || q[0] > 159 || q[1] > 127) continue;
        matches.push_back({HlocToColmap(x), HlocToColmap(y), HlocToColmap(q[0]), HlocToColmap(q[1])});
      }
    }
    return matches;
  };
  const HomographyBenchmark b = EvaluateHomographySequence(dir.File("set"), oracle);
  EXPECT_EQ(b.labels, (std::vector<std::string>{"pair_000", "pair_001", "pair_002"}));
  EXPECT_TRUE(b.image_indices.empty());
  ASSERT_EQ(b.generated.size(), 3u);
  EXPECT_EQ(b.generated[2].H, pairs[2].H);
  for (double mma : b.mean_mma) EXPECT_EQ(mma, 1.0);
  for (double auc : b.corner_auc) EXPECT_GT(auc, 0.99);
}

TEST(GeneratedHomographies, BadOptionsAndPhotosAreRefusedNamingThem) {
  TempDir dir;
  GeneratedHomographyOptions o = Small(2);
  o.max_perspective = 0.7;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_THROW(GeneratedHomographyPreset("extreme"), std::invalid_argument);
  EXPECT_EQ(GeneratedHomographyPreset("mild").max_scale, 1.25);
  std::ofstream(dir.File("broken.png")) << "not an image";
  try {
    GenerateHomographyDataset({dir.File("broken.png")}, dir.File("set"), Small(2));
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.png"), std::string::npos) << e.what();
  }
}

const char* kValidLine =
    "pair_000_0.png pair_000_1.png 1.1 0.01 3 -0.02 0.9 -4 1e-05 2e-05 1 a.png 1.2 5 1.5 0.1 1.1 0.9 0.2 0.5 0.01";

TEST(GeneratedHomographies, MalformedLinesNameTheFileAndLine) {
  TempDir dir;
  auto message = [&](const std::string& content) {
    std::ofstream(dir.File("homographies.txt")) << content;
    try {
      ReadGeneratedHomographies(dir.File("homographies.txt"));
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string line = kValidLine;
  EXPECT_EQ(message("# header\n" + line + "\n"), "no error");
  EXPECT_EQ(message(line + " # a trailing comment\n\n"), "no error");
  EXPECT_NE(message("# header\n" + line + "\n" + line.substr(0, 40) + "\n").find("homographies.txt:3: expected 21 fields"),
            std::string::npos);
  std::string bad_number = line;
  bad_number.replace(bad_number.find("0.01"), 4, "0.0x");
  EXPECT_NE(message(bad_number + "\n").find(":1: '0.0x' is not a number"), std::string::npos);
  EXPECT_NE(message("../x.png" + line.substr(line.find(' ')) + "\n").find(":1: image name '../x.png'"), std::string::npos);
  EXPECT_NE(message("# only a comment\n").find("no pairs"), std::string::npos);
  std::string singular = "a.png b.png 0 0 0 0 0 0 0 0 0" + line.substr(line.find(" a.png"));
  EXPECT_NE(message(singular + "\n").find(":1: H is singular"), std::string::npos);
}

// Random edits of a valid file: every outcome is a parsed list or one runtime_error that names
// the file; nothing else escapes.
TEST(GeneratedHomographies, ParserFuzzedWithMutatedLines) {
  TempDir dir;
  std::mt19937 rng(7);
  const std::string alphabet = "0123456789.-+eE /\\#\tnaif\n";
  for (int trial = 0; trial < 400; ++trial) {
    std::string content = std::string(kValidLine) + "\n" + kValidLine + "\n";
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const size_t at = rng() % content.size();
      switch (rng() % 3) {
        case 0: content[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: content.erase(at, 1 + rng() % 6); break;
        default: content.insert(at, 1, alphabet[rng() % alphabet.size()]);
      }
    }
    std::ofstream(dir.File("h.txt"), std::ios::trunc) << content;
    try {
      const auto pairs = ReadGeneratedHomographies(dir.File("h.txt"));
      EXPECT_FALSE(pairs.empty());
      for (const auto& p : pairs) {
        for (double v : p.H) EXPECT_TRUE(std::isfinite(v));
      }
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("h.txt"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace cgmatch
