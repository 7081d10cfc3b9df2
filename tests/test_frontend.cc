// The image front end: active search, affine refinement, detection, trackers, the room
// renderer, and (RealData*) tracking on the real EuRoC V1_01_easy cam0 frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "support/test_support.h"
#include "vif/core/config.h"
#include "vif/core/error.h"
#include "vif/frontend/patch_search.h"
#include "vif/frontend/renderer.h"
#include "vif/frontend/tracker.h"
#include "vif/io/euroc.h"
#include "vif/sim/simulator.h"

namespace vif {
namespace {

namespace fs = std::filesystem;
using frontend::SearchOptions;
using frontend::SearchOutcome;

/// A smooth random 8-bit image (blurred noise), reproducible.
cv::Mat SmoothNoise(int w, int h, uint64_t seed, double blur = 2.0) {
  cv::Mat f(h, w, CV_32F);
  cv::RNG rng(seed);
  rng.fill(f, cv::RNG::NORMAL, 128.0, 60.0);
  cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  cv::Mat out;
  cv::normalize(f, f, 20, 235, cv::NORM_MINMAX);
  f.convertTo(out, CV_8U);
  return out;
}

/// `image` moved by the affine map M (2x3, source -> destination), bilinear.
cv::Mat Warp(const cv::Mat& image, const cv::Mat& M) {
  cv::Mat out;
  cv::warpAffine(image, out, M, image.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out;
}

Eigen::Vector2d Apply(const cv::Mat& M, const Eigen::Vector2d& x) {
  return {M.at<double>(0, 0) * x.x() + M.at<double>(0, 1) * x.y() + M.at<double>(0, 2),
          M.at<double>(1, 0) * x.x() + M.at<double>(1, 1) * x.y() + M.at<double>(1, 2)};
}

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

// ------------------------------------------------------------------------------------------

TEST(PatchSearch, ParabolaPeakIsTheVertex) {
  // f(x) = 3 − 2 (x − 0.3)² at −1, 0, 1.
  const auto f = [](double x) { return 3 - 2 * (x - 0.3) * (x - 0.3); };
  EXPECT_NEAR(frontend::ParabolaPeak(f(-1), f(0), f(1)), 0.3, 1e-12);
  EXPECT_EQ(frontend::ParabolaPeak(1, 0, 1), 0.0);         // a minimum, not a peak
  EXPECT_EQ(frontend::ParabolaPeak(0.0, 0.5, 0.99), 0.5);  // clamped
}

TEST(PatchSearch, FindsASubPixelShiftInsideTheEllipse) {
  const cv::Mat im = SmoothNoise(200, 160, 7);
  const Eigen::Vector2d c(100, 80);
  const cv::Mat patch = frontend::ExtractPatch(im, c, 11);
  ASSERT_FALSE(patch.empty());
  SearchOptions o;
  o.min_ncc = 0.9;
  for (const Eigen::Vector2d& shift :
       {Eigen::Vector2d(0.3, -0.45), Eigen::Vector2d(-2.2, 1.7), Eigen::Vector2d(4.5, 0.1)}) {
    const cv::Mat M = (cv::Mat_<double>(2, 3) << 1, 0, shift.x(), 0, 1, shift.y());
    const frontend::SearchResult r = frontend::SearchPatch(Warp(im, M), patch, c, 4.0 * Eigen::Matrix2d::Identity(), o);
    ASSERT_EQ(r.outcome, SearchOutcome::kMatched) << shift.transpose();
    EXPECT_LT((r.uv - (c + shift)).norm(), 0.08)
        << "shift " << shift.transpose() << " found " << (r.uv - c).transpose();
    EXPECT_GT(r.score, 0.95);
    EXPECT_FALSE(r.clipped);
  }
}

TEST(PatchSearch, SearchesOnlyTheSigmaEllipse) {
  const cv::Mat im = SmoothNoise(200, 160, 11);
  const Eigen::Vector2d c(100, 80);
  const cv::Mat patch = frontend::ExtractPatch(im, c, 11);
  SearchOptions o;
  // Predicted 8 px off along x with σ = 2 px: the truth is 4σ away, outside the 3σ ellipse.
  const Eigen::Matrix2d S = Eigen::Vector2d(4.0, 4.0).asDiagonal();
  const frontend::SearchResult miss = frontend::SearchPatch(im, patch, c + Eigen::Vector2d(8, 0), S, o);
  EXPECT_NE(miss.outcome, SearchOutcome::kMatched);
  // Positions searched: the integer points of the 3σ disc (radius 6): about π·36.
  EXPECT_NEAR(miss.positions, M_PI * 36, 12);
  // An elongated S along x reaches it, and costs its area, not its bounding box.
  const Eigen::Matrix2d S_long = Eigen::Vector2d(16.0, 0.25).asDiagonal();
  const frontend::SearchResult hit = frontend::SearchPatch(im, patch, c + Eigen::Vector2d(8, 0), S_long, o);
  ASSERT_EQ(hit.outcome, SearchOutcome::kMatched);
  EXPECT_LT((hit.uv - c).norm(), 0.05);
  EXPECT_LT(hit.positions, 80);
  // Clipping: a huge S is cut to the max-radius disc and says so.
  o.max_radius_px = 10;
  const frontend::SearchResult clipped = frontend::SearchPatch(im, patch, c, 1e4 * Eigen::Matrix2d::Identity(), o);
  EXPECT_TRUE(clipped.clipped);
  EXPECT_LE(clipped.positions, static_cast<int>(M_PI * 100 + 40));
}

TEST(PatchSearch, RejectsBadPredictionsAndTheImageEdge) {
  const cv::Mat im = SmoothNoise(100, 80, 3);
  const cv::Mat patch = frontend::ExtractPatch(im, Eigen::Vector2d(50, 40), 11);
  SearchOptions o;
  Eigen::Matrix2d not_pd;
  not_pd << 1, 2, 2, 1;
  EXPECT_EQ(frontend::SearchPatch(im, patch, Eigen::Vector2d(50, 40), not_pd, o).outcome,
            SearchOutcome::kBadPrediction);
  EXPECT_EQ(frontend::SearchPatch(im, patch, Eigen::Vector2d(NAN, 40), Eigen::Matrix2d::Identity(), o).outcome,
            SearchOutcome::kBadPrediction);
  EXPECT_EQ(frontend::SearchPatch(im, patch, Eigen::Vector2d(-30, 40), Eigen::Matrix2d::Identity(), o).outcome,
            SearchOutcome::kOutOfImage);
  EXPECT_TRUE(frontend::ExtractPatch(im, Eigen::Vector2d(3, 40), 11).empty());
}

TEST(PatchSearch, AmbiguousRepeatsAreRejected) {
  // Two identical blobs 6 px apart inside one search region.
  cv::Mat im(80, 120, CV_8U, cv::Scalar(100));
  cv::circle(im, cv::Point(54, 40), 2, cv::Scalar(220), -1);
  cv::circle(im, cv::Point(60, 40), 2, cv::Scalar(220), -1);
  cv::GaussianBlur(im, im, cv::Size(0, 0), 0.8);
  cv::Mat templ_src(80, 120, CV_8U, cv::Scalar(100));
  cv::circle(templ_src, cv::Point(60, 40), 2, cv::Scalar(220), -1);
  cv::GaussianBlur(templ_src, templ_src, cv::Size(0, 0), 0.8);
  const cv::Mat patch = frontend::ExtractPatch(templ_src, Eigen::Vector2d(60, 40), 7);
  const frontend::SearchResult r =
      frontend::SearchPatch(im, patch, Eigen::Vector2d(57, 40), 9.0 * Eigen::Matrix2d::Identity(), SearchOptions{});
  EXPECT_EQ(r.outcome, SearchOutcome::kAmbiguous);
}

TEST(PatchSearch, AffineRefinementRecoversRotationAndScale) {
  const cv::Mat im = SmoothNoise(240, 200, 5, 2.5);
  const Eigen::Vector2d c(120, 100);
  const cv::Mat patch = frontend::ExtractPatch(im, c, 15);
  const double ang = 20 * M_PI / 180, s = 1.15;
  cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(120, 100), 20, s);  // OpenCV: positive = counter-clockwise
  M.at<double>(0, 2) += 1.3;
  M.at<double>(1, 2) -= 0.8;
  const cv::Mat warped = Warp(im, M);
  Eigen::Matrix2d A_true;
  A_true << M.at<double>(0, 0), M.at<double>(0, 1), M.at<double>(1, 0), M.at<double>(1, 1);
  EXPECT_NEAR(std::hypot(A_true(0, 0), A_true(1, 0)), s, 1e-9);
  EXPECT_NEAR(std::atan2(-A_true(1, 0), A_true(0, 0)), ang, 1e-9);
  // Start from a nearby shape and position (what the NCC search and predicted rotation give).
  Eigen::Matrix2d A0;
  A0 << std::cos(0.3), std::sin(0.3), -std::sin(0.3), std::cos(0.3);
  const frontend::AffineFit f =
      frontend::RefineAffine(warped, patch, A0, Apply(M, c) + Eigen::Vector2d(0.7, -0.5), 0.0);
  ASSERT_TRUE(f.converged);
  EXPECT_LT((f.uv - Apply(M, c)).norm(), 0.05);
  EXPECT_LT((f.A - A_true).cwiseAbs().maxCoeff(), 0.02) << f.A;
}

TEST(PatchSearch, AffineFitReportsTheWarpedNccAndCanKeepTheShape) {
  const cv::Mat im = SmoothNoise(240, 200, 5, 2.5);
  const Eigen::Vector2d c(120, 100);
  const cv::Mat patch = frontend::ExtractPatch(im, c, 15);
  cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(120, 100), 20, 1.15);
  M.at<double>(0, 2) += 1.3;
  M.at<double>(1, 2) -= 0.8;
  const cv::Mat warped = Warp(im, M);
  Eigen::Matrix2d A_true;
  A_true << M.at<double>(0, 0), M.at<double>(0, 1), M.at<double>(1, 0), M.at<double>(1, 1);
  const Eigen::Vector2d start = Apply(M, c) + Eigen::Vector2d(0.7, -0.5);
  // The true shape given and kept: only the position moves, to the truth, and the warped
  // template then correlates almost perfectly.
  const frontend::AffineFit kept = frontend::RefineAffine(warped, patch, A_true, start, 0.0, 20, false);
  ASSERT_TRUE(kept.converged);
  EXPECT_EQ(kept.A, A_true);
  EXPECT_LT((kept.uv - Apply(M, c)).norm(), 0.05);
  EXPECT_GT(kept.ncc, 0.99);
  // The wrong shape (identity, 20 degrees and 15 % off) kept: the fit correlates clearly worse.
  const frontend::AffineFit wrong =
      frontend::RefineAffine(warped, patch, Eigen::Matrix2d::Identity(), start, 0.0, 20, false);
  EXPECT_EQ(wrong.A, Eigen::Matrix2d::Identity());
  if (wrong.converged) {
    EXPECT_LT(wrong.ncc, kept.ncc - 0.05);
  }
  // Not converged (a warped pixel leaves the image): no score.
  const frontend::AffineFit off = frontend::RefineAffine(warped, patch, A_true, Eigen::Vector2d(3, 3), 0.0);
  EXPECT_FALSE(off.converged);
  EXPECT_EQ(off.ncc, -1.0);
}

TEST(Detection, OneCornerPerFreeCellAwayFromBorderAndOccupied) {
  const cv::Mat im = SmoothNoise(320, 240, 21, 1.5);
  const std::vector<Eigen::Vector2d> occupied = {{20, 20}, {170, 130}};
  const auto kps = frontend::DetectInFreeCells(im, 10, 8, 6, occupied, 7, 11.0, 100);
  ASSERT_GT(kps.size(), 30u);
  EXPECT_LE(kps.size(), 46u);  // 48 cells, two occupied
  std::set<int> cells;
  for (size_t i = 0; i < kps.size(); ++i) {
    const auto& k = kps[i];
    const int cell = static_cast<int>((k.pt.y + 0.5) / 40) * 8 + static_cast<int>((k.pt.x + 0.5) / 40);
    EXPECT_TRUE(cells.insert(cell).second) << "two corners in cell " << cell;
    EXPECT_NE(cell, 0);
    EXPECT_NE(cell, 3 * 8 + 4);
    EXPECT_GE(k.pt.x, 7);
    EXPECT_LE(k.pt.x, 320 - 1 - 7);
    for (const auto& p : occupied) EXPECT_GE((Eigen::Vector2d(k.pt.x, k.pt.y) - p).norm(), 11.0);
    if (i > 0) {
      EXPECT_LE(k.response, kps[i - 1].response);
    }
  }
  EXPECT_EQ(frontend::DetectInFreeCells(im, 10, 8, 6, occupied, 7, 11.0, 5).size(), 5u);
}

// ------------------------------------------------------------------------------------------
// Trackers on rendered images of the default (AR.Drone) flight.

struct RenderedFrames {
  sim::Simulation sim;
  std::vector<cv::Mat> images;
  std::unique_ptr<frontend::RoomRenderer> renderer;
};

RenderedFrames RenderFrames(const Config& base, double duration_s, size_t count) {
  RenderedFrames r;
  Config c = base;
  c.sim.duration_s = duration_s;
  r.sim = sim::Simulate(c);
  r.renderer = std::make_unique<frontend::RoomRenderer>(r.sim.config.camera.intrinsics, r.sim.stats.room,
                                                        r.sim.log.landmarks, frontend::RenderOptions{});
  for (size_t k = 0; k < std::min(count, r.sim.log.images.size()); ++k) {
    const auto pose = frontend::TrueCameraPose(r.sim.log, r.sim.config, r.sim.log.images[k].t_ns);
    r.images.push_back(r.renderer->Render({*pose}, 1.0, k));
  }
  return r;
}

TEST(Tracker, IdsNeverRepeatAndNewFeaturesOnlyWhereFree) {
  const RenderedFrames f = RenderFrames(Config{}, 2.0, 6);
  Config c = f.sim.config;
  frontend::PatchTracker tracker(c, "");
  std::set<int64_t> seen;
  std::vector<FeaturePrediction> preds;
  for (size_t k = 0; k < f.images.size(); ++k) {
    const auto obs = tracker.ObserveImage(f.sim.log.images[k].t_ns, f.images[k], preds, k == 0 ? 25 : 0);
    std::set<int64_t> predicted;
    for (const auto& p : preds) predicted.insert(p.id);
    std::vector<FeaturePrediction> next;
    for (const auto& o : obs) {
      if (!predicted.count(o.id)) {
        EXPECT_TRUE(seen.insert(o.id).second) << "id " << o.id << " reused";
      }
      FeaturePrediction p;
      p.id = o.id;
      p.uv = o.uv;
      p.S = 4.0 * Eigen::Matrix2d::Identity();
      next.push_back(p);
    }
    // Predictions of unknown ids are ignored, not matched.
    FeaturePrediction ghost;
    ghost.id = 1000000 + static_cast<int64_t>(k);
    ghost.uv = Eigen::Vector2d(100, 100);
    next.push_back(ghost);
    preds = next;
    const frontend::FrameTrackStats& s = tracker.frame_stats().back();
    if (k == 0) {
      EXPECT_EQ(s.detected, 25);
    } else {
      // Hovering: everything predicted is found, nothing new (found >= min_tracked).
      EXPECT_EQ(s.matched, s.known);
      EXPECT_EQ(s.known + 1, s.predicted);
      EXPECT_EQ(s.detected, 0);
    }
    for (const auto& o : obs) EXPECT_LT(o.id, 1000000);
  }
  EXPECT_EQ(seen.size(), 25u);
}

TEST(Tracker, AFeatureWhoseAppearanceTurnsIntoAnotherIsLost) {
  // The descriptor is the first sight: a scene that fades from texture A into texture B
  // over 20 images must lose A's features once A is gone, however well the patch around
  // each last match follows the fade. Before the fallback search (the last match's patch)
  // had to be confirmed on the first-sight patch, all 10 features were still "found" in
  // the pure-B image (on V1_01 seed 3 rendered: 1113 such matches, 935 of them wrong).
  Config c;
  const int w = c.camera.intrinsics.width, h = c.camera.intrinsics.height;
  const cv::Mat A = SmoothNoise(w, h, 11, 1.0), B = SmoothNoise(w, h, 12, 1.0);
  frontend::PatchTracker tracker(c, "");
  std::vector<FeaturePrediction> preds;
  const int images = 20;
  for (int k = 0; k < images; ++k) {
    const double b = static_cast<double>(k) / (images - 1);
    cv::Mat im;
    cv::addWeighted(A, 1.0 - b, B, b, 0.0, im);
    const auto obs = tracker.ObserveImage(k, im, preds, 0);
    std::vector<FeaturePrediction> next;
    for (const auto& o : obs)
      if (k == 0 || std::any_of(preds.begin(), preds.end(), [&](const FeaturePrediction& p) { return p.id == o.id; }))
        next.push_back({o.id, o.uv, 4.0 * Eigen::Matrix2d::Identity()});
    if (k == 0) {
      ASSERT_EQ(next.size(), static_cast<size_t>(c.features.min_tracked));
    } else if (b <= 0.3) {
      // While A dominates (NCC of A with the blend ≥ 0.9), every feature is found.
      EXPECT_EQ(next.size(), preds.size()) << "image " << k;
    } else if (k == images - 1) {
      EXPECT_TRUE(next.empty()) << next.size() << " features of A found in B";
    }
    preds = next;
  }
}

TEST(Tracker, TopsUpWhenFewerThanTheMinimumAreFound) {
  const RenderedFrames f = RenderFrames(Config{}, 1.0, 2);
  Config c = f.sim.config;
  c.features.min_tracked = 12;
  frontend::PatchTracker tracker(c, "");
  const auto first = tracker.ObserveImage(0, f.images[0], {}, 5);
  EXPECT_EQ(first.size(), 12u);  // asked for 5, but fewer than 12 found: topped up to 12
  std::vector<FeaturePrediction> preds;
  for (size_t i = 0; i < 4; ++i) preds.push_back({first[i].id, first[i].uv, Eigen::Matrix2d::Identity()});
  const auto second = tracker.ObserveImage(1, f.images[1], preds, 0);
  const frontend::FrameTrackStats& s = tracker.frame_stats().back();
  EXPECT_EQ(s.matched, 4);
  EXPECT_EQ(s.detected, 8);
  EXPECT_EQ(second.size(), 12u);
  for (const auto& o : second)
    for (size_t i = 4; i < first.size(); ++i) EXPECT_NE(o.id, first[i].id);
}

TEST(Tracker, ReadsImagesAndNamesBadOnes) {
  test::TempDir dir;
  const Config c;
  const cv::Mat im = SmoothNoise(320, 240, 1);
  ASSERT_TRUE(cv::imwrite((dir / "good.png").string(), im));
  ASSERT_TRUE(cv::imwrite((dir / "small.png").string(), SmoothNoise(100, 80, 1)));
  test::WriteFile(dir / "junk.png", "not a png");
  auto fe = frontend::MakeFrontend(c, dir.path());
  EXPECT_EQ(fe->Name(), "patch");
  EXPECT_GT(fe->Observe(0, {0, "good.png"}, {}, 10).size(), 5u);
  try {
    fe->Observe(1, {1, "junk.png"}, {}, 0);
    FAIL() << "no error for a broken image";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.png"), std::string::npos) << e.what();
  }
  try {
    fe->Observe(2, {2, "small.png"}, {}, 0);
    FAIL() << "no error for a wrong-size image";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("100x80"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fe->Observe(3, {3, "missing.png"}, {}, 0), InputError);
  Config orb = c;
  orb.frontend.matcher = FrontendMatcher::kOrb;
  EXPECT_EQ(frontend::MakeFrontend(orb, dir.path())->Name(), "orb");
}

TEST(Tracker, OrbMatchesWithoutUsingThePrediction) {
  const RenderedFrames f = RenderFrames(Config{}, 1.0, 3);
  Config c = f.sim.config;
  c.frontend.matcher = FrontendMatcher::kOrb;
  frontend::OrbMatcher orb(c, "");
  const auto first = orb.ObserveImage(0, f.images[0], {}, 30);
  ASSERT_GE(first.size(), 20u);
  // Predictions at wrong places with tiny S: ORB ignores both.
  std::vector<FeaturePrediction> preds;
  for (const auto& o : first) preds.push_back({o.id, Eigen::Vector2d(5, 5), 0.01 * Eigen::Matrix2d::Identity()});
  const auto second = orb.ObserveImage(1, f.images[2], preds, 0);
  std::map<int64_t, Eigen::Vector2d> at0;
  for (const auto& o : first) at0[o.id] = o.uv;
  int found = 0;
  for (const auto& o : second) {
    if (!at0.count(o.id)) continue;
    ++found;
    EXPECT_LT((o.uv - at0[o.id]).norm(), 3.0);  // hovering: the same place
  }
  EXPECT_GE(found, static_cast<int>(first.size() / 2));
}

// ------------------------------------------------------------------------------------------
// The renderer.

TEST(Renderer, LandmarkCornersAreWhereTheCameraModelProjectsThem) {
  for (const char* file : {"ardrone_sim.yaml", "euroc_like"}) {
    Config c;
    if (std::string(file) == "euroc_like") {
      // EuRoC cam0 intrinsics and strong radial-tangential distortion.
      CameraIntrinsics& k = c.camera.intrinsics;
      k.width = 752;
      k.height = 480;
      k.fx = 458.654;
      k.fy = 457.296;
      k.cx = 367.215;
      k.cy = 248.375;
      k.k = {{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}};
      c.camera.rate_hz = 20;
    }
    c.sim.duration_s = 6;
    const sim::Simulation s = sim::Simulate(c);
    frontend::RenderOptions o;
    o.noise_sigma = 0;
    const frontend::RoomRenderer r(s.config.camera.intrinsics, s.stats.room, s.log.landmarks, o);
    std::vector<double> err;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (size_t k = 0; k < s.log.images.size(); k += 8) {
      const auto pose = frontend::TrueCameraPose(s.log, s.config, s.log.images[k].t_ns);
      ASSERT_TRUE(pose);
      const cv::Mat im = r.Render({*pose}, 1.0, k);
      const Eigen::Matrix3d R_C_W = pose->q_W_C.toRotationMatrix().transpose();
      for (const Landmark& l : s.log.landmarks) {
        Eigen::Vector2d uv;
        const Eigen::Vector3d h = R_C_W * (l.p_W - pose->p_W_C);
        if (h.norm() > 3.0 || !Project<double>(s.config.camera.intrinsics, h, &uv) ||
            !s.config.camera.intrinsics.InImage(uv.x(), uv.y(), 12))
          continue;
        std::vector<cv::Point2f> pt{cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y()))};
        cv::cornerSubPix(im, pt, cv::Size(3, 3), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
        const Eigen::Vector2d d(pt[0].x - uv.x(), pt[0].y - uv.y());
        if (d.norm() > 1.5) continue;  // the corner refinement wandered to a dot
        err.push_back(d.norm());
        mean += d;
      }
    }
    ASSERT_GT(err.size(), 50u) << file;
    mean /= static_cast<double>(err.size());
    // Unbiased: the mark apex sits on the projected landmark (no half-pixel or lens error).
    EXPECT_LT(mean.norm(), 0.1) << file << " mean offset " << mean.transpose();
    EXPECT_LT(Median(err), 0.6) << file;
  }
}

TEST(Renderer, SurfacePointsProjectBackAndRenderingIsDeterministic) {
  Config c;
  c.sim.duration_s = 8;
  const sim::Simulation s = sim::Simulate(c);
  frontend::RenderOptions o;
  const frontend::RoomRenderer r(s.config.camera.intrinsics, s.stats.room, s.log.landmarks, o);
  const int64_t t = s.log.images[45].t_ns;  // 6.4 s: flying
  const auto pose = frontend::TrueCameraPose(s.log, s.config, t);
  ASSERT_TRUE(pose);
  for (const Eigen::Vector2d& uv :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(159.5, 119.5), Eigen::Vector2d(300.25, 17.75)}) {
    const auto X = r.SurfacePoint(*pose, uv);
    ASSERT_TRUE(X);
    EXPECT_LT(s.stats.room.Margin(*X), 1e-9);  // on a wall
    Eigen::Vector2d back;
    ASSERT_TRUE(Project<double>(s.config.camera.intrinsics,
                                Eigen::Vector3d(pose->q_W_C.conjugate() * (*X - pose->p_W_C)), &back));
    EXPECT_LT((back - uv).norm(), 1e-6);
  }
  const cv::Mat a = r.Render({*pose}, 1.0, 3), b = r.Render({*pose}, 1.0, 3), n = r.Render({*pose}, 1.0, 4);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, n, cv::NORM_L1), 0.0);  // other noise
  // Exposure: the gain scales the image; motion blur averages poses.
  const cv::Mat bright = r.Render({*pose}, 1.2, 3);
  EXPECT_GT(cv::mean(bright)[0], 1.15 * cv::mean(a)[0]);
  const auto pose2 = frontend::TrueCameraPose(s.log, s.config, t + 30000000);
  const cv::Mat blurred = r.Render({*pose, *pose2}, 1.0, 3);
  cv::Mat gx;
  cv::Sobel(blurred, gx, CV_32F, 1, 0);
  cv::Mat gx_sharp;
  cv::Sobel(a, gx_sharp, CV_32F, 1, 0);
  EXPECT_LT(cv::norm(gx), cv::norm(gx_sharp));
  frontend::RenderOptions e;
  e.exposure_change = 0.3;
  EXPECT_EQ(frontend::ExposureGain(frontend::RenderOptions{}, 1.0), 1.0);
  double lo = 10, hi = 0;
  for (double ts = 0; ts < 20; ts += 0.1) {
    lo = std::min(lo, frontend::ExposureGain(e, ts));
    hi = std::max(hi, frontend::ExposureGain(e, ts));
  }
  EXPECT_GT(hi - lo, 0.3);
  EXPECT_LE(hi, 1.3 + 1e-12);
  EXPECT_GE(lo, 0.7 - 1e-12);
}

TEST(Renderer, WritesImagesAndTruthBesideTheLog) {
  test::TempDir dir;
  Config c;
  c.sim.duration_s = 2;
  const sim::Simulation s = sim::Simulate(c);
  EXPECT_THROW(frontend::RenderFlightImages(s, dir / "nolog", frontend::RenderOptions{}), InputError);
  sim::WriteSimulation(s, dir / "log");
  const frontend::RenderSummary rs = frontend::RenderFlightImages(s, dir / "log", frontend::RenderOptions{});
  EXPECT_EQ(rs.images, s.log.images.size());
  const FlightLog log = ReadFlightLog(dir / "log");
  ASSERT_EQ(log.images.size(), s.log.images.size());
  for (const auto& im : log.images) {
    const cv::Mat m = cv::imread((dir / "log/mav0/cam0/data" / im.file).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(m.empty()) << im.file;
    EXPECT_EQ(m.type(), CV_8UC1);
    EXPECT_EQ(m.cols, 320);
  }
  const std::string truth = test::ReadFile(dir / "log/mav0/cam0/landmark_pixels.csv");
  EXPECT_EQ(truth.rfind("#timestamp [ns],landmark_id,u [px],v [px]\n", 0), 0u);
  // One truth row per noise-free landmark observation: as many as features0 has (no outliers).
  size_t rows = static_cast<size_t>(std::count(truth.begin(), truth.end(), '\n')) - 1, f0 = 0;
  for (const auto& f : log.features) f0 += f.observations.size();
  EXPECT_GE(rows, f0);
  EXPECT_TRUE(fs::exists(dir / "log/mav0/cam0/render.yaml"));
  EXPECT_FALSE(fs::exists(dir / "log/mav0/cam0/.data.partial"));
  // Same seed, same bytes.
  test::TempDir dir2;
  sim::WriteSimulation(s, dir2 / "log");
  frontend::RenderFlightImages(s, dir2 / "log", frontend::RenderOptions{});
  const std::string f = log.images[3].file;
  EXPECT_EQ(test::ReadFile(dir / "log/mav0/cam0/data" / f), test::ReadFile(dir2 / "log/mav0/cam0/data" / f));
}

TEST(Renderer, NeverReplacesImagesItDidNotRender) {
  test::TempDir dir;
  Config c;
  c.sim.duration_s = 1;
  const sim::Simulation s = sim::Simulate(c);
  sim::WriteSimulation(s, dir / "log");
  // A recorded camera folder: images without the render marker.
  test::WriteFile(dir / "log/mav0/cam0/data/1403715273262142976.png", "recorded");
  EXPECT_THROW(frontend::RenderFlightImages(s, dir / "log", frontend::RenderOptions{}), InputError);
  EXPECT_EQ(test::ReadFile(dir / "log/mav0/cam0/data/1403715273262142976.png"), "recorded");
  for (const auto& e : fs::directory_iterator(dir / "log/mav0/cam0"))
    EXPECT_EQ(e.path().filename().string().find(".data."), std::string::npos) << e.path();
  // Rendered images are replaced by a new rendering.
  fs::remove_all(dir / "log/mav0/cam0/data");
  frontend::RenderFlightImages(s, dir / "log", frontend::RenderOptions{});
  EXPECT_NO_THROW(frontend::RenderFlightImages(s, dir / "log", frontend::RenderOptions{}));
}

TEST(FrontendConfig, KeysParseValidateAndRoundTrip) {
  const Config c = LoadConfigFromString(
      "frontend:\n  matcher: orb\n  patch_size: 9\n  min_ncc: 0.7\n  warp_patch: false\n", "t.yaml");
  EXPECT_EQ(c.frontend.matcher, FrontendMatcher::kOrb);
  EXPECT_EQ(c.frontend.patch_size, 9);
  EXPECT_EQ(c.frontend.min_ncc, 0.7);
  EXPECT_FALSE(c.frontend.warp_patch);
  EXPECT_EQ(ConfigToYaml(LoadConfigFromString(ConfigToYaml(c), "again.yaml")), ConfigToYaml(c));
  try {
    LoadConfigFromString("frontend:\n  matcher: sift\n  patch_size: 10\n  min_ncc: 1.5\n  grid_cols: 0\n", "bad.yaml");
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    std::set<std::string> keys;
    for (const auto& i : e.issues()) keys.insert(i.key);
    for (const char* k : {"frontend.matcher", "frontend.patch_size", "frontend.min_ncc", "frontend.grid_cols"})
      EXPECT_TRUE(keys.count(k)) << k << " not reported: " << e.what();
  }
}

// ------------------------------------------------------------------------------------------
// Real EuRoC frames (V1_01_easy cam0: 95 images, vehicle nearly still).

struct EurocFrames {
  Config config;
  std::vector<ImageStamp> stamps;
  std::vector<cv::Mat> images;
};

EurocFrames LoadEuroc() {
  EurocFrames e;
  const fs::path root = test::DataDir() / "euroc" / "V1_01_easy";
  e.config = LoadConfig(test::SourceDir() / "config" / "euroc.yaml", root);
  e.stamps = ReadImageCsv(root / "mav0/cam0/data.csv", nullptr);
  for (const auto& s : e.stamps)
    e.images.push_back(frontend::LoadGrayImage(root / "mav0/cam0/data" / s.file, e.config.camera.intrinsics));
  return e;
}

TEST(RealDataFrontend, TracksTheRealFramesWithSubPixelConsistency) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy/mav0/cam0");
  const EurocFrames e = LoadEuroc();
  ASSERT_EQ(e.images.size(), 95u);
  frontend::PatchTracker tracker(e.config, "");
  std::map<int64_t, std::vector<Eigen::Vector2d>> track;  // id -> position per image
  const auto first = tracker.ObserveImage(e.stamps[0].t_ns, e.images[0], {}, 30);
  ASSERT_EQ(first.size(), 30u);
  for (const auto& o : first) track[o.id].push_back(o.uv);
  for (size_t k = 1; k < e.images.size(); ++k) {
    std::vector<FeaturePrediction> preds;
    for (const auto& [id, uvs] : track)
      if (uvs.size() == k) preds.push_back({id, uvs.back(), 4.0 * Eigen::Matrix2d::Identity()});
    for (const auto& o : tracker.ObserveImage(e.stamps[k].t_ns, e.images[k], preds, 0))
      if (track.count(o.id) && track[o.id].size() == k) track[o.id].push_back(o.uv);
  }
  std::vector<int64_t> survivors;
  for (const auto& [id, uvs] : track)
    if (uvs.size() == e.images.size()) survivors.push_back(id);
  EXPECT_GE(survivors.size(), 24u) << "of 30 features, tracked through all 95 frames";
  // Drift of each track against the mean image shift of all survivors.
  std::vector<double> residual;
  double max_shift = 0;
  for (size_t k = 1; k < e.images.size(); ++k) {
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (int64_t id : survivors) m += track[id][k] - track[id][0];
    m /= static_cast<double>(survivors.size());
    max_shift = std::max(max_shift, m.norm());
    for (int64_t id : survivors) residual.push_back((track[id][k] - track[id][0] - m).norm());
  }
  double rms = 0;
  for (double r : residual) rms += r * r;
  rms = std::sqrt(rms / static_cast<double>(residual.size()));
  RecordProperty("survivors", static_cast<int>(survivors.size()));
  RecordProperty("drift_rms_px", std::to_string(rms));
  RecordProperty("max_mean_shift_px", std::to_string(max_shift));
  std::cout << "[ measured ] " << survivors.size() << "/30 tracks through 95 frames; drift vs mean shift RMS " << rms
            << " px, 95% " << Quantile(residual, 0.95) << " px; mean image shift up to " << max_shift << " px\n";
  EXPECT_LT(rms, 0.3);
  EXPECT_LT(Quantile(residual, 0.95), 0.6);
}

TEST(RealDataFrontend, ForwardBackwardErrorIsSubPixel) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy/mav0/cam0");
  const EurocFrames e = LoadEuroc();
  const int n = e.config.frontend.patch_size;
  SearchOptions o;
  o.min_ncc = e.config.frontend.min_ncc;
  std::vector<double> fb;
  for (size_t k = 0; k + 1 < e.images.size(); k += 2) {
    const auto kps = frontend::DetectInFreeCells(e.images[k], e.config.frontend.fast_threshold, 8, 6, {}, n, n, 30);
    for (const auto& kp : kps) {
      const Eigen::Vector2d uv(kp.pt.x, kp.pt.y);
      const Eigen::Matrix2d S = 4.0 * Eigen::Matrix2d::Identity();
      const auto fwd = frontend::SearchPatch(e.images[k + 1], frontend::ExtractPatch(e.images[k], uv, n), uv, S, o);
      if (fwd.outcome != SearchOutcome::kMatched) continue;
      const cv::Mat back_patch = frontend::ExtractPatch(e.images[k + 1], fwd.uv, n);
      if (back_patch.empty()) continue;
      const auto bwd = frontend::SearchPatch(e.images[k], back_patch, fwd.uv, S, o);
      if (bwd.outcome == SearchOutcome::kMatched) fb.push_back((bwd.uv - uv).norm());
    }
  }
  ASSERT_GT(fb.size(), 800u);
  std::cout << "[ measured ] forward-backward error over " << fb.size() << " matches: median " << Median(fb)
            << " px, 90% " << Quantile(fb, 0.9) << " px, 99% " << Quantile(fb, 0.99) << " px\n";
  EXPECT_LT(Median(fb), 0.1);
  EXPECT_LT(Quantile(fb, 0.9), 0.3);
}

TEST(RealDataFrontend, FindsWarpedFeaturesWithinHalfAPixel) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy/mav0/cam0");
  const EurocFrames e = LoadEuroc();
  const CameraIntrinsics& cam = e.config.camera.intrinsics;
  const cv::Point2f centre(376, 240);
  struct Case {
    const char* name;
    double angle_deg, scale, dx, dy;
  };
  const Case cases[] = {{"shift", 0, 1.0, 3.3, -2.7},       {"rotate 10", 10, 1.0, 0, 0},
                        {"rotate -25", -25, 1.0, 1.1, 0.4}, {"scale 0.85", 0, 0.85, 0, 0},
                        {"scale 1.2", 0, 1.2, -0.6, 0.9},   {"rotate 15 scale 1.1", 15, 1.1, 2.0, -1.0}};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> off(-2.0, 2.0);
  for (const Case& c : cases) {
    for (size_t frame : {size_t(0), size_t(47)}) {
      cv::Mat M = cv::getRotationMatrix2D(centre, c.angle_deg, c.scale);
      M.at<double>(0, 2) += c.dx;
      M.at<double>(1, 2) += c.dy;
      const cv::Mat warped = Warp(e.images[frame], M);
      frontend::PatchTracker tracker(e.config, "");
      const auto first = tracker.ObserveImage(0, e.images[frame], {}, 30);
      std::vector<FeaturePrediction> preds;
      std::map<int64_t, Eigen::Vector2d> truth;
      for (const auto& o : first) {
        const Eigen::Vector2d t = Apply(M, o.uv);
        if (!cam.InImage(t.x(), t.y(), 12)) continue;
        truth[o.id] = t;
        // Predicted within ±2 px of the truth, with an S whose 3σ ellipse covers that.
        preds.push_back({o.id, t + Eigen::Vector2d(off(rng), off(rng)), 2.5 * 2.5 * Eigen::Matrix2d::Identity()});
      }
      const auto found = tracker.ObserveImage(1, warped, preds, 0);
      std::vector<double> err;
      for (const auto& o : found)
        if (truth.count(o.id)) err.push_back((o.uv - truth[o.id]).norm());
      const double within =
          static_cast<double>(std::count_if(err.begin(), err.end(), [](double x) { return x < 0.5; }));
      std::cout << "[ measured ] " << c.name << " (frame " << frame << "): found " << err.size() << "/" << preds.size()
                << ", median error " << Median(err) << " px, max " << Quantile(err, 1.0) << " px\n";
      EXPECT_GE(err.size(), 0.8 * static_cast<double>(preds.size())) << c.name;
      EXPECT_GE(within, 0.95 * static_cast<double>(err.size())) << c.name;
      EXPECT_LT(Median(err), 0.2) << c.name;
    }
  }
}

TEST(RealDataFrontend, OrbFindsShiftedFeaturesWithoutAPrior) {
  VIF_REQUIRE_DATA_PATH("euroc/V1_01_easy/mav0/cam0");
  const EurocFrames e = LoadEuroc();
  Config c = e.config;
  c.frontend.matcher = FrontendMatcher::kOrb;
  frontend::OrbMatcher orb(c, "");
  cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(376, 240), 12, 1.0);
  M.at<double>(0, 2) += 25;  // far beyond any small search region
  const cv::Mat warped = Warp(e.images[10], M);
  const auto first = orb.ObserveImage(0, e.images[10], {}, 30);
  ASSERT_GE(first.size(), 15u);  // ORB's strongest keypoints leave some of the 8x6 cells empty
  std::vector<FeaturePrediction> preds;
  std::map<int64_t, Eigen::Vector2d> truth;
  for (const auto& o : first) {
    preds.push_back({o.id, o.uv, Eigen::Matrix2d::Identity()});  // "no motion": ignored anyway
    truth[o.id] = Apply(M, o.uv);
  }
  std::vector<double> err;
  for (const auto& o : orb.ObserveImage(1, warped, preds, 0))
    if (truth.count(o.id)) err.push_back((o.uv - truth[o.id]).norm());
  std::cout << "[ measured ] ORB: found " << err.size() << "/" << preds.size()
            << " after a 25 px shift and 12 deg turn, median " << Median(err) << " px\n";
  EXPECT_GE(err.size(), preds.size() / 2);
  EXPECT_LT(Median(err), 1.5);
}

}  // namespace
}  // namespace vif
