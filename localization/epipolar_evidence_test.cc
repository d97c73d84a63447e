#include "localization/epipolar_evidence.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

namespace cgmatch {
namespace {

// Two pinhole views of points 4-8 units away, the second turned 10 degrees and moved
// sideways; the fundamental matrix written out from the poses, independent of COLMAP.
struct TwoViews {
  Eigen::Matrix3d K, R, F;
  Eigen::Vector3d t;
  TwoViews() {
    K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
    R = Eigen::AngleAxisd(10 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
    t = Eigen::Vector3d(-1, 0, 0.1);
    Eigen::Matrix3d tx;
    tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
    F = K.inverse().transpose() * tx * R * K.inverse();
  }
  Eigen::Vector2d Project(const Eigen::Vector3d& X, bool second) const {
    const Eigen::Vector3d x = K * (second ? Eigen::Vector3d(R * X + t) : X);
    return x.hnormalized();
  }
  double Sampson(const RawMatch& m) const {
    const Eigen::Vector3d a(m.x0, m.y0, 1), b(m.x1, m.y1, 1);
    const Eigen::Vector3d Fa = F * a, Ftb = F.transpose() * b;
    return std::abs(b.dot(Fa)) / std::sqrt(Fa.head<2>().squaredNorm() + Ftb.head<2>().squaredNorm());
  }
};

enum Kind { kClean, kOff, kWrong };

std::vector<RawMatch> Matches(const TwoViews& views, unsigned seed, std::vector<Kind>* kinds, double noise_px = 0.2) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.5, 1.5), depth(4, 8), ux(0, 640), uy(0, 480);
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<RawMatch> raw;
  for (int k = 0; k < 600; ++k) {
    const Eigen::Vector3d X(u(rng), u(rng), depth(rng));
    const Eigen::Vector2d p = views.Project(X, false), q = views.Project(X, true);
    const Kind kind = k < 400 ? kClean : k < 450 ? kOff : kWrong;
    RawMatch m{static_cast<float>(p.x() + noise(rng)), static_cast<float>(p.y() + noise(rng)),
               static_cast<float>(q.x() + noise(rng)), static_cast<float>(q.y() + noise(rng)), 0.5f};
    if (kind == kOff) {  // 3 px across its epipolar line: a match that is close, not precise.
      const Eigen::Vector3d line = views.F * Eigen::Vector3d(p.x(), p.y(), 1);
      const Eigen::Vector2d normal = line.head<2>().normalized();
      m.x1 += static_cast<float>(3 * normal.x());
      m.y1 += static_cast<float>(3 * normal.y());
    } else if (kind == kWrong) {
      m.x1 = static_cast<float>(ux(rng));
      m.y1 = static_cast<float>(uy(rng));
    }
    raw.push_back(m);
    kinds->push_back(kind);
  }
  return raw;
}

TEST(EpipolarEvidence, KeepsThePreciseMatchesOfThePairsGeometryAndNothingElse) {
  const TwoViews views;
  std::vector<Kind> kinds;
  const std::vector<RawMatch> raw = Matches(views, 3, &kinds);
  const std::vector<uint8_t> mask = EpipolarInliers(raw, {});
  ASSERT_EQ(mask.size(), raw.size());
  size_t clean = 0, clean_kept = 0;
  for (size_t i = 0; i < raw.size(); ++i) {
    if (kinds[i] == kClean) {
      ++clean;
      clean_kept += mask[i];
    }
    if (kinds[i] == kOff) {
      EXPECT_FALSE(mask[i]) << "match " << i << " lies 3 px off its epipolar line";
    }
    // A wrong match may land on its epipolar line by chance; then it is as good as evidence.
    if (mask[i]) {
      EXPECT_LT(views.Sampson(raw[i]), 1.5) << "match " << i;
    }
  }
  EXPECT_GT(clean_kept, 0.95 * clean);
}

TEST(EpipolarEvidence, TheSameMatchesAlwaysGetTheSameMask) {
  const TwoViews views;
  std::vector<Kind> kinds, other_kinds;
  // Noise of 0.7 px puts many matches near the threshold, where every RANSAC sample's model
  // decides differently.
  const std::vector<RawMatch> raw = Matches(views, 3, &kinds, 0.7), other = Matches(views, 9, &other_kinds, 0.7);
  const std::vector<uint8_t> first = EpipolarInliers(raw, {});
  EpipolarInliers(other, {});  // Another pair in between does not change what this one gets.
  EXPECT_EQ(EpipolarInliers(raw, {}), first);
  const EvidenceFilter filter = EpipolarEvidence({});
  EXPECT_EQ(filter.description, "epipolar1px");
  EXPECT_EQ(filter.inliers(raw), first);
}

TEST(EpipolarEvidence, TooFewOrNonFiniteMatchesGiveNoEvidenceAndBadOptionsAreRefused) {
  const TwoViews views;
  std::vector<Kind> kinds;
  std::vector<RawMatch> raw = Matches(views, 3, &kinds);
  const std::vector<RawMatch> few(raw.begin(), raw.begin() + 10);
  EXPECT_EQ(EpipolarInliers(few, {}), std::vector<uint8_t>(10, 0));
  EXPECT_TRUE(EpipolarInliers({}, {}).empty());
  raw[0].x1 = std::numeric_limits<float>::quiet_NaN();
  const std::vector<uint8_t> mask = EpipolarInliers(raw, {});
  EXPECT_EQ(mask[0], 0);
  EXPECT_GT(std::count(mask.begin(), mask.end(), 1), 380);
  for (const double bad : {0.0, -1.0, std::numeric_limits<double>::infinity()}) {
    EpipolarEvidenceOptions options;
    options.max_error_px = bad;
    EXPECT_THROW(EpipolarInliers(raw, options), std::invalid_argument) << bad;
  }
  EpipolarEvidenceOptions options;
  options.min_num_inliers = 7;
  EXPECT_THROW(EpipolarEvidence(options), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
