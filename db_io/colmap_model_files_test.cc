#include "db_io/colmap_model_files.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

// A two-image, one-point model in COLMAP's text format, as COLMAP writes it.
const std::string kCameras = "# Camera list\n1 PINHOLE 640 480 500 500 320 240\n";
const std::string kImages =
    "# Image list\n"
    "1 1 0 0 0 0 0 0 1 a.png\n"
    "10 20 1 30 40 -1\n"
    "2 1 0 0 0 1 0 0 1 b.png\n"
    "11 21 1\n";
const std::string kPoints = "# 3D points\n1 0 0 5 255 0 0 0.5 1 0 2 0\n";

std::string TextError(const std::string& cameras, const std::string& images, const std::string& points) {
  try {
    CheckColmapModelText(cameras, images, points, "m");
  } catch (const ModelFileError& e) {
    return e.what();
  }
  return "";
}

template <typename T>
void Put(std::string* bytes, T value) {
  bytes->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// The same model in COLMAP's binary format (Reconstruction::WriteBinary's layout).
struct BinaryModel {
  std::string cameras, images, points;
  BinaryModel() {
    Put<uint64_t>(&cameras, 1);
    Put<uint32_t>(&cameras, 1);
    Put<int32_t>(&cameras, 1);  // PINHOLE
    Put<uint64_t>(&cameras, 640);
    Put<uint64_t>(&cameras, 480);
    for (double p : {500.0, 500.0, 320.0, 240.0}) Put(&cameras, p);
    Put<uint64_t>(&images, 2);
    for (uint32_t id : {1u, 2u}) {
      Put<uint32_t>(&images, id);
      for (double q : {1.0, 0.0, 0.0, 0.0, id == 2 ? 1.0 : 0.0, 0.0, 0.0}) Put(&images, q);
      Put<uint32_t>(&images, 1);
      images += id == 1 ? std::string("a.png", 6) : std::string("b.png", 6);  // With the NUL.
      Put<uint64_t>(&images, id == 1 ? 2 : 1);
      Put<double>(&images, 10);
      Put<double>(&images, 20);
      Put<uint64_t>(&images, 1);
      if (id == 1) {
        Put<double>(&images, 30);
        Put<double>(&images, 40);
        Put<uint64_t>(&images, ~0ull);
      }
    }
    Put<uint64_t>(&points, 1);
    Put<uint64_t>(&points, 1);
    for (double x : {0.0, 0.0, 5.0}) Put(&points, x);
    points += std::string("\xff\x00\x00", 3);
    Put<double>(&points, 0.5);
    Put<uint64_t>(&points, 2);
    for (uint32_t v : {1u, 0u, 2u, 0u}) Put(&points, v);
  }
  std::string Error() const {
    try {
      CheckColmapModelBinary(cameras, images, points, "m");
    } catch (const ModelFileError& e) {
      return e.what();
    }
    return "";
  }
};

TEST(ColmapModelFiles, AcceptsWellFormedModels) {
  const auto text = CheckColmapModelText(kCameras, kImages, kPoints, "m");
  EXPECT_EQ(text.num_cameras, 1u);
  EXPECT_EQ(text.num_images, 2u);
  EXPECT_EQ(text.num_points3D, 1u);
  EXPECT_EQ(text.num_observations, 2u);
  EXPECT_EQ(BinaryModel().Error(), "");
  // An image without 2D points has an empty POINTS2D line.
  EXPECT_EQ(TextError(kCameras, "1 1 0 0 0 0 0 0 1 a.png\n\n", ""), "");
}

TEST(ColmapModelFiles, RejectsWhatCrashesColmapsTextReader) {
  // Each of these aborted the process in a glog CHECK, or threw stold / unordered_map::at.
  EXPECT_EQ(TextError("1 PINHOL 640 480 500 320 240\n", kImages, kPoints).find("m/cameras.txt:1: unknown camera model 'PINHOL'"), 0u);
  EXPECT_EQ(TextError("1 PINHOLE 640 480 500 500 320\n", kImages, kPoints),
            "m/cameras.txt:1: camera 1: camera model PINHOLE takes 4 parameters, got 3");
  EXPECT_EQ(TextError("1 PINHOLE 640 480 -500 500 320 240\n", kImages, kPoints).find("m/cameras.txt:1: camera 1: focal length"), 0u);
  EXPECT_EQ(TextError("1 PINHOLE 640 480 500  500 320 240\n", kImages, kPoints),
            "m/cameras.txt:1: two spaces in a row (COLMAP's text format separates fields by one space)");
  EXPECT_EQ(TextError(kCameras, "1 1 0 0 0 0 0 0 7 a.png\n\n", ""),
            "m: image 1 refers to camera 7, which cameras does not hold");
  EXPECT_EQ(TextError(kCameras, "1 1 0 0 0 0 0 0 1 a.png\n", ""), "m/images.txt:1: image 1 has no POINTS2D line");
  EXPECT_EQ(TextError(kCameras, "1 1 0 0 0 0 0 0 1 a.png\n10 20\n", ""),
            "m/images.txt:2: expected (X, Y, POINT3D_ID) triples, found 2 fields");
  EXPECT_EQ(TextError(kCameras, "1 0 0 0 0 0 0 0 1 a.png\n\n", ""), "m/images.txt:1: zero quaternion");
  EXPECT_EQ(TextError(kCameras, kImages, "1 0 0 5 255 0 0 0.5 3 0\n"),
            "m: 3D point 1 is seen in image 3, which images does not hold");
  EXPECT_EQ(TextError(kCameras, kImages, "1 0 0 5 255 0 0 0.5 1 1 2 0\n"),
            "m: 3D point 1 is seen at point 1 of image 1, which does not refer back to it");
  EXPECT_EQ(TextError(kCameras, kImages, "2 0 0 5 255 0 0 0.5 1 0 2 0\n"),
            "m: image 1, point 0 refers to 3D point 1, which points3D does not hold");
  EXPECT_EQ(TextError(kCameras, kImages, "1 0 0 5 255 0 0 0.5 1 0\n"),
            "m: image 2, point 0 refers to 3D point 1, whose track does not list it");
  EXPECT_EQ(TextError(kCameras, kImages, "1 0 x 5 255 0 0 0.5 1 0 2 0\n"),
            "m/points3D.txt:1: coordinate 'x' is not a finite number");
}

TEST(ColmapModelFiles, RejectsTruncatedAndCorruptBinaryFiles) {
  const BinaryModel good;
  // Every truncation of every file is an error, never a crash or a silent read.
  for (std::string BinaryModel::*file : {&BinaryModel::cameras, &BinaryModel::images, &BinaryModel::points}) {
    for (size_t n = 0; n < (good.*file).size(); ++n) {
      BinaryModel cut;
      (cut.*file).resize(n);
      EXPECT_NE(cut.Error(), "") << n;
    }
  }
  {
    BinaryModel m;  // Half of cameras.bin: COLMAP read a focal length of 1e-322 from it.
    m.cameras.resize(m.cameras.size() / 2);
    EXPECT_NE(m.Error().find("m/cameras.bin: at byte"), std::string::npos) << m.Error();
    EXPECT_NE(m.Error().find("(truncated)"), std::string::npos) << m.Error();
  }
  {
    BinaryModel m;  // An unknown model id.
    const int32_t bad = 99;
    std::memcpy(&m.cameras[12], &bad, 4);
    EXPECT_EQ(m.Error(), "m/cameras.bin: at byte 16: camera 1: unknown camera model id 99");
  }
  {
    BinaryModel m;  // A garbage point count: COLMAP allocated it (std::bad_alloc).
    const uint64_t huge = 1ull << 60;
    std::memcpy(&m.images[8 + 4 + 56 + 4 + 6], &huge, 8);
    EXPECT_NE(m.Error().find("number of 2D points 1152921504606846976 needs more bytes than the file holds"),
              std::string::npos)
        << m.Error();
  }
  {
    BinaryModel m;  // Trailing bytes.
    m.points += "x";
    EXPECT_NE(m.Error().find("1 bytes after the last record"), std::string::npos) << m.Error();
  }
}

TEST(ColmapModelFiles, ChecksFoldersLikeColmapsReader) {
  testing::TempDir dir;
  EXPECT_THROW(CheckColmapModelFiles(dir.File("missing")), ModelFileError);
  std::filesystem::create_directories(dir.File("m"));
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::FILE* f = std::fopen(dir.File("m/" + name).c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
  };
  write("cameras.txt", kCameras);
  write("images.txt", kImages);
  EXPECT_THROW(CheckColmapModelFiles(dir.File("m")), ModelFileError);  // No points3D.
  write("points3D.txt", kPoints);
  EXPECT_FALSE(CheckColmapModelFiles(dir.File("m")).binary);
  const BinaryModel binary;
  write("cameras.bin", binary.cameras);
  write("images.bin", binary.images);
  write("points3D.bin", binary.points);
  EXPECT_TRUE(CheckColmapModelFiles(dir.File("m")).binary);  // Binary first, as COLMAP reads.
}

TEST(ColmapModelFiles, TheSharedGroundTruthModelsPass) {
  const char* env = std::getenv("CGMATCH_SHARED_DATA");
  const std::string root = env ? env : CGMATCH_DEFAULT_SHARED_DATA;
  if (!std::filesystem::exists(root)) GTEST_SKIP() << root << " not found";
  for (const char* scene : {"strecha_fountain-P11", "middlebury_templeSparseRing"}) {
    const auto summary = CheckColmapModelFiles(root + "/multiview/" + scene + "/colmap_gt_model");
    EXPECT_GT(summary.num_images, 10u) << scene;
  }
}

}  // namespace
}  // namespace cgmatch
