#include "localization/image_files.h"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include <util/bitmap.h>

#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

using testing::TempDir;

struct Scene {
  TempDir dir;
  std::string images;
  Scene() {
    SyntheticSceneOptions options;
    options.num_images = 3;
    options.width = 64;
    options.height = 48;
    WriteSyntheticScene(dir.path().string(), options);
    images = dir.File("images");
    std::filesystem::create_directories(images + "/sub");
    std::filesystem::copy_file(images + "/view_00.png", images + "/sub/copy.png");
    std::ofstream(images + "/notes.txt") << "not an image";
  }
};

TEST(ImageFiles, ListsImagesRecursivelyWithRelativeNames) {
  Scene s;
  EXPECT_EQ(ListImages(s.images), (std::vector<std::string>{"sub/copy.png", "view_00.png", "view_01.png", "view_02.png"}));
  EXPECT_THROW(ListImages(s.dir.File("nope")), std::runtime_error);
}

TEST(ImageFiles, ReadsSizeAndReportsBadFiles) {
  Scene s;
  const auto info = ReadImageFileInfo(s.images, "view_01.png");
  EXPECT_EQ(info.width, 64u);
  EXPECT_EQ(info.height, 48u);
  EXPECT_FALSE(info.exif_focal_px);
  std::ofstream(s.images + "/corrupt.png") << "\x89PNG garbage";
  EXPECT_THROW(ReadImageFileInfo(s.images, "corrupt.png"), std::runtime_error);
  EXPECT_THROW(ReadImageFileInfo(s.images, "missing.png"), std::runtime_error);
}

TEST(ImageFiles, TruncatedFilesAreRefusedAndAppendedDataIsNot) {
  Scene s;
  colmap::Bitmap bitmap;
  bitmap.Allocate(64, 48, /*as_rgb=*/false);
  for (int y = 0; y < 48; ++y) {
    for (int x = 0; x < 64; ++x) bitmap.SetPixel(x, y, colmap::BitmapColor<uint8_t>((x * 7 + y * 13) % 256));
  }
  const std::string jpeg = s.dir.File("a.jpg");
  ASSERT_TRUE(bitmap.Write(jpeg));
  EXPECT_EQ(CheckImageFile(jpeg).width, 64u);
  const std::string whole = testing::ReadFileBytes(jpeg), png = testing::ReadFileBytes(s.images + "/view_00.png");
  auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(s.dir.File(name), std::ios::binary) << bytes;
    return s.dir.File(name);
  };
  // A motion photo: a video appended after the end-of-image marker, with scan markers in it.
  std::string video(20000, '\x11');
  for (size_t i = 0; i < video.size(); i += 997) video.replace(i, 2, "\xFF\xDA");
  EXPECT_NO_THROW(CheckImageFile(write("motion.jpg", whole + video)));
  EXPECT_NO_THROW(CheckImageFile(write("tail.png", png + std::string(10000, 'x'))));
  for (size_t cut : {whole.size() - 2, whole.size() / 2}) {  // (Cut inside the header: "cannot decode".)
    try {
      CheckImageFile(write("cut.jpg", whole.substr(0, cut)));
      ADD_FAILURE() << "accepted a JPEG cut at " << cut;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("truncated JPEG"), std::string::npos) << e.what();
    }
  }
  try {
    CheckImageFile(write("cut.png", png.substr(0, png.size() - 12)));  // Without its IEND chunk.
    ADD_FAILURE() << "accepted a PNG without IEND";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated PNG"), std::string::npos) << e.what();
  }
}

TEST(ImageFiles, AddsImagesWithCamerasByMode) {
  Scene s;
  ColmapDatabase db(s.dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  ImageImportOptions options;
  options.camera_mode = CameraMode::kPerFolder;
  const auto result = AddImagesToDatabase(&db, s.images, ListImages(s.images), options);
  EXPECT_EQ(result.num_added, 4u);
  EXPECT_EQ(db.ReadCameras().size(), 2u);  // "" and "sub".
  const auto camera = db.ReadCameras()[0];
  EXPECT_EQ(camera.model_id, 2);
  EXPECT_DOUBLE_EQ(camera.params[0], 1.2 * 64);
  // Running again adds nothing.
  EXPECT_EQ(AddImagesToDatabase(&db, s.images, ListImages(s.images), options).num_existing, 4u);
}

// A grey JPEG of the given size whose EXIF names a camera make and model (an APP1 segment
// with a little-endian TIFF block holding IFD0's Make and Model tags).
void WriteJpegWithExifCamera(const std::string& path, int width, int height, const std::string& make,
                             const std::string& model) {
  colmap::Bitmap bitmap;
  bitmap.Allocate(width, height, /*as_rgb=*/false);
  bitmap.Fill(colmap::BitmapColor<uint8_t>(120));
  ASSERT_TRUE(bitmap.Write(path));
  std::ifstream in(path, std::ios::binary);
  std::string jpeg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  std::string tiff = std::string("II*\0", 4) + std::string("\x08\0\0\0", 4);
  auto u16 = [&](uint16_t v) { tiff += static_cast<char>(v & 0xff), tiff += static_cast<char>(v >> 8); };
  auto u32 = [&](uint32_t v) {
    for (int i = 0; i < 4; ++i) tiff += static_cast<char>((v >> (8 * i)) & 0xff);
  };
  const std::string make_z = make + std::string(1, '\0'), model_z = model + std::string(1, '\0');
  const uint32_t data = 8 + 2 + 2 * 12 + 4;  // After the IFD and its next-IFD offset.
  u16(2);
  u16(0x010f), u16(2), u32(make_z.size()), u32(data);                  // Make, ASCII.
  u16(0x0110), u16(2), u32(model_z.size()), u32(data + make_z.size());  // Model, ASCII.
  u32(0);
  tiff += make_z + model_z;
  const std::string payload = std::string("Exif\0\0", 6) + tiff;
  const size_t length = payload.size() + 2;
  const std::string app1 = std::string("\xff\xe1", 2) + static_cast<char>(length >> 8) +
                           static_cast<char>(length & 0xff) + payload;
  jpeg.insert(2, app1);  // Right after the start-of-image marker.
  std::ofstream(path, std::ios::binary) << jpeg;
}

// kGrouped: one camera per size and EXIF camera. The scene's PNGs have no EXIF: the 64x48
// views share one camera wherever their folder; a view of another size gets its own.
TEST(ImageFiles, GroupedCamerasShareBySizeAndExif) {
  Scene s;
  colmap::Bitmap bitmap;
  bitmap.Allocate(80, 48, /*as_rgb=*/false);
  bitmap.Fill(colmap::BitmapColor<uint8_t>(90));
  ASSERT_TRUE(bitmap.Write(s.images + "/wide.png"));
  // Two 64x48 cameras that EXIF tells apart (from the 64x48 views without EXIF too).
  WriteJpegWithExifCamera(s.images + "/a1.jpg", 64, 48, "MakerA", "ModelOne");
  WriteJpegWithExifCamera(s.images + "/a2.jpg", 64, 48, "MakerA", "ModelOne");
  WriteJpegWithExifCamera(s.images + "/b1.jpg", 64, 48, "MakerB", "ModelTwo");
  EXPECT_FALSE(ReadImageFileInfo(s.images, "a1.jpg").exif_camera.empty());
  EXPECT_TRUE(ReadImageFileInfo(s.images, "view_00.png").exif_camera.empty());
  ColmapDatabase db(s.dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  ImageImportOptions options;
  options.camera_mode = CameraModeFromString("grouped");
  EXPECT_EQ(CameraModeName(options.camera_mode), "grouped");
  EXPECT_EQ(AddImagesToDatabase(&db, s.images, ListImages(s.images), options).num_added, 8u);
  std::map<camera_t, std::set<std::string>> views;
  for (const auto& image : db.ReadImages()) views[image.camera_id].insert(image.name);
  std::set<std::set<std::string>> groups;
  for (const auto& [camera, names] : views) groups.insert(names);
  EXPECT_EQ(groups, (std::set<std::set<std::string>>{{"sub/copy.png", "view_00.png", "view_01.png", "view_02.png"},
                                                      {"wide.png"},
                                                      {"a1.jpg", "a2.jpg"},
                                                      {"b1.jpg"}}));
  EXPECT_EQ(db.ReadCameras().size(), 4u);
}

TEST(ImageFiles, CorruptImagesStopOrAreSkipped) {
  Scene s;
  std::ofstream(s.images + "/corrupt.png") << "garbage";
  ColmapDatabase db(s.dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  ImageImportOptions options;
  EXPECT_THROW(AddImagesToDatabase(&db, s.images, {"view_00.png", "corrupt.png"}, options), std::runtime_error);
  EXPECT_EQ(db.ReadImages().size(), 0u);  // Nothing half-written.
  options.skip_bad_images = true;
  const auto result = AddImagesToDatabase(&db, s.images, {"view_00.png", "corrupt.png"}, options);
  EXPECT_EQ(result.num_added, 1u);
  ASSERT_EQ(result.skipped.size(), 1u);
  EXPECT_NE(result.skipped[0].find("corrupt.png"), std::string::npos);
}

TEST(ImageFiles, GivenIntrinsicsAreChecked) {
  ImageImportOptions options;
  options.camera_model = "PINHOLE";
  options.camera_params = {1, 2, 3};
  EXPECT_THROW(options.Check(), std::invalid_argument);
  EXPECT_THROW(CameraModeFromString("per_rig"), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
