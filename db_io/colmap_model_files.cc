#include "db_io/colmap_model_files.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

namespace cgmatch {
namespace {

namespace fs = std::filesystem;

// What the three files say, as far as the cross-file checks need it.
struct ModelContents {
  std::map<uint32_t, Camera> cameras;
  struct Image {
    uint32_t camera_id = 0;
    std::vector<uint64_t> point3D_ids;  // kNoPoint where the 2D point has none.
  };
  std::map<uint32_t, Image> images;
  std::unordered_map<uint64_t, std::vector<std::pair<uint32_t, uint32_t>>> tracks;
};

constexpr uint64_t kNoPoint = std::numeric_limits<uint64_t>::max();  // COLMAP's kInvalidPoint3DId.

std::string ReadFileBytes(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw ModelFileError(path.string() + ": cannot open");
  std::ostringstream bytes;
  bytes << file.rdbuf();
  if (file.bad()) throw ModelFileError(path.string() + ": read error");
  return bytes.str();
}

void CheckCamera(const Camera& camera, const std::string& where) {
  try {
    CheckCameraIntrinsics(camera);
  } catch (const std::invalid_argument& e) {
    throw ModelFileError(where + ": camera " + std::to_string(camera.camera_id) + ": " + e.what());
  }
}

void CheckPose(const double q[4], const double t[3], const std::string& where) {
  double norm = 0;
  for (int k = 0; k < 4; ++k) {
    if (!std::isfinite(q[k])) throw ModelFileError(where + ": quaternion is not finite");
    norm += q[k] * q[k];
  }
  if (!(norm > 1e-12)) throw ModelFileError(where + ": zero quaternion");
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(t[k])) throw ModelFileError(where + ": translation is not finite");
  }
}

// The checks that span files: image -> camera, image point -> 3D point, and every track
// element -> an image point that names the same 3D point (COLMAP's reader links them
// with at() and CHECKs).
void CheckReferences(const ModelContents& model, const std::string& source, ModelFileSummary* summary) {
  for (const auto& [image_id, image] : model.images) {
    if (!model.cameras.count(image.camera_id)) {
      throw ModelFileError(source + ": image " + std::to_string(image_id) + " refers to camera " +
                           std::to_string(image.camera_id) + ", which cameras does not hold");
    }
    for (size_t k = 0; k < image.point3D_ids.size(); ++k) {
      const uint64_t id = image.point3D_ids[k];
      if (id != kNoPoint && !model.tracks.count(id)) {
        throw ModelFileError(source + ": image " + std::to_string(image_id) + ", point " + std::to_string(k) +
                             " refers to 3D point " + std::to_string(id) + ", which points3D does not hold");
      }
    }
  }
  // (image, point index) -> 3D point, from the tracks, for the check the other way round.
  std::map<std::pair<uint32_t, uint32_t>, uint64_t> observed;
  for (const auto& [point_id, track] : model.tracks) {
    for (const auto& [image_id, idx] : track) {
      observed[{image_id, idx}] = point_id;
      const auto image = model.images.find(image_id);
      if (image == model.images.end()) {
        throw ModelFileError(source + ": 3D point " + std::to_string(point_id) + " is seen in image " +
                             std::to_string(image_id) + ", which images does not hold");
      }
      if (idx >= image->second.point3D_ids.size() || image->second.point3D_ids[idx] != point_id) {
        throw ModelFileError(source + ": 3D point " + std::to_string(point_id) + " is seen at point " +
                             std::to_string(idx) + " of image " + std::to_string(image_id) +
                             ", which does not refer back to it");
      }
      ++summary->num_observations;
    }
  }
  for (const auto& [image_id, image] : model.images) {
    for (size_t k = 0; k < image.point3D_ids.size(); ++k) {
      if (image.point3D_ids[k] == kNoPoint) continue;
      const auto it = observed.find({image_id, static_cast<uint32_t>(k)});
      if (it == observed.end() || it->second != image.point3D_ids[k]) {
        throw ModelFileError(source + ": image " + std::to_string(image_id) + ", point " + std::to_string(k) +
                             " refers to 3D point " + std::to_string(image.point3D_ids[k]) +
                             ", whose track does not list it");
      }
    }
  }
  summary->num_cameras = model.cameras.size();
  summary->num_images = model.images.size();
  summary->num_points3D = model.tracks.size();
}

// ---- Text format ----------------------------------------------------------------------

// The lines COLMAP's text reader looks at: '#' lines are comments; fields are separated by
// single spaces after trimming (COLMAP splits on ' ', so a tab is part of a field).
class TextLines {
 public:
  TextLines(const std::string& text, std::string name) : in_(text), name_(std::move(name)) {}

  // The next record line. A header line skips blank and comment lines as COLMAP does; an
  // image's POINTS2D line is whatever line follows (it may be empty; COLMAP does not skip
  // comments there either).
  enum class Kind { kHeader, kFollowing };
  bool Next(Kind kind) {
    std::string line;
    while (std::getline(in_, line)) {
      ++number_;
      if (line.find('\0') != std::string::npos) Fail("binary data in a text model file");
      const auto first = line.find_first_not_of(" \r\t\n\v\f");
      line = first == std::string::npos ? std::string()
                                        : line.substr(first, line.find_last_not_of(" \r\t\n\v\f") - first + 1);
      if (kind == Kind::kHeader && (line.empty() || line[0] == '#')) continue;
      fields_.clear();
      if (line.empty()) return true;
      std::istringstream s(line);
      for (std::string f; std::getline(s, f, ' ');) {
        // COLMAP splits on single spaces and parses every piece: two spaces in a row make
        // an empty field that its std::stold rejects.
        if (f.empty()) Fail("two spaces in a row (COLMAP's text format separates fields by one space)");
        fields_.push_back(f);
      }
      return true;
    }
    return false;
  }

  const std::vector<std::string>& fields() const { return fields_; }
  std::string Where() const { return name_ + ":" + std::to_string(number_); }
  [[noreturn]] void Fail(const std::string& why) const { throw ModelFileError(Where() + ": " + why); }

  double Number(size_t i, const char* what) const {
    const std::string& f = fields_.at(i);
    char* end = nullptr;
    const double v = std::strtod(f.c_str(), &end);
    if (end == f.c_str() || *end != '\0' || !std::isfinite(v)) Fail(std::string(what) + " '" + f + "' is not a finite number");
    return v;
  }

  // An integer in [lo, hi]; COLMAP reads ids with std::stoul/stoll.
  int64_t Integer(size_t i, const char* what, int64_t lo, int64_t hi) const {
    const std::string& f = fields_.at(i);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(f.c_str(), &end, 10);
    if (end == f.c_str() || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
      Fail(std::string(what) + " '" + f + "' is not an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    return v;
  }

 private:
  std::istringstream in_;
  std::string name_;
  int number_ = 0;
  std::vector<std::string> fields_;
};

constexpr int64_t kMaxId32 = std::numeric_limits<uint32_t>::max() - 1;  // max() is COLMAP's invalid id.

void ParseCamerasText(const std::string& text, const std::string& name, ModelContents* model) {
  TextLines lines(text, name);
  while (lines.Next(TextLines::Kind::kHeader)) {
    const auto& f = lines.fields();
    if (f.size() < 4) lines.Fail("expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]', found " + std::to_string(f.size()) + " fields");
    Camera camera;
    camera.camera_id = static_cast<uint32_t>(lines.Integer(0, "camera id", 1, kMaxId32));
    try {
      camera.model_id = CameraModelByName(f[1]).id;
    } catch (const std::invalid_argument& e) {
      lines.Fail(e.what());
    }
    camera.width = static_cast<uint64_t>(lines.Integer(2, "width", 1, 1 << 20));
    camera.height = static_cast<uint64_t>(lines.Integer(3, "height", 1, 1 << 20));
    for (size_t k = 4; k < f.size(); ++k) camera.params.push_back(lines.Number(k, "parameter"));
    CheckCamera(camera, lines.Where());
    if (!model->cameras.emplace(camera.camera_id, camera).second) {
      lines.Fail("camera " + std::to_string(camera.camera_id) + " given twice");
    }
  }
}

void ParseImagesText(const std::string& text, const std::string& name, ModelContents* model) {
  TextLines lines(text, name);
  std::set<std::string> names;
  while (lines.Next(TextLines::Kind::kHeader)) {
    const auto& f = lines.fields();
    if (f.size() != 10) {
      lines.Fail("expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', found " + std::to_string(f.size()) + " fields");
    }
    const auto image_id = static_cast<uint32_t>(lines.Integer(0, "image id", 1, kMaxId32));
    double q[4], t[3];
    for (int k = 0; k < 4; ++k) q[k] = lines.Number(1 + k, "quaternion component");
    for (int k = 0; k < 3; ++k) t[k] = lines.Number(5 + k, "translation component");
    CheckPose(q, t, lines.Where());
    ModelContents::Image image;
    image.camera_id = static_cast<uint32_t>(lines.Integer(8, "camera id", 1, kMaxId32));
    if (!names.insert(f[9]).second) lines.Fail("image name '" + f[9] + "' given twice");
    if (!lines.Next(TextLines::Kind::kFollowing)) lines.Fail("image " + std::to_string(image_id) + " has no POINTS2D line");
    const auto& p = lines.fields();
    if (p.size() % 3 != 0) lines.Fail("expected (X, Y, POINT3D_ID) triples, found " + std::to_string(p.size()) + " fields");
    for (size_t k = 0; k < p.size(); k += 3) {
      lines.Number(k, "x");
      lines.Number(k + 1, "y");
      const int64_t id = lines.Integer(k + 2, "3D point id", -1, std::numeric_limits<int64_t>::max());
      image.point3D_ids.push_back(id < 0 ? kNoPoint : static_cast<uint64_t>(id));
    }
    if (!model->images.emplace(image_id, std::move(image)).second) {
      lines.Fail("image " + std::to_string(image_id) + " given twice");
    }
  }
}

void ParsePointsText(const std::string& text, const std::string& name, ModelContents* model) {
  TextLines lines(text, name);
  while (lines.Next(TextLines::Kind::kHeader)) {
    const auto& f = lines.fields();
    if (f.size() < 8 || (f.size() - 8) % 2 != 0) {
      lines.Fail("expected 'POINT3D_ID X Y Z R G B ERROR TRACK[]' with (IMAGE_ID, POINT2D_IDX) pairs, found " +
                 std::to_string(f.size()) + " fields");
    }
    const auto id = static_cast<uint64_t>(lines.Integer(0, "3D point id", 1, std::numeric_limits<int64_t>::max()));
    for (int k = 1; k <= 3; ++k) lines.Number(static_cast<size_t>(k), "coordinate");
    for (int k = 4; k <= 6; ++k) lines.Integer(static_cast<size_t>(k), "colour", 0, 255);
    lines.Number(7, "error");
    std::vector<std::pair<uint32_t, uint32_t>> track;
    for (size_t k = 8; k < f.size(); k += 2) {
      track.push_back({static_cast<uint32_t>(lines.Integer(k, "image id", 1, kMaxId32)),
                       static_cast<uint32_t>(lines.Integer(k + 1, "point index", 0, kMaxId32))});
    }
    if (!model->tracks.emplace(id, std::move(track)).second) lines.Fail("3D point " + std::to_string(id) + " given twice");
  }
}

// ---- Binary format --------------------------------------------------------------------

class BinaryReader {
 public:
  BinaryReader(const std::string& bytes, std::string name) : bytes_(bytes), name_(std::move(name)) {}

  template <typename T>
  T Read(const char* what) {
    T value;
    if (bytes_.size() - pos_ < sizeof(T)) Truncated(what);
    std::memcpy(&value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }

  double Finite(const char* what) {
    const double v = Read<double>(what);
    if (!std::isfinite(v)) Fail(std::string(what) + " is not a finite number");
    return v;
  }

  // A count whose records take at least `record_bytes` each: bounded by what remains, so
  // that a corrupt count cannot allocate without bound.
  uint64_t Count(const char* what, size_t record_bytes) {
    const auto n = Read<uint64_t>(what);
    if (record_bytes && n > (bytes_.size() - pos_) / record_bytes) {
      Fail(std::string(what) + " " + std::to_string(n) + " needs more bytes than the file holds (truncated or corrupt)");
    }
    return n;
  }

  std::string NulTerminated(const char* what) {
    const auto end = bytes_.find('\0', pos_);
    if (end == std::string::npos) Truncated(what);
    std::string s = bytes_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return s;
  }

  void ExpectEnd() const {
    if (pos_ != bytes_.size()) Fail(std::to_string(bytes_.size() - pos_) + " bytes after the last record (corrupt)");
  }

  [[noreturn]] void Fail(const std::string& why) const {
    throw ModelFileError(name_ + ": at byte " + std::to_string(pos_) + ": " + why);
  }

 private:
  [[noreturn]] void Truncated(const char* what) const { Fail(std::string("file ends inside ") + what + " (truncated)"); }

  const std::string& bytes_;
  std::string name_;
  size_t pos_ = 0;
};

void ParseCamerasBinary(const std::string& bytes, const std::string& name, ModelContents* model) {
  BinaryReader in(bytes, name);
  const uint64_t n = in.Count("number of cameras", 4 + 4 + 8 + 8);
  for (uint64_t i = 0; i < n; ++i) {
    Camera camera;
    camera.camera_id = in.Read<uint32_t>("camera id");
    const int32_t model_id = in.Read<int32_t>("camera model id");
    try {
      camera.model_id = CameraModelById(model_id).id;
    } catch (const std::invalid_argument& e) {
      in.Fail("camera " + std::to_string(camera.camera_id) + ": " + e.what());
    }
    camera.width = in.Read<uint64_t>("width");
    camera.height = in.Read<uint64_t>("height");
    if (camera.width > (1u << 20) || camera.height > (1u << 20)) in.Fail("image size over 2^20 px (corrupt)");
    for (int k = 0; k < CameraModelById(model_id).num_params; ++k) camera.params.push_back(in.Read<double>("camera parameters"));
    CheckCamera(camera, name);
    if (!model->cameras.emplace(camera.camera_id, camera).second) {
      in.Fail("camera " + std::to_string(camera.camera_id) + " given twice");
    }
  }
  in.ExpectEnd();
}

void ParseImagesBinary(const std::string& bytes, const std::string& name, ModelContents* model) {
  BinaryReader in(bytes, name);
  const uint64_t n = in.Count("number of images", 4 + 7 * 8 + 4 + 1 + 8);
  std::set<std::string> names;
  for (uint64_t i = 0; i < n; ++i) {
    const auto image_id = in.Read<uint32_t>("image id");
    double q[4], t[3];
    for (double& v : q) v = in.Read<double>("quaternion");
    for (double& v : t) v = in.Read<double>("translation");
    CheckPose(q, t, name + ": image " + std::to_string(image_id));
    ModelContents::Image image;
    image.camera_id = in.Read<uint32_t>("camera id");
    const std::string image_name = in.NulTerminated("image name");
    if (image_name.empty()) in.Fail("image " + std::to_string(image_id) + " has an empty name");
    if (!names.insert(image_name).second) in.Fail("image name '" + image_name + "' given twice");
    const uint64_t num_points = in.Count("number of 2D points", 8 + 8 + 8);
    image.point3D_ids.reserve(num_points);
    for (uint64_t k = 0; k < num_points; ++k) {
      in.Finite("2D point x");
      in.Finite("2D point y");
      image.point3D_ids.push_back(in.Read<uint64_t>("3D point id"));
    }
    if (!model->images.emplace(image_id, std::move(image)).second) {
      in.Fail("image " + std::to_string(image_id) + " given twice");
    }
  }
  in.ExpectEnd();
}

void ParsePointsBinary(const std::string& bytes, const std::string& name, ModelContents* model) {
  BinaryReader in(bytes, name);
  const uint64_t n = in.Count("number of 3D points", 8 + 3 * 8 + 3 + 8 + 8);
  for (uint64_t i = 0; i < n; ++i) {
    const auto id = in.Read<uint64_t>("3D point id");
    if (id == kNoPoint) in.Fail("3D point with the invalid id");
    for (int k = 0; k < 3; ++k) in.Finite("3D point coordinate");
    for (int k = 0; k < 3; ++k) in.Read<uint8_t>("colour");
    in.Read<double>("error");
    const uint64_t length = in.Count("track length", 4 + 4);
    std::vector<std::pair<uint32_t, uint32_t>> track;
    track.reserve(length);
    for (uint64_t k = 0; k < length; ++k) {
      const auto image_id = in.Read<uint32_t>("track image id");
      track.push_back({image_id, in.Read<uint32_t>("track point index")});
    }
    if (!model->tracks.emplace(id, std::move(track)).second) in.Fail("3D point " + std::to_string(id) + " given twice");
  }
  in.ExpectEnd();
}

}  // namespace

ModelFileSummary CheckColmapModelText(const std::string& cameras, const std::string& images,
                                      const std::string& points3D, const std::string& source) {
  ModelContents model;
  ParseCamerasText(cameras, (fs::path(source) / "cameras.txt").string(), &model);
  ParseImagesText(images, (fs::path(source) / "images.txt").string(), &model);
  ParsePointsText(points3D, (fs::path(source) / "points3D.txt").string(), &model);
  ModelFileSummary summary;
  CheckReferences(model, source, &summary);
  return summary;
}

ModelFileSummary CheckColmapModelBinary(const std::string& cameras, const std::string& images,
                                        const std::string& points3D, const std::string& source) {
  ModelContents model;
  ParseCamerasBinary(cameras, (fs::path(source) / "cameras.bin").string(), &model);
  ParseImagesBinary(images, (fs::path(source) / "images.bin").string(), &model);
  ParsePointsBinary(points3D, (fs::path(source) / "points3D.bin").string(), &model);
  ModelFileSummary summary;
  summary.binary = true;
  CheckReferences(model, source, &summary);
  return summary;
}

ModelFileSummary CheckColmapModelFiles(const std::string& model_path) {
  const fs::path root(model_path);
  if (!fs::is_directory(root)) throw ModelFileError(model_path + ": model folder does not exist");
  auto all = [&](const char* ext) {
    for (const char* part : {"cameras", "images", "points3D"}) {
      if (!fs::is_regular_file(root / (std::string(part) + ext))) return false;
    }
    return true;
  };
  // COLMAP's Reconstruction::Read: binary when all three .bin files exist, else text.
  if (all(".bin")) {
    return CheckColmapModelBinary(ReadFileBytes(root / "cameras.bin"), ReadFileBytes(root / "images.bin"),
                                  ReadFileBytes(root / "points3D.bin"), model_path);
  }
  if (all(".txt")) {
    return CheckColmapModelText(ReadFileBytes(root / "cameras.txt"), ReadFileBytes(root / "images.txt"),
                                ReadFileBytes(root / "points3D.txt"), model_path);
  }
  for (const char* part : {"cameras", "images", "points3D"}) {
    if (!fs::exists(root / (std::string(part) + ".bin")) && !fs::exists(root / (std::string(part) + ".txt"))) {
      throw ModelFileError(model_path + ": no " + part + ".bin or " + part + ".txt");
    }
  }
  throw ModelFileError(model_path + ": holds neither all three .bin nor all three .txt model files");
}

}  // namespace cgmatch
