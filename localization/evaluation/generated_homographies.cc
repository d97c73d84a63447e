#include "localization/evaluation/generated_homographies.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "matcher/gray_images.h"
#include "matcher/image_warp.h"

namespace cgmatch {

namespace fs = std::filesystem;

void GeneratedHomographyOptions::Check() const {
  if (width < 64 || height < 64) throw std::invalid_argument("generated homographies: the size must be at least 64x64");
  if (num_pairs < 1) throw std::invalid_argument("generated homographies: num_pairs must be >= 1");
  if (!(min_scale > 0 && max_scale >= min_scale)) throw std::invalid_argument("generated homographies: bad scale range");
  if (!(max_rotation_deg >= 0 && max_rotation_deg <= 180)) throw std::invalid_argument("generated homographies: max_rotation_deg must be in [0, 180]");
  if (!(max_tilt >= 1 && max_tilt <= 8)) throw std::invalid_argument("generated homographies: max_tilt must be in [1, 8]");
  // Past 0.5 the projective term can send a corner to infinity.
  if (!(max_perspective >= 0 && max_perspective < 0.5)) throw std::invalid_argument("generated homographies: max_perspective must be in [0, 0.5)");
  if (!(max_translation >= 0 && max_translation <= 0.5)) throw std::invalid_argument("generated homographies: max_translation must be in [0, 0.5]");
  if (!(min_overlap > 0 && min_overlap <= 1)) throw std::invalid_argument("generated homographies: min_overlap must be in (0, 1]");
  if (!(max_gain >= 1 && max_gamma >= 1 && max_shading >= 0 && max_shading < 1 && max_blur_sigma >= 0 && max_noise_std >= 0)) {
    throw std::invalid_argument("generated homographies: bad photometric range");
  }
  if (supersampling < 1 || supersampling > 4) throw std::invalid_argument("generated homographies: supersampling must be in [1, 4]");
}

GeneratedHomographyOptions GeneratedHomographyPreset(const std::string& name) {
  GeneratedHomographyOptions o;
  if (name == "strong") return o;
  if (name == "mild") {
    o.min_scale = 0.8, o.max_scale = 1.25, o.max_rotation_deg = 10, o.max_tilt = 1.2, o.max_perspective = 0.1;
    o.max_gain = 1.2, o.max_gamma = 1.2, o.max_shading = 0.1, o.max_blur_sigma = 0.8, o.max_noise_std = 0.01;
    return o;
  }
  throw std::invalid_argument("unknown homography preset '" + name + "' (strong or mild)");
}

namespace {

// One pair's geometry in image0 pixels (0-based centres).
struct Geometry {
  cv::Matx33d H;
  double scale, rotation_deg, tilt, perspective;
};

double LogUniform(std::mt19937_64& rng, double lo, double hi) {
  if (hi <= lo) return lo;
  return std::exp(std::uniform_real_distribution<double>(std::log(lo), std::log(hi))(rng));
}

Geometry DrawGeometry(const GeneratedHomographyOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  const double w = o.width, h = o.height, cx = (w - 1) / 2, cy = (h - 1) / 2;
  Geometry g;
  g.scale = LogUniform(rng, o.min_scale, o.max_scale);
  g.rotation_deg = o.max_rotation_deg * u(rng);
  const double tilt = LogUniform(rng, 1, o.max_tilt);
  g.tilt = u01(rng) < 0.5 ? 1 / tilt : tilt;  // Squeezed or stretched with equal odds.
  const double psi = M_PI * u01(rng), c = std::cos(psi), s = std::sin(psi);
  const double px = o.max_perspective * u(rng) / w, py = o.max_perspective * u(rng) / h;
  // The largest change of the projective denominator over image0's corners.
  g.perspective = std::abs(px) * w / 2 + std::abs(py) * h / 2;
  const double a = g.rotation_deg * M_PI / 180;
  const cv::Matx33d uncentre(1, 0, -cx, 0, 1, -cy, 0, 0, 1);
  const cv::Matx33d scale(g.scale, 0, 0, 0, g.scale, 0, 0, 0, 1);
  const cv::Matx33d turn(c, -s, 0, s, c, 0, 0, 0, 1);
  const cv::Matx33d tilt_along(1, 0, 0, 0, g.tilt, 0, 0, 0, 1);
  const cv::Matx33d rotation(std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1);
  const cv::Matx33d projective(1, 0, 0, 0, 1, 0, px, py, 1);
  const cv::Matx33d recentre(1, 0, cx + o.max_translation * w * u(rng), 0, 1, cy + o.max_translation * h * u(rng), 0, 0, 1);
  g.H = recentre * projective * rotation * turn * tilt_along * turn.t() * scale * uncentre;
  return g;
}

bool Project(const cv::Matx33d& H, double x, double y, double* u, double* v) {
  const cv::Vec3d p = H * cv::Vec3d(x, y, 1);
  if (!(p[2] > 1e-6)) return false;  // Behind the camera: the map folds.
  *u = p[0] / p[2], *v = p[1] / p[2];
  return true;
}

// Share of image0 (a grid of points) that H maps inside image1; 0 when H folds image0.
double Overlap(const cv::Matx33d& H, int width, int height) {
  int inside = 0, total = 0;
  for (int gy = 0; gy < 16; ++gy) {
    for (int gx = 0; gx < 20; ++gx) {
      const double x = (gx + 0.5) * width / 20.0, y = (gy + 0.5) * height / 16.0;
      double u, v;
      if (!Project(H, x, y, &u, &v)) return 0;
      inside += u >= 0 && u <= width - 1 && v >= 0 && v <= height - 1;
      ++total;
    }
  }
  return static_cast<double>(inside) / total;
}

cv::Mat Photometry(const cv::Mat& image, const GeneratedHomographyOptions& o, GeneratedHomographyPair* p,
                   std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0, 1);
  p->gain = LogUniform(rng, 1 / o.max_gain, o.max_gain);
  p->gamma = LogUniform(rng, 1 / o.max_gamma, o.max_gamma);
  p->shading = o.max_shading * u01(rng);
  const double phi = 2 * M_PI * u01(rng);
  p->blur_sigma = o.max_blur_sigma * u01(rng);
  p->noise_std = o.max_noise_std * u01(rng);
  cv::Mat out;
  cv::pow(cv::max(image, 0.0), p->gamma, out);
  // A linear illumination ramp across the image, 1 - shading at one edge to 1 + shading at the other.
  for (int y = 0; y < out.rows; ++y) {
    float* row = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      const double xn = 2.0 * x / (out.cols - 1) - 1, yn = 2.0 * y / (out.rows - 1) - 1;
      const double ramp = 1 + p->shading * (std::cos(phi) * xn + std::sin(phi) * yn) / std::sqrt(2.0);
      row[x] = static_cast<float>(row[x] * p->gain * ramp);
    }
  }
  if (p->blur_sigma > 0.3) cv::GaussianBlur(out, out, cv::Size(0, 0), p->blur_sigma);
  std::normal_distribution<float> noise(0, static_cast<float>(p->noise_std));
  for (int y = 0; y < out.rows; ++y) {
    float* row = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) row[x] += noise(rng);
  }
  return cv::min(cv::max(out, 0.0), 1.0);
}

std::string SourceName(const std::string& path) {
  std::string name = fs::path(path).filename().string();
  for (char& c : name) {
    if (std::isspace(static_cast<unsigned char>(c))) c = '_';
  }
  return name.empty() ? "-" : name;
}

}  // namespace

std::vector<GeneratedHomographyPair> GenerateHomographyDataset(const std::vector<std::string>& photo_paths,
                                                               const std::string& output_dir,
                                                               const GeneratedHomographyOptions& o) {
  o.Check();
  if (photo_paths.empty()) throw std::invalid_argument("generated homographies: no photos");
  const std::vector<cv::Mat> photos = ReadGrayPhotos(photo_paths);
  std::error_code ec;
  fs::create_directories(output_dir, ec);
  if (!fs::is_directory(output_dir)) throw std::runtime_error(output_dir + ": cannot create the folder");
  const int w = o.width, h = o.height;
  std::vector<GeneratedHomographyPair> pairs;
  for (int i = 0; i < o.num_pairs; ++i) {
    std::mt19937_64 rng((static_cast<uint64_t>(o.seed) << 32) ^ (static_cast<uint64_t>(i + 1) * 0x9E3779B97F4A7C15ull));
    const size_t photo_index = static_cast<size_t>(i) % photos.size();
    const cv::Mat& photo = photos[photo_index];
    // Draw the geometry until image0 and image1 share enough; then place the region both
    // images need (image0's rectangle and image1's footprint in image0's pixels) in the photo
    // at a random zoom, no larger than the photo allows.
    Geometry g{};
    double z = 0, x0 = 0, y0 = 0;
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed; ++attempt) {
      g = DrawGeometry(o, rng);
      if (Overlap(g.H, w, h) < o.min_overlap) continue;
      const cv::Matx33d inverse = g.H.inv();
      double lo_x = 0, hi_x = w - 1, lo_y = 0, hi_y = h - 1;
      bool folds = false;
      for (const auto& corner : {cv::Point2d(0, 0), cv::Point2d(w - 1, 0), cv::Point2d(0, h - 1), cv::Point2d(w - 1, h - 1)}) {
        double u, v;
        if (!Project(inverse, corner.x, corner.y, &u, &v)) folds = true;
        lo_x = std::min(lo_x, u), hi_x = std::max(hi_x, u), lo_y = std::min(lo_y, v), hi_y = std::max(hi_y, v);
      }
      if (folds) continue;
      // Photo pixels per image0 pixel: 1 / z. The region must fit: z >= its size / the photo's.
      const double z_min = std::max((hi_x - lo_x + 1) / photo.cols, (hi_y - lo_y + 1) / photo.rows);
      if (z_min > 4) continue;  // A footprint far larger than the photo at any sensible zoom.
      // Up to the zoom at which neither image is upsampled from the photo (image1 sees the
      // photo at z * scale), when the photo is large enough for that.
      const double z_max = std::max(z_min, 0.9 * std::min(1.0, 1.0 / g.scale));
      z = LogUniform(rng, z_min, z_max);
      std::uniform_real_distribution<double> u01(0, 1);
      // Photo position of image0's (lo_x, lo_y), so that the whole region lies inside the photo.
      x0 = u01(rng) * std::max(0.0, photo.cols - (hi_x - lo_x + 1) / z) - lo_x / z;
      y0 = u01(rng) * std::max(0.0, photo.rows - (hi_y - lo_y + 1) / z) - lo_y / z;
      placed = true;
    }
    if (!placed) throw std::runtime_error(photo_paths[photo_index] + ": no pair fits this photo at " +
                                          std::to_string(w) + "x" + std::to_string(h));
    // image0 pixel (x, y) -> photo pixel (x / z + x0, y / z + y0).
    const cv::Matx33d to_photo(1 / z, 0, x0, 0, 1 / z, y0, 0, 0, 1);
    GeneratedHomographyPair p;
    char stem[32];
    std::snprintf(stem, sizeof(stem), "pair_%03d", i);
    p.name0 = std::string(stem) + "_0.png";
    p.name1 = std::string(stem) + "_1.png";
    p.source = SourceName(photo_paths[photo_index]);
    p.scale = g.scale, p.rotation_deg = g.rotation_deg, p.tilt = g.tilt, p.perspective = g.perspective;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) p.H[static_cast<size_t>(3 * r + c)] = g.H(r, c) / g.H(2, 2);
    }
    const cv::Mat image0 = WarpSupersampled(photo, to_photo, w, h, o.supersampling);
    const cv::Mat image1 = WarpSupersampled(photo, to_photo * g.H.inv(), w, h, o.supersampling);
    WriteGrayPng(image0, (fs::path(output_dir) / p.name0).string());
    WriteGrayPng(Photometry(image1, o, &p, rng), (fs::path(output_dir) / p.name1).string());
    pairs.push_back(p);
  }
  const fs::path list = fs::path(output_dir) / kGeneratedHomographiesFile;
  const fs::path tmp = list.string() + ".tmp";
  {
    std::ofstream out(tmp);
    out << "# cgmatch generated homographies: " << o.num_pairs << " pairs, " << w << "x" << h << ", seed " << o.seed
        << "\n# scale " << o.min_scale << "-" << o.max_scale << ", rotation " << o.max_rotation_deg << " deg, tilt "
        << o.max_tilt << ", perspective " << o.max_perspective << ", translation " << o.max_translation
        << ", overlap >= " << o.min_overlap << "; gain " << o.max_gain << ", gamma " << o.max_gamma << ", shading "
        << o.max_shading << ", blur " << o.max_blur_sigma << ", noise " << o.max_noise_std
        << "\n# name0 name1 H (9 values, row-major: image0 pixel -> image1 pixel, 0-based centres) source scale "
           "rotation_deg tilt perspective gain gamma shading blur_sigma noise_std\n";
    char buffer[64];
    for (const GeneratedHomographyPair& p : pairs) {
      out << p.name0 << ' ' << p.name1;
      for (double v : p.H) std::snprintf(buffer, sizeof(buffer), " %.17g", v), out << buffer;
      out << ' ' << p.source;
      for (double v : {p.scale, p.rotation_deg, p.tilt, p.perspective, p.gain, p.gamma, p.shading, p.blur_sigma,
                       p.noise_std}) {
        std::snprintf(buffer, sizeof(buffer), " %.6g", v), out << buffer;
      }
      out << '\n';
    }
    if (!out.flush()) throw std::runtime_error(tmp.string() + ": cannot write");
  }
  fs::rename(tmp, list);
  return pairs;
}

namespace {

double ParseNumber(const std::string& token, const std::string& where) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(token, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != token.size() || !std::isfinite(v)) throw std::runtime_error(where + ": '" + token + "' is not a number");
  return v;
}

void CheckImageName(const std::string& name, const std::string& where) {
  // Names stay inside the dataset folder.
  if (name.find('/') != std::string::npos || name.find('\\') != std::string::npos || name == "." || name == "..") {
    throw std::runtime_error(where + ": image name '" + name + "' must be a file name inside the folder");
  }
}

}  // namespace

std::vector<GeneratedHomographyPair> ReadGeneratedHomographies(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::vector<GeneratedHomographyPair> pairs;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::string where = path + ":" + std::to_string(number);
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    // A field that begins with '#' starts a comment (the project's text formats, formats.md).
    for (std::string t; fields >> t && t[0] != '#';) tokens.push_back(t);
    if (tokens.empty()) continue;
    if (tokens.size() != 21) {
      throw std::runtime_error(where + ": expected 21 fields (name0 name1, 9 values of H, source, 9 parameters), got " +
                               std::to_string(tokens.size()));
    }
    GeneratedHomographyPair p;
    p.name0 = tokens[0], p.name1 = tokens[1];
    CheckImageName(p.name0, where);
    CheckImageName(p.name1, where);
    for (size_t k = 0; k < 9; ++k) p.H[k] = ParseNumber(tokens[2 + k], where);
    p.source = tokens[11];
    double* parameters[] = {&p.scale, &p.rotation_deg, &p.tilt, &p.perspective, &p.gain,
                            &p.gamma, &p.shading, &p.blur_sigma, &p.noise_std};
    for (size_t k = 0; k < 9; ++k) *parameters[k] = ParseNumber(tokens[12 + k], where);
    const Matrix3& H = p.H;
    const double det = H[0] * (H[4] * H[8] - H[5] * H[7]) - H[1] * (H[3] * H[8] - H[5] * H[6]) +
                       H[2] * (H[3] * H[7] - H[4] * H[6]);
    if (!(std::abs(det) > 1e-12)) throw std::runtime_error(where + ": H is singular");
    pairs.push_back(p);
  }
  if (pairs.empty()) throw std::runtime_error(path + ": no pairs");
  return pairs;
}

}  // namespace cgmatch
