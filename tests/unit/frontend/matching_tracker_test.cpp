// The matching tracker with the nn matcher on a synthetic world of points with known identities:
// an extractor that projects the visible points (each with its own descriptor, jittered) gives
// the truth of which detection is which point.
#include "dlvins/frontend/track/matching_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "dlvins/camera/pinhole_radtan.h"
#include "dlvins/core/error.h"
#include "dlvins/core/so3.h"
#include "dlvins/frontend/match/nn_matcher.h"

namespace dlvins::frontend {
namespace {

constexpr int kWidth = 752, kHeight = 480;

/// Points in the world, each with a unit descriptor; the camera poses are set per frame.
struct World {
  std::vector<Eigen::Vector3d> points;
  Eigen::MatrixXf descriptors;
  std::vector<SE3> T_W_C;  ///< per camera, the current frame's
};

/// Detects the world's points visible in camera `camera` (in the order of a random score),
/// with descriptor noise, pixel noise and a share of dropped detections; remembers which point
/// each detection is.
class WorldExtractor final : public Extractor {
 public:
  WorldExtractor(const World& world, std::shared_ptr<const camera::CameraModel> model, std::uint32_t seed)
      : world_(world), model_(std::move(model)), rng_(seed) {}
  std::string name() const override { return "world"; }
  Keypoints extract(const Image8U&, int, const Mask*) override { throw std::logic_error("batch only"); }
  std::vector<Keypoints> extractBatch(const std::vector<const Image8U*>& images, int max_keypoints,
                                      const std::vector<const Mask*>&) override {
    std::vector<Keypoints> out;
    truth.assign(images.size(), {});
    std::normal_distribution<float> noise(0.0f, 0.05f);
    std::normal_distribution<double> px_noise(0.0, 0.2);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (std::size_t c = 0; c < images.size(); ++c) {
      std::vector<std::pair<float, int>> visible;
      for (int p = 0; p < static_cast<int>(world_.points.size()); ++p) {
        const Eigen::Vector3d pc = world_.T_W_C[c].inverse() * world_.points[static_cast<std::size_t>(p)];
        Eigen::Vector2d uv;
        if (pc.z() < 0.5 || !model_->project(pc, uv) || !model_->inImage(uv)) continue;
        if (u(rng_) < 0.1f) continue;  // missed this frame
        // A point's score is its own (as a detector's response is), slightly jittered.
        visible.emplace_back(0.9f * static_cast<float>((p * 7919) % 1000) / 1000.0f + 0.1f * u(rng_), p);
      }
      std::sort(visible.rbegin(), visible.rend());
      if (static_cast<int>(visible.size()) > max_keypoints) visible.resize(static_cast<std::size_t>(max_keypoints));
      Keypoints k;
      k.descriptors.resize(static_cast<Eigen::Index>(visible.size()), world_.descriptors.cols());
      for (std::size_t i = 0; i < visible.size(); ++i) {
        const int p = visible[i].second;
        const Eigen::Vector3d pc = world_.T_W_C[c].inverse() * world_.points[static_cast<std::size_t>(p)];
        Eigen::Vector2d uv;
        model_->project(pc, uv);
        k.px.push_back(uv + Eigen::Vector2d(px_noise(rng_), px_noise(rng_)));
        k.scores.push_back(visible[i].first);
        Eigen::VectorXf d = world_.descriptors.row(p).transpose();
        for (Eigen::Index j = 0; j < d.size(); ++j) d(j) += noise(rng_);
        k.descriptors.row(static_cast<Eigen::Index>(i)) = d.normalized().transpose();
        truth[c].push_back(p);
        // A covariance that tells point, camera and call apart (as RaCo's head gives one per detection).
        if (with_covariances)
          k.covariances.push_back((Eigen::Matrix2f() << 1.0f + 0.001f * static_cast<float>(p) + 0.01f * calls,
                                   0.1f, 0.1f, 2.0f + static_cast<float>(c))
                                      .finished());
      }
      out.push_back(std::move(k));
    }
    ++calls;
    return out;
  }
  std::vector<std::vector<int>> truth;  ///< per camera of the last call: detection -> point
  bool with_covariances = false;
  int calls = 0;

 private:
  const World& world_;
  std::shared_ptr<const camera::CameraModel> model_;
  std::mt19937 rng_;
};

struct Rig {
  std::vector<camera::CameraCalibration> cameras;
};

Rig stereoRig() {
  auto model = std::make_shared<camera::PinholeRadtan>(kWidth, kHeight,
                                                       std::vector<double>{458.0, 457.0, 367.0, 248.0, 0, 0, 0, 0});
  Rig r;
  r.cameras.push_back({"cam0", model, SE3(), 20.0});
  r.cameras.push_back({"cam1", model, SE3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.11, 0, 0)), 20.0});
  return r;
}

World makeWorld(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-8, 8), uy(-5, 5), uz(4, 12);
  std::normal_distribution<float> g;
  World w;
  w.descriptors.resize(n, 64);
  for (int i = 0; i < n; ++i) {
    w.points.emplace_back(ux(rng), uy(rng), uz(rng));
    for (int j = 0; j < 64; ++j) w.descriptors(i, j) = g(rng);
  }
  w.descriptors.rowwise().normalize();
  return w;
}

/// The camera moves sideways and turns slowly: point k of frame t.
SE3 pose(int t) {
  return SE3(Eigen::Quaterniond(Eigen::AngleAxisd(0.01 * t, Eigen::Vector3d::UnitY())),
             Eigen::Vector3d(0.05 * t, 0.01 * t, 0.02 * t));
}

TEST(MatchingTracker, EachObservationCarriesTheCovarianceOfItsOwnDetection) {
  const Rig rig = stereoRig();
  World world = makeWorld(600, 5);
  world.T_W_C.resize(2);
  auto extractor = std::make_unique<WorldExtractor>(world, rig.cameras[0].model, 13);
  WorldExtractor* ex = extractor.get();
  ex->with_covariances = true;
  TrackerOptions options;
  options.max_features = 120;
  options.min_distance_px = 5;
  options.match_candidates = 200;
  MatchingTracker tracker("nn", rig.cameras, std::move(extractor), std::make_unique<NnMatcher>(MatcherOptions{}),
                          nullptr, options);
  Image8U blank;
  blank.width = kWidth;
  blank.height = kHeight;
  blank.pixels.assign(static_cast<std::size_t>(kWidth) * kHeight, 0);
  int checked = 0, wrong = 0, stereo_checked = 0;
  for (int t = 0; t < 8; ++t) {
    world.T_W_C[0] = pose(t);
    world.T_W_C[1] = pose(t) * rig.cameras[1].T_B_C;
    const FeatureFrame f = tracker.track(t * 50'000'000LL, static_cast<std::uint64_t>(t), {&blank, &blank});
    for (std::size_t c = 0; c < 2; ++c) {
      const CameraFeatures& cf = f.cameras[c];
      ASSERT_EQ(cf.covariances.size(), cf.size()) << "one covariance per observation, camera " << c;
      for (std::size_t k = 0; k < cf.size(); ++k) {
        // The detection at this pixel in this frame: its covariance, not the track's first one.
        int p = -1;
        for (std::size_t i = 0; i < ex->truth[c].size(); ++i) {
          const Eigen::Vector3d pc = world.T_W_C[c].inverse() * world.points[static_cast<std::size_t>(ex->truth[c][i])];
          Eigen::Vector2d uv;
          rig.cameras[c].model->project(pc, uv);
          if ((uv - cf.keypoints_px[k]).norm() < 1.5) p = ex->truth[c][i];
        }
        if (p < 0) continue;
        ++checked;
        stereo_checked += c == 1 ? 1 : 0;
        const float expected = 1.0f + 0.001f * static_cast<float>(p) + 0.01f * static_cast<float>(t);
        if (std::abs(cf.covariances[k](0, 0) - expected) > 1e-5f || cf.covariances[k](1, 1) != 2.0f + static_cast<float>(c))
          ++wrong;
      }
    }
  }
  EXPECT_GT(checked, 8 * 100);
  EXPECT_GT(stereo_checked, 8 * 40);
  EXPECT_LE(wrong, checked / 200);
}

TEST(MatchingTracker, TrackIdsFollowOnePhysicalPointAndAreNeverReused) {
  const Rig rig = stereoRig();
  World world = makeWorld(1500, 3);
  world.T_W_C.resize(2);
  auto extractor = std::make_unique<WorldExtractor>(world, rig.cameras[0].model, 11);
  WorldExtractor* ex = extractor.get();
  TrackerOptions options;
  options.max_features = 150;
  options.min_distance_px = 5;
  options.match_candidates = 300;
  MatchingTracker tracker("nn", rig.cameras, std::move(extractor), std::make_unique<NnMatcher>(MatcherOptions{}),
                          nullptr, options);
  Image8U blank;
  blank.width = kWidth;
  blank.height = kHeight;
  blank.pixels.assign(static_cast<std::size_t>(kWidth) * kHeight, 0);
  std::map<std::uint64_t, int> point_of;      // track id -> the point it was born on
  std::map<std::uint64_t, int> last_seen;     // track id -> last frame
  std::set<std::uint64_t> ended;
  int observations = 0, wrong = 0, stereo = 0, stereo_wrong = 0, long_tracks = 0;
  for (int t = 0; t < 40; ++t) {
    world.T_W_C[0] = pose(t);
    world.T_W_C[1] = pose(t) * rig.cameras[1].T_B_C;
    const FeatureFrame f = tracker.track(t * 50'000'000LL, static_cast<std::uint64_t>(t), {&blank, &blank});
    ASSERT_LE(f.cameras[0].size(), 150u);
    std::set<std::uint64_t> seen;
    // Which point each cam0 / cam1 observation is: the detection at that pixel.
    const auto pointAt = [&](std::size_t c, const Eigen::Vector2d& px) {
      for (std::size_t i = 0; i < ex->truth[c].size(); ++i) {
        const Eigen::Vector3d pc = world.T_W_C[c].inverse() * world.points[static_cast<std::size_t>(ex->truth[c][i])];
        Eigen::Vector2d uv;
        rig.cameras[c].model->project(pc, uv);
        if ((uv - px).norm() < 1.5) return ex->truth[c][i];
      }
      return -1;
    };
    for (std::size_t k = 0; k < f.cameras[0].size(); ++k) {
      const std::uint64_t id = f.cameras[0].ids[k];
      EXPECT_TRUE(seen.insert(id).second) << "id twice in one frame";
      EXPECT_EQ(ended.count(id), 0u) << "id " << id << " reused after its track ended";
      const int p = pointAt(0, f.cameras[0].keypoints_px[k]);
      if (!point_of.count(id)) point_of[id] = p;
      ++observations;
      if (p != point_of[id]) ++wrong;
      if (f.cameras[0].track_lengths[k] >= 10) ++long_tracks;
    }
    for (std::size_t k = 0; k < f.cameras[1].size(); ++k) {
      ++stereo;
      if (pointAt(1, f.cameras[1].keypoints_px[k]) != point_of[f.cameras[1].ids[k]]) ++stereo_wrong;
    }
    for (auto& [id, last] : last_seen)
      if (!seen.count(id) && last == t - 1) ended.insert(id);
    for (const auto id : seen) last_seen[id] = t;
  }
  RecordProperty("observations", observations);
  std::printf("observations %d, wrong %d; stereo %d, wrong %d; observations on tracks >= 10 frames %d\n",
              observations, wrong, stereo, stereo_wrong, long_tracks);
  EXPECT_GT(observations, 40 * 100);
  EXPECT_LT(wrong, observations / 200);  // < 0.5 % of observations on another point than their track's
  EXPECT_GT(stereo, observations / 2);
  EXPECT_LT(stereo_wrong, stereo / 200);
  // Tracks live on: a point missed in a frame (1 in 10) ends its track, so at most 0.9^9 = 39 % of
  // the observations can be on tracks of 10 frames or more, fewer as points leave the view or drop
  // out of the cap (measured: 23 %).
  EXPECT_GT(long_tracks, observations / 6);
}

TEST(NnMatcher, FindsAPermutationAndRejectsAmbiguousPairs) {
  World w = makeWorld(100, 5);
  MatchFeatures a, b;
  a.width = b.width = kWidth;
  a.height = b.height = kHeight;
  std::vector<int> perm(100);
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(1));
  a.descriptors = w.descriptors;
  b.descriptors.resize(100, 64);
  for (int i = 0; i < 100; ++i) {
    a.px.emplace_back(i, i);
    b.px.emplace_back(i, i);
    b.descriptors.row(perm[static_cast<std::size_t>(i)]) = w.descriptors.row(i);
  }
  // Row 0 of `a` gets a twin in `b`: the ratio test must drop it.
  b.descriptors.row(perm[1]) = w.descriptors.row(0);
  NnMatcher nn(MatcherOptions{});
  const std::vector<Match> m = nn.match(a, b);
  int correct = 0;
  for (const auto& x : m) {
    EXPECT_NE(x.i, 0);
    if (perm[static_cast<std::size_t>(x.i)] == x.j) ++correct;
    EXPECT_GE(x.score, 0.0f);
    EXPECT_LE(x.score, 1.0f);
  }
  EXPECT_EQ(correct, static_cast<int>(m.size()));
  EXPECT_EQ(m.size(), 98u);  // all but row 0 (ambiguous) and row 1 (its descriptor is gone from b)
}

TEST(NnMatcher, DegenerateInputsGiveNoMatchesOrAClearError) {
  NnMatcher nn(MatcherOptions{});
  MatchFeatures empty, one, two;
  one.px = {{1, 1}};
  one.descriptors = Eigen::MatrixXf::Ones(1, 8).rowwise().normalized();
  two.px = {{1, 1}, {5, 5}};
  two.descriptors = Eigen::MatrixXf::Identity(2, 8);
  EXPECT_TRUE(nn.match(empty, two).empty());
  EXPECT_TRUE(nn.match(one, two).empty());
  MatchFeatures other = two;
  other.descriptors = Eigen::MatrixXf::Identity(2, 16);
  EXPECT_THROW(nn.match(two, other), InputError);
  MatcherOptions bad;
  bad.ratio = 1.5;
  EXPECT_THROW(NnMatcher{bad}, InputError);
}

}  // namespace
}  // namespace dlvins::frontend
