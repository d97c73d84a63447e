// The `cgmatch` Python module: the matcher, the database import and the hloc export with
// NumPy arrays in and out. Coordinates are hloc's (the centre of the first pixel at (0, 0)),
// so that keypoints go to hloc's files unchanged; the database keeps COLMAP's, and the
// half-pixel shift happens only in db_io/hloc_files.h. Errors are Python exceptions with
// the CLI's one-line messages (ValueError for bad arguments, RuntimeError for the rest).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <c10/util/Exception.h>

#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/hloc_export.h"
#include "db_io/hloc_files.h"
#include "db_io/match_import_job.h"
#include "db_io/points.h"
#include "localization/image_files.h"
#include "matcher/matcher.h"
#include "plugin/import_step.h"
#include "plugin/reconstruct.h"
#include "plugin/retrieval_step.h"
#include "plugin/refinement_evidence.h"
#include "plugin/weights_search.h"

namespace py = pybind11;

namespace cgmatch {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

// A grayscale image from a 2-D array: uint8 as it is, floating point in [0, 1] (hloc's and
// torch's convention) scaled to 0..255 and rounded.
GrayImage ToGrayImage(const py::array& array, const char* name) {
  if (array.ndim() != 2) {
    throw std::invalid_argument(std::string(name) + ": expected a 2-D grayscale array, got " +
                                std::to_string(array.ndim()) + " dimensions");
  }
  GrayImage image;
  image.height = static_cast<int>(array.shape(0));
  image.width = static_cast<int>(array.shape(1));
  if (image.width < 1 || image.height < 1) throw std::invalid_argument(std::string(name) + ": empty image");
  image.pixels.resize(static_cast<size_t>(image.width) * image.height);
  if (py::isinstance<py::array_t<uint8_t>>(array)) {
    const auto pixels = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>::ensure(array);
    std::copy(pixels.data(), pixels.data() + pixels.size(), image.pixels.begin());
    return image;
  }
  const auto values = FloatArray::ensure(array);
  if (!values) throw std::invalid_argument(std::string(name) + ": expected uint8 or floating-point pixels");
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    const float v = values.data()[i];
    if (!(v >= 0.0f && v <= 1.0f)) {
      throw std::invalid_argument(std::string(name) + ": floating-point pixels must lie in [0, 1]");
    }
    image.pixels[i] = static_cast<uint8_t>(std::lround(v * 255.0f));
  }
  return image;
}

FloatArray Points(const std::vector<Point2f>& points) {
  FloatArray out({static_cast<py::ssize_t>(points.size()), py::ssize_t{2}});
  auto view = out.mutable_unchecked<2>();
  for (size_t i = 0; i < points.size(); ++i) {
    view(i, 0) = ColmapToHloc(points[i].x);
    view(i, 1) = ColmapToHloc(points[i].y);
  }
  return out;
}

std::string ShippedWeights() {
  const std::string path = FindShippedWeights("cgmatch_tiny.safetensors");
  if (path.empty()) {
    std::string searched;
    for (const auto& folder : WeightsSearchPath()) searched += (searched.empty() ? "" : ", ") + folder;
    throw std::invalid_argument("cgmatch_tiny.safetensors is in none of " + searched +
                                ": pass weights=<file> (or weights='random'), or set CGMATCH_WEIGHTS_DIR");
  }
  return path;
}

class PyMatcher {
 public:
  explicit PyMatcher(const MatcherOptions& options) : matcher_(options) {}
  py::dict Match(const py::array& image0, const py::array& image1) const {
    const GrayImage a = ToGrayImage(image0, "image0"), b = ToGrayImage(image1, "image1");
    // The GIL stays held: one Matcher is not for concurrent calls (its stage timings).
    const MatchResult result = matcher_.Match(a, b);
    py::dict out;
    out["keypoints0"] = Points(result.keypoints0);
    out["keypoints1"] = Points(result.keypoints1);
    FloatArray scores(static_cast<py::ssize_t>(result.scores.size()));
    std::copy(result.scores.begin(), result.scores.end(), scores.mutable_data());
    out["scores"] = scores;
    out["rotation_deg"] = result.rotation_deg;
    out["relative_scale"] = result.relative_scale;
    out["scale_searched"] = result.scale_searched;
    return out;
  }
  std::string Describe() const { return matcher_.Describe(); }

 private:
  Matcher matcher_;
};

// Raw matches handed over from Python: {(name0, name1): (keypoints0, keypoints1, scores)}.
class ArrayMatchSource : public MatchSource {
 public:
  void Add(const std::string& name0, const std::string& name1, const FloatArray& k0, const FloatArray& k1,
           const FloatArray& scores) {
    const std::string pair = "pair '" + name0 + " " + name1 + "'";
    if (k0.ndim() != 2 || k0.shape(1) != 2 || k1.ndim() != 2 || k1.shape(1) != 2 || scores.ndim() != 1 ||
        k0.shape(0) != k1.shape(0) || k0.shape(0) != scores.shape(0)) {
      throw std::invalid_argument(pair + ": expected keypoints0 and keypoints1 of shape (N, 2) and scores of shape (N,)");
    }
    std::vector<RawMatch> raw(static_cast<size_t>(scores.shape(0)));
    for (size_t i = 0; i < raw.size(); ++i) {
      raw[i] = {k0.data()[2 * i], k0.data()[2 * i + 1], k1.data()[2 * i], k1.data()[2 * i + 1], scores.data()[i]};
    }
    if (!matches_.emplace(std::make_pair(name0, name1), std::move(raw)).second) {
      throw std::invalid_argument(pair + " is given twice");
    }
    pairs_.push_back({name0, name1});
  }
  std::vector<RawMatch> Load(const ImagePair& pair) override { return matches_.at({pair.name0, pair.name1}); }
  const std::vector<ImagePair>& pairs() const { return pairs_; }

 private:
  std::map<std::pair<std::string, std::string>, std::vector<RawMatch>> matches_;
  std::vector<ImagePair> pairs_;
};

py::dict PyImportMatches(const std::string& database_path, const py::dict& matches, const std::string& image_path,
                       double cell_size, double max_error, int max_keypoints, bool resume, bool overwrite,
                       bool skip_failed_pairs, const std::string& camera_model, bool skip_bad_images,
                       const std::string& preset, const std::string& quantization, bool refine_keypoints,
                       double refine_epipolar_px) {
  ArrayMatchSource source;
  for (const auto& item : matches) {
    const auto key = item.first.cast<std::pair<std::string, std::string>>();
    const auto value = item.second.cast<py::tuple>();
    if (value.size() != 3) {
      throw std::invalid_argument("pair '" + key.first + " " + key.second +
                                  "': expected (keypoints0, keypoints1, scores)");
    }
    const std::string pair = "pair '" + key.first + " " + key.second + "'";
    const char* names[3] = {"keypoints0", "keypoints1", "scores"};
    FloatArray arrays[3];
    for (int k = 0; k < 3; ++k) {
      arrays[k] = FloatArray::ensure(value[static_cast<size_t>(k)]);
      if (!arrays[k]) {
        PyErr_Clear();
        throw std::invalid_argument(pair + ": " + names[k] + " is not an array of numbers");
      }
    }
    source.Add(key.first, key.second, arrays[0], arrays[1], arrays[2]);
  }
  MatchImportOptions job;
  job.quantizer.rule = ParseQuantizationRule(quantization);
  job.quantizer.cell_size = preset.empty() ? cell_size : FindQuantizerPreset(preset).cell_size;
  job.quantizer.max_error = preset.empty() ? max_error : FindQuantizerPreset(preset).max_error;
  job.quantizer.max_keypoints = max_keypoints;
  job.resume = resume;
  job.overwrite = overwrite;
  job.skip_failed_pairs = skip_failed_pairs;
  job.refine_keypoints = refine_keypoints;
  job.refinement.evidence = RefinementEvidence(refine_epipolar_px);
  job.Check();
  ImportMatchesOptions options;  // The CLI's step (import-matches): the same database for the same matches.
  options.database_path = database_path;
  options.image_path = image_path;
  options.matches = &source;
  options.matches_pairs = source.pairs();
  options.job = job;
  options.images.camera_model = camera_model;
  options.images.skip_bad_images = skip_bad_images;
  options.images.Check();
  std::vector<std::string> warnings;
  StepCallbacks callbacks;
  callbacks.warn = [&](const std::string& w) { warnings.push_back(w); };
  py::gil_scoped_release release;
  const ImportMatchesResult result = ImportMatches(options, callbacks);
  const MatchImportStats& stats = result.stats;
  const std::vector<std::string>& skipped = result.skipped_images;
  py::gil_scoped_acquire acquire;
  py::dict out;
  out["num_pairs"] = stats.num_pairs;
  out["num_pairs_resumed"] = stats.num_pairs_resumed;
  out["num_pairs_failed"] = stats.num_pairs_failed;
  out["num_images_written"] = stats.num_images_written;
  out["num_matches_written"] = stats.num_matches_written;
  out["num_keypoints_refined"] = stats.refinement.num_keypoints_observed;
  out["skipped_images"] = skipped;
  out["warnings"] = warnings;
  return out;
}

py::dict ExportHlocFiles(const std::string& database_path, const std::string& output_path) {
  HlocExportResult r;
  {
    py::gil_scoped_release release;
    r = ExportHloc(database_path, output_path);
  }
  py::dict out;
  out["features_path"] = r.features_path;
  out["matches_path"] = r.matches_path;
  out["num_images"] = r.num_images;
  out["num_pairs"] = r.num_pairs;
  return out;
}

// hloc's pairs_from_retrieval with cgmatch's descriptors (RetrieveImagePairs): the pairs as
// (query, database image) tuples, best first, and the step's figures.
py::dict RetrievePairs(const std::string& image_path, const std::vector<std::string>& database_images,
                       const std::vector<std::string>& query_images, int num_matched, const std::string& descriptor,
                       const std::string& descriptors_path, const std::string& global_features,
                       const std::string& export_global_features, const std::string& weights) {
  RetrievalOptions options;  // The CLI's defaults unless given.
  options.image_path = image_path;
  options.database_images = database_images;
  options.query_images = query_images.empty() ? database_images : query_images;
  options.num_matched = num_matched;
  options.method = RetrievalMethodFromString(descriptor);
  options.descriptors_path = descriptors_path;
  options.global_features = global_features;
  options.export_global_features = export_global_features;
  options.matcher.weights = weights.empty() ? ShippedWeights() : weights;
  RetrievalResult r;
  {
    py::gil_scoped_release release;
    r = RetrieveImagePairs(options);
  }
  py::list pairs;
  for (const auto& p : r.pairs) pairs.append(py::make_tuple(p.name0, p.name1));
  py::dict out;
  out["pairs"] = pairs;
  out["extractor"] = r.extractor;
  out["dimension"] = r.dimension;
  out["num_computed"] = r.num_computed;
  out["num_reused"] = r.num_reused;
  out["descriptor_ms"] = r.descriptor_ms;
  out["search_ms"] = r.search_ms;
  return out;
}

py::dict ReconstructFolder(const std::string& image_path, const std::string& output_path, const std::string& pairs,
                           int keep_top_k, bool resume, const std::string& camera_model, const std::string& weights,
                           int min_num_inliers, bool refine_intrinsics, int num_threads, int retrieval_num_matched,
                           int auto_retrieval_above, bool refine_keypoints, const std::string& camera_mode,
                           const std::vector<int>& rotations, const std::string& rotation_choice) {
  ReconstructOptions options;  // The CLI's defaults unless given.
  options.image_path = image_path;
  options.output_path = output_path;
  options.pairs = pairs;
  options.keep_top_k = keep_top_k;
  options.retrieval_num_matched = retrieval_num_matched;
  options.auto_retrieval_above = auto_retrieval_above;
  options.refine_keypoints = refine_keypoints;
  options.resume = resume;
  options.images.camera_model = camera_model;
  options.images.camera_mode = CameraModeFromString(camera_mode);
  options.matcher.rotations = rotations;
  options.matcher.rotation_choice = RotationChoiceFromString(rotation_choice);
  options.matcher.weights = weights.empty() ? ShippedWeights() : weights;
  options.verification.min_num_inliers = min_num_inliers;
  options.mapper.refine_intrinsics = refine_intrinsics;
  options.mapper.num_threads = num_threads;
  ReconstructResult r;
  {
    py::gil_scoped_release release;
    r = Reconstruct(options);
  }
  py::list models, stages;
  for (size_t i = 0; i < r.models.size(); ++i) {
    py::dict m;
    m["path"] = r.model_paths[i];
    m["num_registered"] = r.models[i].num_registered;
    m["num_points"] = r.models[i].num_points;
    m["mean_track_length"] = r.models[i].mean_track_length;
    m["mean_reprojection_error"] = r.models[i].mean_reprojection_error;
    models.append(m);
  }
  for (const auto& stage : r.stages) {
    py::dict d;
    d["name"] = stage.name;
    d["seconds"] = stage.seconds;
    d["resumed"] = stage.resumed;
    stages.append(d);
  }
  py::dict out;
  out["num_images"] = r.num_images;
  out["pair_strategy"] = r.pair_strategy;
  out["num_pairs"] = r.num_pairs;
  out["num_pairs_matched"] = r.num_pairs_matched;
  out["num_pairs_verified"] = r.verification.num_verified;
  out["skipped_images"] = r.skipped_images;
  out["models"] = models;
  out["stages"] = stages;
  return out;
}

}  // namespace
}  // namespace cgmatch

PYBIND11_MODULE(cgmatch, m) {
  using namespace cgmatch;
  m.doc() = "cgmatch: semi-dense matching into COLMAP databases and hloc files";
  // libtorch's errors carry a C++ stack trace in what(); Python users get the message.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const c10::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what_without_backtrace());
    }
  });
  py::class_<PyMatcher>(m, "Matcher")
      .def(py::init([](const std::string& weights, const std::string& config, int resize_max, int num_threads,
                       double match_threshold, int max_num_matches, const std::string& subpixel,
                       const std::string& refinement, const std::vector<int>& rotations, double min_fine_confidence,
                       const std::vector<double>& scale_search, bool scale_search_every_pair) {
             MatcherOptions options;
             // '' means the shipped weights, as the CLI's default; 'random' is explicit.
             options.weights = weights == "random" ? std::string() : weights.empty() ? ShippedWeights() : weights;
             options.config = config;
             options.resize_max = resize_max;
             if (num_threads != 0) SetTorchThreads(num_threads);  // Torch's pool is the process's.
             options.threshold = match_threshold;
             options.max_matches = max_num_matches;
             if (!subpixel.empty()) options.subpixel = SubpixelFitFromString(subpixel);
             if (!refinement.empty()) options.refinement = RefinementFromString(refinement);
             options.rotations = rotations;
             options.min_fine_confidence = min_fine_confidence;
             if (!scale_search.empty()) options.scale_search = scale_search;  // []: the weights' metadata.
             options.scale_search_every_pair = scale_search_every_pair;
             options.Check();
             return std::make_unique<PyMatcher>(options);
           }),
           py::arg("weights") = "", py::arg("config") = "", py::arg("resize_max") = 1024, py::arg("num_threads") = 0,
           py::arg("match_threshold") = -1.0, py::arg("max_num_matches") = -1, py::arg("subpixel") = "",
           py::arg("refinement") = "", py::arg("rotations") = std::vector<int>{0},
           py::arg("min_fine_confidence") = 0.0, py::arg("scale_search") = std::vector<double>{},
           py::arg("scale_search_every_pair") = false,
           "The network with the CLI's matcher flags. weights='' takes the shipped weights; weights='random' runs "
           "random ones (meaningless matches, for tests).")
      .def("match", &PyMatcher::Match, py::arg("image0"), py::arg("image1"),
           "Match two grayscale images (uint8, or float in [0, 1]); returns keypoints0, keypoints1 ((N, 2) float32, "
           "hloc's pixel convention), scores ((N,) float32), and the searched rotation_deg, relative_scale and "
           "scale_searched that won.")
      .def("describe", &PyMatcher::Describe);
  m.def("import_matches", &PyImportMatches, py::arg("database_path"), py::arg("matches"), py::arg("image_path") = "",
        py::arg("cell_size") = 8.0, py::arg("max_error") = 4.0, py::arg("max_keypoints") = 8192,
        py::arg("resume") = false, py::arg("overwrite") = false, py::arg("skip_failed_pairs") = false,
        py::arg("camera_model") = "SIMPLE_RADIAL", py::arg("skip_bad_images") = false, py::arg("preset") = "", py::arg("quantization") = "hloc",
        py::arg("refine_keypoints") = false, py::arg("refine_epipolar_px") = kDefaultRefineEpipolarPx,
        "Quantize raw matches {(name0, name1): (keypoints0, keypoints1, scores)} (hloc's pixel convention) into "
        "keypoints and matches of a COLMAP database exactly as hloc's match_dense does, as `cgmatch import-matches` "
        "does; preset (hloc's conf name: loftr, loftr_aachen, loftr_superpoint, or cgmatch) overrides cell_size and "
        "max_error; quantization 'centroid' selects cgmatch's centroid rule instead; refine_keypoints moves the keypoints "
        "to sub-pixel positions that agree with their tracks' raw matches (as --refine_keypoints), taking as evidence "
        "the raw matches within refine_epipolar_px of their pair's epipolar geometry (0: all, as "
        "--refine_epipolar_px); returns the job's counts.");
  m.def("reconstruct", &ReconstructFolder, py::arg("image_path"), py::arg("output_path"), py::arg("pairs") = "auto",
        py::arg("keep_top_k") = ReconstructOptions{}.keep_top_k, py::arg("resume") = false,
        py::arg("camera_model") = "SIMPLE_RADIAL", py::arg("weights") = "",
        py::arg("min_num_inliers") = VerificationOptions{}.min_num_inliers,
        py::arg("refine_intrinsics") = MapperOptions{}.refine_intrinsics, py::arg("num_threads") = -1,
        py::arg("retrieval_num_matched") = ReconstructOptions{}.retrieval_num_matched,
        py::arg("auto_retrieval_above") = ReconstructOptions{}.auto_retrieval_above,
        py::arg("refine_keypoints") = ReconstructOptions{}.refine_keypoints,
        py::arg("camera_mode") = CameraModeName(ReconstructOptions{}.images.camera_mode),
        py::arg("rotations") = ReconstructOptions{}.matcher.rotations,
        py::arg("rotation_choice") = RotationChoiceName(ReconstructOptions{}.matcher.rotation_choice),
        "SfM from a folder of images, as `cgmatch reconstruct` (the same defaults): database, pairs, match, verify, "
        "map into output_path; resume=True continues an interrupted run. Returns the models (largest first) and "
        "the stages' times.");
  m.def("retrieve_pairs", &RetrievePairs, py::arg("image_path"), py::arg("database_images"),
        py::arg("query_images") = std::vector<std::string>{}, py::arg("num_matched") = RetrievalOptions{}.num_matched,
        py::arg("descriptor") = "vlad", py::arg("descriptors_path") = "", py::arg("global_features") = "",
        py::arg("export_global_features") = "", py::arg("weights") = "",
        "hloc's pairs_from_retrieval with cgmatch's global descriptors, as `cgmatch pairs retrieval`: each query's "
        "num_matched most similar database images (itself excluded), best first. Queries default to the database "
        "images. descriptors_path keeps the descriptors (SQLite) for the next call; global_features reads hloc's "
        "global-feats.h5 instead; export_global_features writes one.");
  m.def("export_hloc", &ExportHlocFiles, py::arg("database_path"), py::arg("output_path"),
        "Write output_path/features.h5 and matches.h5 from a database, as `cgmatch export-hloc` does.");
}
