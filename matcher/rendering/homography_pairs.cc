#include "matcher/rendering/homography_pairs.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "matcher/gray_images.h"

namespace cgmatch {

void HomographyPairOptions::Check() const {
  if (width % 32 != 0 || height % 32 != 0 || width < 64 || height < 64) {
    throw std::invalid_argument("training size must be multiples of 32, at least 64");
  }
  if (!(min_scale > 0 && max_scale >= min_scale)) throw std::invalid_argument("bad scale range");
  // Beyond these the sampled map can fold the image over itself (perspective: the horizon
  // line enters the crop), and the warp-and-check-back ground truth would be empty.
  if (!(max_shear >= 0 && max_shear < 1)) throw std::invalid_argument("max_shear must be in [0, 1)");
  if (!(max_perspective >= 0 && max_perspective < 1)) throw std::invalid_argument("max_perspective must be in [0, 1)");
  if (!(max_translation >= 0 && max_translation <= 1)) throw std::invalid_argument("max_translation must be in [0, 1]");
  // A tilt of 8 is a view 83 deg off the plane's normal: past it the squeezed image is a smear.
  if (!(max_tilt >= 1 && max_tilt <= 8)) throw std::invalid_argument("max_tilt must be in [1, 8]");
  if (warp_supersampling < 1 || warp_supersampling > 4) throw std::invalid_argument("warp_supersampling must be in [1, 4]");
  if (!(indoor_fraction >= 0 && indoor_fraction <= 1)) throw std::invalid_argument("indoor_fraction must be in [0, 1]");
}

std::vector<std::string> ListPhotos(const std::string& folder) {
  if (!std::filesystem::is_directory(folder)) throw std::runtime_error(folder + ": not a directory");
  std::vector<std::string> paths;
  for (const auto& e : std::filesystem::recursive_directory_iterator(folder)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp" || ext == ".tif")) {
      paths.push_back(e.path().string());
    }
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

HomographyPairSampler::HomographyPairSampler(const std::vector<std::string>& photo_paths,
                                             const HomographyPairOptions& options, unsigned seed)
    : options_(options), seed_(seed) {
  options.Check();
  photos_ = ReadGrayPhotos(photo_paths);
  if (photos_.empty()) throw std::invalid_argument("no training photos");
}

cv::Matx33d HomographyPairSampler::RandomHomography(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u(-1, 1);
  const double w = options_.width, h = options_.height;
  const double angle = options_.max_rotation_deg * M_PI / 180 * u(rng);
  const double scale = std::exp(std::log(options_.min_scale) +
                                (u(rng) + 1) / 2 * (std::log(options_.max_scale) - std::log(options_.min_scale)));
  const double shear = options_.max_shear * u(rng);
  const cv::Matx33d centre(1, 0, w / 2, 0, 1, h / 2, 0, 0, 1), uncentre(1, 0, -w / 2, 0, 1, -h / 2, 0, 0, 1);
  const cv::Matx33d rotation(std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle), 0, 0, 0, 1);
  const cv::Matx33d affine(scale, scale * shear, 0, 0, scale, 0, 0, 0, 1);
  const double p = options_.max_perspective / std::max(w, h);
  const cv::Matx33d perspective(1, 0, 0, 0, 1, 0, p * u(rng), p * u(rng), 1);
  const cv::Matx33d translation(1, 0, options_.max_translation * w * u(rng), 0, 1, options_.max_translation * h * u(rng),
                                0, 0, 1);
  return translation * centre * perspective * rotation * RandomTilt(rng) * affine * uncentre;
}

cv::Matx33d HomographyPairSampler::RandomTilt(std::mt19937_64& rng) const {
  if (options_.max_tilt <= 1) return cv::Matx33d::eye();
  std::uniform_real_distribution<double> u01(0, 1);
  const double log_tilt = std::log(options_.max_tilt) * u01(rng);
  // Squeeze or stretch with equal odds: image0 and image1 then play both roles of graf's pair.
  const double factor = std::exp(u01(rng) < 0.5 ? -log_tilt : log_tilt);
  const double psi = M_PI * u01(rng), c = std::cos(psi), s = std::sin(psi);
  const cv::Matx33d turn(c, -s, 0, s, c, 0, 0, 0, 1);
  return turn * cv::Matx33d(1, 0, 0, 0, factor, 0, 0, 0, 1) * turn.t();
}

cv::Mat PhotometricAugment(const cv::Mat& image, const HomographyPairOptions& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  cv::Mat out = image.clone();
  const double gamma = std::exp(options.max_gamma * u(rng));
  cv::pow(cv::max(out, 0.0), gamma, out);
  out = out * (1 + options.max_contrast * u(rng)) + options.max_brightness * u(rng);
  const double sigma = options.max_blur_sigma * u01(rng);
  if (sigma > 0.3) cv::GaussianBlur(out, out, cv::Size(0, 0), sigma);
  cv::Mat noise(out.size(), CV_32F);
  cv::theRNG().state = rng();
  cv::randn(noise, 0, options.max_noise_std * u01(rng));
  out += noise;
  out = cv::min(cv::max(out, 0.0), 1.0);
  if (u01(rng) < options.jpeg_probability) {
    cv::Mat bytes;
    out.convertTo(bytes, CV_8U, 255);
    std::vector<uint8_t> buffer;
    cv::imencode(".jpg", bytes, buffer, {cv::IMWRITE_JPEG_QUALITY, 30 + static_cast<int>(60 * u01(rng))});
    cv::imdecode(buffer, cv::IMREAD_GRAYSCALE).convertTo(out, CV_32F, 1.0 / 255);
  }
  return out;
}

TrainingPair HomographyPairSampler::Sample(uint64_t index) const {
  std::mt19937_64 rng((static_cast<uint64_t>(seed_) << 32) ^ (index * 0x9E3779B97F4A7C15ull));
  const cv::Mat& photo = photos_[rng() % photos_.size()];
  const int w = options_.width, h = options_.height;
  // Resize the photo so the crop covers between 40 % and 100 % of its shorter side.
  std::uniform_real_distribution<double> u01(0, 1);
  const double fit = std::max(static_cast<double>(w) / photo.cols, static_cast<double>(h) / photo.rows);
  const double zoom = std::max(fit, fit / (0.4 + 0.6 * u01(rng)));
  cv::Mat scaled;
  cv::resize(photo, scaled, cv::Size(), zoom, zoom, zoom < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  const int ox = static_cast<int>(u01(rng) * std::max(0, scaled.cols - w));
  const int oy = static_cast<int>(u01(rng) * std::max(0, scaled.rows - h));
  // image0 is a crop of the scaled photo; image1 is the same photo seen through H.
  const cv::Matx33d to_photo(1, 0, ox, 0, 1, oy, 0, 0, 1);
  TrainingPair pair;
  pair.H = RandomHomography(rng);
  cv::Mat image0 = scaled(cv::Rect(ox, oy, w, h)).clone();
  const cv::Mat image1 = WarpSupersampled(scaled, to_photo * pair.H.inv(), w, h, options_.warp_supersampling);
  pair.image0 = PhotometricAugment(image0, options_, rng);
  pair.image1 = PhotometricAugment(image1, options_, rng);
  return pair;
}

}  // namespace cgmatch
