#include "localization/query_localizer.h"

#include <gtest/gtest.h>

#include <base/reconstruction.h>

#include <map>
#include <random>

#include "db_io/testing.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// The synthetic ring of cameras (poses known exactly), with 3D points around the focus:
// views 0..5 form the reference model (points, keypoints, tracks), views 6 and 7 are queries.
struct Scene {
  TempDir dir;
  colmap::Reconstruction gt;
  std::vector<Eigen::Vector3d> points;
  std::string reference;

  Scene() {
    SyntheticSceneOptions options;
    WriteSyntheticScene(dir.path().string(), options);
    gt.Read(dir.File("gt_model"));
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-1, 1);
    while (points.size() < 400) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      if (p.norm() <= 1) points.push_back(p);
    }
    colmap::Reconstruction ref = gt;
    for (colmap::image_t id = 7; id <= 8; ++id) ref.DeRegisterImage(id);
    // Every point becomes a keypoint of every reference view; a third of them stay
    // untriangulated, so snapping must not pick them up as 3D points.
    for (colmap::image_t id = 1; id <= 6; ++id) {
      std::vector<Eigen::Vector2d> xy;
      for (const auto& p : points) xy.push_back(Project(ref, id, p));
      ref.Image(id).SetPoints2D(xy);
    }
    for (size_t k = 0; k < points.size(); ++k) {
      if (k % 3 == 2) continue;
      colmap::Track track;
      for (colmap::image_t id = 1; id <= 6; ++id) track.AddElement(id, static_cast<colmap::point2D_t>(k));
      ref.AddPoint3D(points[k], track);
    }
    reference = dir.File("reference");
    std::filesystem::create_directories(reference);
    ref.Write(reference);
  }

  static Eigen::Vector2d Project(const colmap::Reconstruction& r, colmap::image_t id, const Eigen::Vector3d& p) {
    const auto& image = r.Image(id);
    const Eigen::Vector3d x = image.RotationMatrix() * p + image.Tvec();
    return r.Camera(image.CameraId()).WorldToImage(x.hnormalized());
  }

  QueryWithIntrinsics Query(colmap::image_t id) const {
    const auto& c = gt.Camera(gt.Image(id).CameraId());
    return {gt.Image(id).Name(), CameraFromParams(c.ModelName(), c.Width(), c.Height(), c.Params())};
  }

  CameraPose GtPose(colmap::image_t id) const {
    CameraPose pose;
    for (int k = 0; k < 4; ++k) pose.qvec[k] = gt.Image(id).Qvec()(k);
    for (int k = 0; k < 3; ++k) pose.tvec[k] = gt.Image(id).Tvec()(k);
    return pose;
  }

  // Query-to-database matches: true correspondences with pixel noise on the query side,
  // database ends moved by up to `shift` px along each axis from the keypoints (inside the
  // snap radius, though a neighbouring keypoint may then be nearer), plus random outliers.
  std::vector<RawMatch> Matches(colmap::image_t query, colmap::image_t db, double noise, double max_shift,
                                double outlier_ratio, unsigned seed) const {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, noise);
    std::uniform_real_distribution<double> shift(-max_shift, max_shift), ux(0, 640), uy(0, 480);
    std::vector<RawMatch> matches;
    for (const auto& p : points) {
      const Eigen::Vector2d q = Project(gt, query, p), d = Project(gt, db, p);
      // hloc's convention, shifted in double.
      matches.push_back({static_cast<float>(q.x() - 0.5 + n(rng)), static_cast<float>(q.y() - 0.5 + n(rng)),
                         static_cast<float>(d.x() - 0.5 + shift(rng)), static_cast<float>(d.y() - 0.5 + shift(rng)), 1});
    }
    const size_t num_outliers = static_cast<size_t>(outlier_ratio * static_cast<double>(points.size()));
    for (size_t k = 0; k < num_outliers; ++k) {
      const Eigen::Vector2d d = Project(gt, db, points[k]);
      matches.push_back({static_cast<float>(ux(rng) - 0.5), static_cast<float>(uy(rng) - 0.5),
                         static_cast<float>(d.x() - 0.5), static_cast<float>(d.y() - 0.5), 1});
    }
    return matches;
  }
};

class MapSource : public MatchSource {
 public:
  std::vector<RawMatch> Load(const ImagePair& pair) override {
    ++num_loads;
    const auto it = matches.find({pair.name0, pair.name1});
    if (it == matches.end()) throw PairSourceError("no matches for " + pair.name0 + " " + pair.name1);
    return it->second;
  }
  std::map<std::pair<std::string, std::string>, std::vector<RawMatch>> matches;
  int num_loads = 0;
};

TEST(QueryLocalizer, RecoversTheExactPoseWithOutliers) {
  Scene scene;
  QueryLocalizer localizer(scene.reference, {});
  MapSource source;
  const auto query = scene.Query(7);
  std::vector<std::string> retrieved;
  for (colmap::image_t db : {6u, 1u}) {
    retrieved.push_back(scene.gt.Image(db).Name());
    source.matches[{query.name, retrieved.back()}] = scene.Matches(7, db, 0.0, 0.0, 0.3, db);
  }
  const QueryResult r = localizer.Localize(query, retrieved, source);
  EXPECT_TRUE(r.has_pose);
  EXPECT_FALSE(r.used_fallback);
  EXPECT_EQ(r.failure, "");
  EXPECT_EQ(r.num_matches, 2u * 520u);
  // 267 of the 400 points are triangulated; both images give the same true correspondences
  // (deduplicated), and each adds the outliers that land on triangulated keypoints.
  size_t num_outliers_on_points = 0;
  for (size_t k = 0; k < 120; ++k) num_outliers_on_points += (k % 3 != 2) ? 2 : 0;
  EXPECT_EQ(r.num_correspondences, 267u + num_outliers_on_points);
  EXPECT_GE(r.num_inliers, 267u);
  const PoseError e = ComparePoses(r.pose, scene.GtPose(7));
  EXPECT_LT(e.position, 1e-6);
  EXPECT_LT(e.rotation_deg, 1e-6);
}

TEST(QueryLocalizer, NoisyMatchesGiveAnAccuratePoseAndTheSameResultTwice) {
  Scene scene;
  QueryLocalizer localizer(scene.reference, {});
  MapSource source;
  const auto query = scene.Query(8);
  const std::string db = scene.gt.Image(1).Name();
  source.matches[{query.name, db}] = scene.Matches(8, 1, 0.5, 1.4, 0.2, 7);
  const QueryResult a = localizer.Localize(query, {db}, source);
  const QueryResult b = localizer.Localize(query, {db}, source);
  EXPECT_EQ(a.pose.qvec, b.pose.qvec);
  EXPECT_EQ(a.pose.tvec, b.pose.tvec);
  const PoseError e = ComparePoses(a.pose, scene.GtPose(8));
  EXPECT_FALSE(a.used_fallback);
  EXPECT_LT(e.position, 0.02);  // Scene of radius 1 seen from 4 units away, 0.5 px noise.
  EXPECT_LT(e.rotation_deg, 0.2);
}

TEST(QueryLocalizer, QueriesWithoutMatchesFallBackToTheTopRetrievedImage) {
  Scene scene;
  QueryLocalizer localizer(scene.reference, {});
  MapSource source;
  const auto query = scene.Query(7);
  const std::string top = scene.gt.Image(3).Name(), second = scene.gt.Image(4).Name();
  source.matches[{query.name, top}] = {};
  source.matches[{query.name, second}] = {{10, 10, 20, 20, 1}, {30, 30, 40, 40, 1}};
  const QueryResult r = localizer.Localize(query, {top, second}, source);
  EXPECT_TRUE(r.has_pose);
  EXPECT_TRUE(r.used_fallback);
  EXPECT_EQ(r.fallback_image, top);
  EXPECT_EQ(r.failure, "only 0 2D-3D correspondences");
  EXPECT_EQ(ComparePoses(r.pose, scene.GtPose(3)).position, 0.0);

  // Nothing retrieved: no pose at all, recorded as such.
  const QueryResult none = localizer.Localize(query, {}, source);
  EXPECT_FALSE(none.has_pose);

  // A pair whose matches cannot be loaded stops the run unless skipping is asked for.
  EXPECT_THROW(localizer.Localize(scene.Query(8), {top}, source), PairSourceError);
  LocalizerOptions skip;
  skip.skip_failed_pairs = true;
  std::vector<std::string> warnings;
  const QueryResult skipped = QueryLocalizer(scene.reference, skip).Localize(
      scene.Query(8), {top}, source, [&](const std::string& w) { warnings.push_back(w); });
  EXPECT_EQ(skipped.num_failed_pairs, 1u);
  EXPECT_TRUE(skipped.used_fallback);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("view_07.png"), std::string::npos);
}

TEST(QueryLocalizer, PairsListsAreCheckedAgainstQueriesAndModel) {
  Scene scene;
  QueryLocalizer localizer(scene.reference, {});
  const std::vector<QueryWithIntrinsics> queries = {scene.Query(7), scene.Query(8)};
  const auto retrieved = RetrievedImages(
      queries, {{"view_06.png", "view_02.png"}, {"view_00.png", "view_06.png"}, {"view_07.png", "view_01.png"}},
      localizer, "loc.txt");
  EXPECT_EQ(retrieved[0], (std::vector<std::string>{"view_02.png", "view_00.png"}));
  EXPECT_EQ(retrieved[1], (std::vector<std::string>{"view_01.png"}));
  auto error = [&](const ImagePair& p) {
    try {
      RetrievedImages(queries, {p}, localizer, "loc.txt");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error({"view_06.png", "view_07.png"}), "loc.txt: pair 'view_06.png view_07.png' names two queries");
  EXPECT_EQ(error({"view_01.png", "view_02.png"}),
            "loc.txt: pair 'view_01.png view_02.png' names no query of the query list");
  EXPECT_EQ(error({"view_06.png", "other.png"}),
            "loc.txt: pair 'view_06.png other.png' names 'other.png', which is not in the model");
}

TEST(QueryLocalizer, RefusesAModelWithoutPoints) {
  Scene scene;
  EXPECT_THROW(QueryLocalizer(scene.dir.File("gt_model"), {}), std::runtime_error);
  EXPECT_THROW(QueryLocalizer(scene.dir.File("missing"), {}), std::runtime_error);
  LocalizerOptions bad;
  bad.max_error = 0;
  EXPECT_THROW(QueryLocalizer(scene.reference, bad), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
