// Uses the installed cgmatch as a library: the network on two generated images, its matches
// quantized into a new COLMAP database, and the database exported to hloc's files.
// Exit code 0 only when every step gave what it should.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "db_io/camera_models.h"
#include "db_io/colmap_database.h"
#include "db_io/hloc_export.h"
#include "db_io/match_import_job.h"
#include "matcher/matcher.h"
#include "plugin/pipeline.h"

namespace {

cgmatch::GrayImage Texture(int width, int height, double shift) {
  cgmatch::GrayImage image;
  image.width = width;
  image.height = height;
  image.pixels.resize(static_cast<size_t>(width) * height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double u = x + shift;
      const double v = 127 + 60 * std::sin(u * 0.21) * std::cos(y * 0.17) + 50 * std::sin((u + 2 * y) * 0.05);
      image.pixels[static_cast<size_t>(y) * width + x] = static_cast<uint8_t>(std::lround(v));
    }
  }
  return image;
}

void WritePgm(const std::string& path, const cgmatch::GrayImage& image) {
  std::ofstream file(path, std::ios::binary);
  file << "P5\n" << image.width << " " << image.height << "\n255\n";
  file.write(reinterpret_cast<const char*>(image.pixels.data()), static_cast<std::streamsize>(image.pixels.size()));
}

class NetworkSource : public cgmatch::MatchSource {
 public:
  explicit NetworkSource(const cgmatch::MatchResult& result) : result_(result) {}
  std::vector<cgmatch::RawMatch> Load(const cgmatch::ImagePair&) override {
    std::vector<cgmatch::RawMatch> raw;
    for (size_t i = 0; i < result_.scores.size(); ++i) {
      // The network gives COLMAP's pixel convention; raw matches are hloc's.
      raw.push_back(cgmatch::RawMatchFromColmap(result_.keypoints0[i].x, result_.keypoints0[i].y,
                                                result_.keypoints1[i].x, result_.keypoints1[i].y, result_.scores[i]));
    }
    return raw;
  }

 private:
  const cgmatch::MatchResult& result_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer OUTPUT_DIR\n");
    return 2;
  }
  const std::string out = argv[1];
  cgmatch::MatcherOptions options;
  options.weights = CGMATCH_WEIGHTS;
  const cgmatch::Matcher matcher(options);
  const cgmatch::MatchResult result = matcher.Match(Texture(320, 240, 0), Texture(320, 240, 6.5));
  std::printf("matches: %zu (%s)\n", result.scores.size(), matcher.Describe().c_str());
  cgmatch::ColmapDatabase db(out + "/db.db", cgmatch::ColmapDatabase::Mode::kCreateIfMissing);
  const auto camera = db.AddCamera(cgmatch::CameraFromImageSize("SIMPLE_RADIAL", 320, 240, std::nullopt));
  db.AddImage("a.png", camera);
  db.AddImage("b.png", camera);
  NetworkSource source(result);
  cgmatch::MatchImportJob job(&db, {{"a.png", "b.png"}}, {});
  const cgmatch::MatchImportStats stats = job.Run(source);
  const cgmatch::HlocExportResult hloc = cgmatch::ExportHloc(out + "/db.db", out + "/hloc");
  std::printf("keypoints written for %zu images, %zu matches; hloc: %zu images, %zu pairs\n", stats.num_images_written,
              stats.num_matches_written, hloc.num_images, hloc.num_pairs);
  // The same through the plugin's pipeline call: images on disk into a new database.
  std::filesystem::create_directories(out + "/images");
  WritePgm(out + "/images/a.pgm", Texture(320, 240, 0));
  WritePgm(out + "/images/b.pgm", Texture(320, 240, 6.5));
  cgmatch::MatchImagesOptions pipeline;
  pipeline.database_path = out + "/pipeline.db";
  pipeline.image_path = out + "/images";
  pipeline.pairs = {{"a.pgm", "b.pgm"}};
  pipeline.matcher.weights = CGMATCH_WEIGHTS;
  const cgmatch::MatchImagesResult matched = cgmatch::MatchImagesIntoDatabase(pipeline);
  std::printf("pipeline: %zu images written, %zu matches (%s)\n", matched.stats.num_images_written,
              matched.stats.num_matches_written, matched.matcher.c_str());
  const bool ok = result.scores.size() > 50 && stats.num_images_written == 2 && stats.num_matches_written > 50 &&
                  hloc.num_images == 2 && hloc.num_pairs == 1 && matched.stats.num_images_written == 2 &&
                  matched.stats.num_matches_written > 50;
  return ok ? 0 : 1;
}
