#include "localization/synthetic/indoor_benchmark.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>

#include "db_io/points.h"
#include "localization/synthetic/synthetic_scene.h"
#include "matcher/gray_images.h"
#include "matcher/rendering/indoor_scenes.h"
#include "localization/synthetic/rendered_poses.h"

namespace cgmatch {

namespace fs = std::filesystem;

void IndoorBenchmarkOptions::Check() const {
  if (num_pairs < 1) throw std::invalid_argument("indoor benchmark: num_pairs must be >= 1");
  if (width < 64 || height < 64) throw std::invalid_argument("indoor benchmark: the size must be at least 64x64");
  if (!(focal > 0)) throw std::invalid_argument("indoor benchmark: focal must be > 0");
  if (!(min_covisible > 0 && min_covisible < 1)) throw std::invalid_argument("indoor benchmark: min_covisible must be in (0, 1)");
}

namespace {

double Covisible(const RenderedView& view0, const RenderedView& view1, const PinholeCamera& camera,
                 const IndoorViews& views) {
  int seen = 0, total = 0;
  for (int y = 8; y < camera.height; y += 16) {
    for (int x = 8; x < camera.width; x += 16) {
      Eigen::Vector2d q;
      seen += ReprojectWithDepth({x, y}, view0.depth, camera, views.pose0, view1.depth, camera, views.pose1, 0.05, &q);
      ++total;
    }
  }
  return static_cast<double>(seen) / total;
}

// Exposure differs between the views as between two photos: gain, gamma, sensor noise.
void WriteView(cv::Mat image, std::mt19937_64& rng, const fs::path& path) {
  std::uniform_real_distribution<double> u(-1, 1);
  cv::pow(cv::max(image, 0.0), std::exp(0.15 * u(rng)), image);
  image *= std::exp(0.2 * u(rng));
  std::normal_distribution<float> noise(0, 0.01f);
  for (int y = 0; y < image.rows; ++y) {
    float* row = image.ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) row[x] += noise(rng);
  }
  WriteGrayPng(image, path.string());
}

}  // namespace

std::vector<IndoorBenchmarkPair> WriteIndoorBenchmark(const std::vector<std::string>& photo_paths,
                                                      const std::string& output_dir,
                                                      const IndoorBenchmarkOptions& options) {
  options.Check();
  const std::vector<cv::Mat> photos = ReadGrayPhotos(photo_paths);
  const fs::path root(output_dir);
  fs::create_directories(root / "images");
  const PinholeCamera camera{options.width, options.height, options.focal, options.focal, (options.width - 1) / 2.0,
                             (options.height - 1) / 2.0};
  std::vector<IndoorBenchmarkPair> pairs;
  std::vector<std::pair<std::string, CameraPose>> posed;
  for (int i = 0; i < options.num_pairs; ++i) {
    std::mt19937_64 rng((static_cast<uint64_t>(options.seed) << 32) ^ (static_cast<uint64_t>(i + 1) * 0x9E3779B97F4A7C15ull));
    IndoorBenchmarkPair pair;
    char stem[32];
    std::snprintf(stem, sizeof(stem), "pair_%03d", i);
    pair.name0 = std::string(stem) + "_0.png";
    pair.name1 = std::string(stem) + "_1.png";
    bool done = false;
    for (int attempt = 0; attempt < 20 && !done; ++attempt) {
      IndoorRoom room;
      const PlanarScene scene = IndoorScene(photos, rng, &room);
      const IndoorViews views = IndoorViewPair(room, {}, rng);
      const RenderedView view0 = RenderView(scene, camera, views.pose0, views.light0);
      const RenderedView view1 = RenderView(scene, camera, views.pose1, views.light1);
      pair.covisible = Covisible(view0, view1, camera, views);
      if (pair.covisible < options.min_covisible) continue;
      const Eigen::Matrix3d relative = views.pose1.R * views.pose0.R.transpose();
      pair.rotation_deg = Eigen::AngleAxisd(relative).angle() * 180 / M_PI;
      pair.baseline = (views.pose1.Centre() - views.pose0.Centre()).norm();
      WriteView(view0.image.clone(), rng, root / "images" / pair.name0);
      WriteView(view1.image.clone(), rng, root / "images" / pair.name1);
      posed.emplace_back(pair.name0, ToCameraPose(views.pose0));
      posed.emplace_back(pair.name1, ToCameraPose(views.pose1));
      done = true;
    }
    if (!done) throw std::runtime_error(std::string(stem) + ": no view pair with enough overlap in 20 rooms");
    pairs.push_back(pair);
  }
  // The renderer puts the first pixel's centre at (0, 0), as hloc does (db_io/points.h).
  const Camera colmap_camera = CameraFromParams("PINHOLE", camera.width, camera.height,
                                                {camera.fx, camera.fy, HlocToColmap(camera.cx), HlocToColmap(camera.cy)});
  const fs::path model_tmp = root / "model.tmp";
  fs::remove_all(model_tmp);
  WritePosedModel(model_tmp.string(), colmap_camera, posed);
  fs::remove_all(root / "model");
  fs::rename(model_tmp, root / "model");
  {
    std::ofstream out(root / "pair_parameters.txt");
    out << "# name0 name1 rotation_deg baseline_m covisible\n";
    char line[160];
    for (const auto& p : pairs) {
      std::snprintf(line, sizeof(line), "%s %s %.3f %.3f %.3f\n", p.name0.c_str(), p.name1.c_str(), p.rotation_deg,
                    p.baseline, p.covisible);
      out << line;
    }
  }
  const fs::path list_tmp = root / "pairs.txt.tmp";
  {
    std::ofstream out(list_tmp);
    for (const auto& p : pairs) out << p.name0 << ' ' << p.name1 << '\n';
    if (!out.flush()) throw std::runtime_error(list_tmp.string() + ": cannot write");
  }
  fs::rename(list_tmp, root / "pairs.txt");
  return pairs;
}

}  // namespace cgmatch
