#include "db_io/hloc_files.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <hdf5.h>
#include <unistd.h>

#include "db_io/atomic_file.h"

#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

namespace cgmatch {

// Owns an HDF5 file handle and reports errors with the file and object names instead of
// HDF5's own stack dumps. Written files are built anew under a temporary name and renamed
// over the final one by Commit(), after HDF5
// has flushed and closed them without error: a full disk or a kill never leaves a half
// HDF5 file under the final name.
class Hdf5File {
 public:
  Hdf5File(const std::string& path, bool write) : path_(path) {
    // HDF5's exit handler closes the files it still holds, and segfaults on one whose
    // close failed (a full disk). Every file here is closed by its owner, so it has
    // nothing to do; this is the first HDF5 call of the process, as H5dont_atexit needs.
    static const bool no_exit_handler = (H5dont_atexit(), true);
    (void)no_exit_handler;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    if (!write) {
      if (!std::filesystem::is_regular_file(path)) throw std::runtime_error(path + ": no such HDF5 file");
      id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      if (id_ < 0) throw std::runtime_error(path + ": cannot open as an HDF5 file");
      return;
    }
    // HDF5 needs a seekable file: a device, a FIFO or "-" gets the finished file copied
    // into it (Publish); a symlink's target is replaced, the link stays.
    const OutputTarget target = ResolveOutputTarget(path);
    if (target.kind == OutputTarget::Kind::kReplace) {
      final_path_ = target.path;
      RemoveStaleTemporaries(final_path_);
      temporary_ = TemporaryPathFor(final_path_);
    } else {
      temporary_ = (std::filesystem::temp_directory_path() /
                    ("cgmatch-" + std::filesystem::path(path).filename().string() + ".h5.tmp-" + std::to_string(getpid())))
                       .string();
    }
    std::error_code error;
    std::filesystem::remove(temporary_, error);
    id_ = H5Fcreate(temporary_.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);
    if (id_ < 0) {
      std::filesystem::remove(temporary_, error);
      throw std::runtime_error(path + ": cannot open as an HDF5 file for writing");
    }
  }
  ~Hdf5File() {
    if (id_ >= 0) H5Fclose(id_);
    if (!temporary_.empty()) {
      std::error_code ignored;
      std::filesystem::remove(temporary_, ignored);
    }
  }

  // Flushes and closes the temporary file, checked, and syncs it to the disk.
  void Finish() {
    if (temporary_.empty() || id_ < 0) return;
    const bool flushed = H5Fflush(id_, H5F_SCOPE_GLOBAL) >= 0;
    const bool closed = H5Fclose(id_) >= 0;
    id_ = -1;
    const int fd = ::open(temporary_.c_str(), O_RDONLY);
    const bool synced = fd >= 0 && ::fsync(fd) == 0;
    if (fd >= 0) ::close(fd);
    if (!flushed || !closed || !synced) {
      throw std::runtime_error(path_ + ": write error (disk full?); the file was not written");
    }
  }
  // Moves the finished file over the final name.
  void Publish() {
    if (temporary_.empty()) return;
    Finish();
    if (final_path_.empty()) {
      CopyIntoStream();
    } else {
      RenameOver(temporary_, final_path_);
    }
    temporary_.clear();
  }

  // True when every component of the '/'-separated object path exists.
  bool Exists(const std::string& object) const {
    size_t pos = 0;
    while (true) {
      pos = object.find('/', pos + 1);
      const std::string prefix = object.substr(0, pos);
      if (H5Lexists(id_, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
      if (pos == std::string::npos) return true;
    }
  }

  template <typename T>
  void WriteDataset(const std::string& object, const std::vector<T>& values, hsize_t cols,
                    hid_t mem_type, hid_t file_type) {
    if (temporary_.empty() || id_ < 0) throw std::logic_error(path_ + ": not open for writing");
    if (Exists(object) && H5Ldelete(id_, object.c_str(), H5P_DEFAULT) < 0) {
      throw std::runtime_error(path_ + ": cannot replace dataset " + object);
    }
    const hsize_t rows = cols ? values.size() / cols : values.size();
    const hsize_t dims[2] = {rows, cols};
    const hid_t space = H5Screate_simple(cols ? 2 : 1, dims, nullptr);
    const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    herr_t status = space >= 0 && lcpl >= 0 ? H5Pset_create_intermediate_group(lcpl, 1) : -1;
    const hid_t dset =
        status >= 0 ? H5Dcreate2(id_, object.c_str(), file_type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT) : -1;
    // An empty dataset has nothing to write (and an empty vector's data() may be null).
    status = dset < 0 ? -1 : values.empty() ? 0 : H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    if (dset >= 0 && H5Dclose(dset) < 0) status = -1;
    if (lcpl >= 0) H5Pclose(lcpl);
    if (space >= 0) H5Sclose(space);
    if (status < 0) throw std::runtime_error(path_ + ": cannot write dataset " + object + " (disk full?)");
  }

  // Reads a dataset of `cols` columns (0: one-dimensional); nullopt when absent.
  template <typename T>
  std::optional<std::vector<T>> ReadDataset(const std::string& object, hsize_t cols, hid_t mem_type) const {
    if (!Exists(object)) return std::nullopt;
    const hid_t dset = H5Dopen2(id_, object.c_str(), H5P_DEFAULT);
    if (dset < 0) throw std::runtime_error(path_ + ": " + object + " is not a dataset");
    const hid_t space = H5Dget_space(dset);
    const int rank = H5Sget_simple_extent_ndims(space);
    hsize_t dims[2] = {0, 0};
    const bool dims_ok = rank >= 1 && rank <= 2 && H5Sget_simple_extent_dims(space, dims, nullptr) == rank;
    // hloc writes an image without keypoints as shape (0,): an empty N x cols table too.
    const bool shape_ok = dims_ok && ((rank == (cols ? 2 : 1) && (!cols || dims[1] == cols)) ||
                                      (cols && rank == 1 && dims[0] == 0));
    H5Sclose(space);
    if (!shape_ok) {
      H5Dclose(dset);
      throw std::runtime_error(path_ + ": dataset " + object + " has an unexpected shape (expected " +
                               (cols ? "N x " + std::to_string(cols) : std::string("N")) + ")");
    }
    std::vector<T> values(static_cast<size_t>(dims[0] * (cols ? cols : 1)));
    const herr_t status =
        values.empty() ? 0 : H5Dread(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(dset);
    if (status < 0) throw std::runtime_error(path_ + ": cannot read dataset " + object);
    return values;
  }

  // The dimensions of a dataset (empty when it is absent).
  std::vector<hsize_t> Dims(const std::string& object) const {
    if (!Exists(object)) return {};
    const hid_t dset = H5Dopen2(id_, object.c_str(), H5P_DEFAULT);
    const hid_t space = dset >= 0 ? H5Dget_space(dset) : -1;
    const int rank = space >= 0 ? H5Sget_simple_extent_ndims(space) : -1;
    std::vector<hsize_t> dims(static_cast<size_t>(std::max(rank, 0)));
    const bool ok = rank >= 0 && H5Sget_simple_extent_dims(space, dims.data(), nullptr) == rank;
    if (space >= 0) H5Sclose(space);
    if (dset >= 0) H5Dclose(dset);
    if (!ok) throw std::runtime_error(path_ + ": " + object + " is not a dataset");
    return dims;
  }

  // A string attribute of the file's root group (cgmatch's own notes; hloc ignores them).
  void WriteRootAttribute(const std::string& name, const std::string& value) {
    if (temporary_.empty() || id_ < 0) throw std::logic_error(path_ + ": not open for writing");
    const hid_t type = H5Tcopy(H5T_C_S1);
    herr_t status = type >= 0 ? H5Tset_size(type, std::max<size_t>(value.size(), 1)) : -1;
    const hid_t space = H5Screate(H5S_SCALAR);
    if (status >= 0 && H5Aexists(id_, name.c_str()) > 0) status = H5Adelete(id_, name.c_str());
    const hid_t attr = status >= 0 ? H5Acreate2(id_, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT) : -1;
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    status = attr >= 0 ? H5Awrite(attr, type, padded.data()) : -1;
    if (attr >= 0) H5Aclose(attr);
    H5Sclose(space);
    if (type >= 0) H5Tclose(type);
    if (status < 0) throw std::runtime_error(path_ + ": cannot write attribute " + name);
  }
  // A string attribute of the root group; nullopt when absent or not a fixed-length string.
  std::optional<std::string> ReadRootAttribute(const std::string& name) const {
    if (H5Aexists(id_, name.c_str()) <= 0) return std::nullopt;
    const hid_t attr = H5Aopen(id_, name.c_str(), H5P_DEFAULT);
    const hid_t type = attr >= 0 ? H5Aget_type(attr) : -1;
    std::optional<std::string> value;
    if (type >= 0 && H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) == 0) {
      std::string buffer(H5Tget_size(type), '\0');
      if (H5Aread(attr, type, buffer.data()) >= 0) value = buffer.substr(0, buffer.find('\0'));
    }
    if (type >= 0) H5Tclose(type);
    if (attr >= 0) H5Aclose(attr);
    return value;
  }
  // The paths (without the leading '/') of every dataset named `leaf`.
  std::vector<std::string> DatasetsNamed(const std::string& leaf) const {
    struct Visit {
      std::string leaf;
      std::vector<std::string> found;
    } visit{leaf, {}};
    const auto callback = [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
      auto* v = static_cast<Visit*>(data);
      const std::string path(name);
      if (info->type == H5O_TYPE_DATASET &&
          (path == v->leaf || (path.size() > v->leaf.size() &&
                               path.compare(path.size() - v->leaf.size() - 1, std::string::npos, "/" + v->leaf) == 0))) {
        v->found.push_back(path);
      }
      return 0;
    };
    if (H5Ovisit2(id_, H5_INDEX_NAME, H5_ITER_INC, callback, &visit, H5O_INFO_BASIC) < 0) {
      throw std::runtime_error(path_ + ": cannot list its datasets");
    }
    return visit.found;
  }

  const std::string& path() const { return path_; }

 private:
  // The finished temporary into a target that is not a regular file, then removed.
  void CopyIntoStream() {
    const std::unique_ptr<std::FILE, int (*)(std::FILE*)> in(std::fopen(temporary_.c_str(), "rb"), std::fclose);
    if (!in) throw std::runtime_error(path_ + ": cannot read back the finished file " + temporary_);
    AtomicFile out(path_);
    std::vector<char> buffer(1 << 16);
    size_t n;
    while ((n = std::fread(buffer.data(), 1, buffer.size(), in.get())) > 0) out.Write(buffer.data(), n);
    out.Commit();
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }

  std::string path_;
  std::string final_path_;  // The regular file renamed over (a symlink's target); empty: streamed.
  std::string temporary_;   // Set while writing.
  hid_t id_ = -1;
};

namespace {

// IEEE half precision as h5py defines it (numpy float16).
hid_t Float16Type() {
  static const hid_t type = [] {
    const hid_t t = H5Tcopy(H5T_IEEE_F32LE);
    H5Tset_fields(t, 15, 10, 5, 0, 10);
    H5Tset_size(t, 2);
    H5Tset_ebias(t, 15);
    return t;
  }();
  return type;
}

// Round to nearest, ties to even, as NumPy's astype(np.float16) does (HDF5's own
// conversion does not promise that rounding).
uint16_t FloatToHalfBits(float value) {
  uint32_t f;
  std::memcpy(&f, &value, 4);
  const auto sign = static_cast<uint16_t>((f >> 16) & 0x8000u);
  const uint32_t magnitude = f & 0x7fffffffu;
  if (magnitude > 0x7f800000u) return sign | 0x7e00u;  // NaN
  if (magnitude >= 0x477ff000u) return sign | 0x7c00u;  // >= 65520 rounds to infinity
  if (magnitude < 0x38800000u) {                        // Below 2^-14: subnormal or zero.
    float scaled;
    std::memcpy(&scaled, &magnitude, 4);
    return sign | static_cast<uint16_t>(std::nearbyint(scaled * 16777216.0f));  // Exact scaling by 2^24.
  }
  uint32_t half = (magnitude >> 13) - (112u << 10);
  const uint32_t rest = magnitude & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (half & 1u))) ++half;
  return sign | static_cast<uint16_t>(half);
}

std::string Dashed(std::string name) {
  for (auto& c : name) {
    if (c == '/') c = '-';
  }
  return name;
}

}  // namespace

std::string HlocPairKey(const std::string& name0, const std::string& name1) {
  return Dashed(name0) + "/" + Dashed(name1);
}

HlocFeaturesFile::HlocFeaturesFile(const std::string& path, Mode mode)
    : file_(std::make_unique<Hdf5File>(path, mode == Mode::kWrite)) {}
HlocFeaturesFile::~HlocFeaturesFile() = default;

void HlocFeaturesFile::Write(const std::string& image_name, const HlocFeatures& features) {
  std::vector<float> xy;
  xy.reserve(features.keypoints.size() * 2);
  for (const auto& k : features.keypoints) {
    xy.push_back(k.x);
    xy.push_back(k.y);
  }
  if (features.keypoints.empty()) {
    // What hloc's match_dense writes for an image left without keypoints: `keypoints` of
    // shape (0,) and an empty float64 `score` (hloc's readers index f[name]["score"]).
    file_->WriteDataset(image_name + "/keypoints", xy, 0, H5T_NATIVE_FLOAT, H5T_IEEE_F32LE);
    file_->WriteDataset(image_name + "/score", std::vector<double>{}, 0, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE);
    return;
  }
  file_->WriteDataset(image_name + "/keypoints", xy, 2, H5T_NATIVE_FLOAT, H5T_IEEE_F32LE);
  if (!features.scores.empty()) {
    if (features.scores.size() != features.keypoints.size()) {
      throw std::invalid_argument(image_name + ": scores and keypoints differ in length");
    }
    // hloc's match_dense names it "score" (its extractors "scores"); both are read.
    // float64, as NumPy 1.x leaves hloc's sums.
    file_->WriteDataset(image_name + "/score", features.scores, 0, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE);
  }
}

void HlocFeaturesFile::Finish() { file_->Finish(); }
void HlocFeaturesFile::Publish() { file_->Publish(); }
void HlocFeaturesFile::Commit() { file_->Publish(); }

bool HlocFeaturesFile::Contains(const std::string& image_name) const {
  return file_->Exists(image_name + "/keypoints");
}

HlocFeatures HlocFeaturesFile::Read(const std::string& image_name) const {
  try {
    return ReadImage(image_name);
  } catch (const PairSourceError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw PairSourceError(e.what());  // Bad content of one image: skippable as its pairs are.
  }
}

HlocFeatures HlocFeaturesFile::ReadImage(const std::string& image_name) const {
  const auto xy = file_->ReadDataset<float>(image_name + "/keypoints", 2, H5T_NATIVE_FLOAT);
  if (!xy) throw PairSourceError(file_->path() + ": no keypoints for image '" + image_name + "'");
  HlocFeatures features;
  for (size_t i = 0; i + 1 < xy->size(); i += 2) features.keypoints.push_back({(*xy)[i], (*xy)[i + 1]});
  for (const char* dataset : {"/scores", "/score"}) {
    auto scores = file_->ReadDataset<double>(image_name + dataset, 0, H5T_NATIVE_DOUBLE);
    if (!scores) continue;
    if (scores->size() != features.keypoints.size()) {
      throw std::runtime_error(file_->path() + ": " + image_name + dataset + " has the wrong length");
    }
    features.scores = std::move(*scores);
    break;
  }
  return features;
}

HlocMatchesFile::HlocMatchesFile(const std::string& path, Mode mode)
    : file_(std::make_unique<Hdf5File>(path, mode == Mode::kWrite)) {}
HlocMatchesFile::~HlocMatchesFile() = default;

void HlocMatchesFile::Write(const std::string& name0, const std::string& name1, const HlocMatches& matches) {
  const std::string key = HlocPairKey(name0, name1);
  file_->WriteDataset(key + "/matches0", matches.matches0, 0, H5T_NATIVE_INT32, H5T_STD_I32LE);
  // A pair without matches gets empty scores too: hloc's get_matches reads both.
  if (!matches.scores0.empty() || matches.matches0.empty()) {
    std::vector<uint16_t> halves;
    halves.reserve(matches.scores0.size());
    for (float v : matches.scores0) halves.push_back(FloatToHalfBits(v));
    file_->WriteDataset(key + "/matching_scores0", halves, 0, Float16Type(), Float16Type());
  }
}

void HlocMatchesFile::Finish() { file_->Finish(); }
void HlocMatchesFile::Publish() { file_->Publish(); }
void HlocMatchesFile::Commit() { file_->Publish(); }

std::optional<HlocMatches> HlocMatchesFile::ReadKey(const std::string& key) const {
  auto m0 = file_->ReadDataset<int32_t>(key + "/matches0", 0, H5T_NATIVE_INT32);
  if (!m0) return std::nullopt;
  HlocMatches matches;
  matches.matches0 = std::move(*m0);
  if (auto s = file_->ReadDataset<float>(key + "/matching_scores0", 0, H5T_NATIVE_FLOAT)) {
    if (s->size() != matches.matches0.size()) {
      throw std::runtime_error(file_->path() + ": " + key + "/matching_scores0 has the wrong length");
    }
    matches.scores0 = std::move(*s);
  }
  return matches;
}

std::optional<std::vector<std::pair<uint32_t, uint32_t>>> HlocMatchesFile::ReadPairs(
    const std::string& name0, const std::string& name1, std::vector<float>* scores) const {
  const std::string old_forward = Dashed(name0) + "_" + Dashed(name1);
  const std::string old_reverse = Dashed(name1) + "_" + Dashed(name0);
  struct Candidate {
    std::string key;
    bool reversed;
  };
  for (const auto& c : {Candidate{HlocPairKey(name0, name1), false}, Candidate{HlocPairKey(name1, name0), true},
                        Candidate{old_forward, false}, Candidate{old_reverse, true}}) {
    const auto m = ReadKey(c.key);
    if (!m) continue;
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    if (scores) scores->clear();
    for (size_t i = 0; i < m->matches0.size(); ++i) {
      if (m->matches0[i] < 0) continue;
      const auto a = static_cast<uint32_t>(i), b = static_cast<uint32_t>(m->matches0[i]);
      pairs.push_back(c.reversed ? std::make_pair(b, a) : std::make_pair(a, b));
      if (scores) scores->push_back(m->scores0.empty() ? 1.0f : m->scores0[i]);
    }
    return pairs;
  }
  return std::nullopt;
}

ConfidenceMapsFile::ConfidenceMapsFile(const std::string& path, Mode mode)
    : file_(std::make_unique<Hdf5File>(path, mode == Mode::kWrite)) {}
ConfidenceMapsFile::~ConfidenceMapsFile() = default;

void ConfidenceMapsFile::Write(const std::string& name0, const std::string& name1, const PairConfidence& pair) {
  const std::string key = HlocPairKey(name0, name1);
  const auto write_map = [&](const ConfidenceGrid& map, const std::string& suffix) {
    if (map.width <= 0 || map.height <= 0 ||
        map.values.size() != static_cast<size_t>(map.width) * static_cast<size_t>(map.height)) {
      throw std::invalid_argument(key + ": confidence map " + suffix + " does not fill its " + std::to_string(map.width) +
                                  " x " + std::to_string(map.height) + " grid");
    }
    file_->WriteDataset(key + "/confidence" + suffix, map.values, static_cast<hsize_t>(map.width), H5T_NATIVE_FLOAT,
                        H5T_IEEE_F32LE);
    file_->WriteDataset(key + "/image_size" + suffix, std::vector<int32_t>{map.image_width, map.image_height}, 0,
                        H5T_NATIVE_INT32, H5T_STD_I32LE);
  };
  write_map(pair.map0, "0");
  write_map(pair.map1, "1");
  file_->WriteDataset(key + "/score", std::vector<double>{pair.score}, 0, H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE);
}

void ConfidenceMapsFile::Commit() { file_->Publish(); }

std::optional<PairConfidence> ConfidenceMapsFile::Read(const std::string& name0, const std::string& name1) const {
  const std::string key = HlocPairKey(name0, name1);
  if (!file_->Exists(key + "/score")) return std::nullopt;
  const auto read_map = [&](const std::string& suffix) {
    const std::string object = key + "/confidence" + suffix;
    ConfidenceGrid map;
    const auto size = file_->ReadDataset<int32_t>(key + "/image_size" + suffix, 0, H5T_NATIVE_INT32);
    if (!size || size->size() != 2) {
      throw std::runtime_error(file_->path() + ": " + key + "/image_size" + suffix + " is not 2 integers");
    }
    map.image_width = (*size)[0];
    map.image_height = (*size)[1];
    const std::vector<hsize_t> dims = file_->Dims(object);
    if (dims.size() != 2) throw std::runtime_error(file_->path() + ": " + object + " is not a 2-D dataset");
    map.values = *file_->ReadDataset<float>(object, dims[1], H5T_NATIVE_FLOAT);
    map.height = static_cast<int>(dims[0]);
    map.width = static_cast<int>(dims[1]);
    return map;
  };
  PairConfidence pair;
  pair.map0 = read_map("0");
  pair.map1 = read_map("1");
  pair.score = file_->ReadDataset<double>(key + "/score", 0, H5T_NATIVE_DOUBLE)->at(0);
  return pair;
}

HlocGlobalFeaturesFile::HlocGlobalFeaturesFile(const std::string& path, Mode mode)
    : file_(std::make_unique<Hdf5File>(path, mode == Mode::kWrite)) {}
HlocGlobalFeaturesFile::~HlocGlobalFeaturesFile() = default;

void HlocGlobalFeaturesFile::Write(const std::string& image_name, const std::vector<float>& descriptor) {
  if (descriptor.empty()) throw std::invalid_argument(image_name + ": an empty global descriptor");
  file_->WriteDataset(image_name + "/global_descriptor", descriptor, 0, H5T_NATIVE_FLOAT, H5T_IEEE_F32LE);
}

void HlocGlobalFeaturesFile::SetExtractor(const std::string& extractor) {
  file_->WriteRootAttribute("cgmatch_extractor", extractor);
}

void HlocGlobalFeaturesFile::Commit() { file_->Publish(); }

std::vector<std::string> HlocGlobalFeaturesFile::Names() const {
  std::vector<std::string> names;
  for (const auto& dataset : file_->DatasetsNamed("global_descriptor")) {
    const size_t slash = dataset.rfind('/');
    if (slash != std::string::npos) names.push_back(dataset.substr(0, slash));
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<float> HlocGlobalFeaturesFile::Read(const std::string& image_name) const {
  const std::string object = image_name + "/global_descriptor";
  const std::vector<hsize_t> dims = file_->Dims(object);
  if (dims.empty()) throw std::runtime_error(file_->path() + ": no global descriptor for image '" + image_name + "'");
  // hloc writes shape (D,); a (1, D) row is the same vector.
  if (dims.size() > 2 || (dims.size() == 2 && dims[0] != 1)) {
    throw std::runtime_error(file_->path() + ": " + object + " is not a vector");
  }
  const hsize_t cols = dims.size() == 2 ? dims[1] : 0;
  auto values = *file_->ReadDataset<float>(object, cols, H5T_NATIVE_FLOAT);  // float16 converts too.
  if (values.empty()) throw std::runtime_error(file_->path() + ": " + object + " is empty");
  return values;
}

std::optional<std::string> HlocGlobalFeaturesFile::Extractor() const { return file_->ReadRootAttribute("cgmatch_extractor"); }

}  // namespace cgmatch
