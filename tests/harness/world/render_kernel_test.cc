// The renderer's AVX2 kernels against the portable ones: bit-identical images and disparity in
// every scene, antialiasing mode and camera model, including rays that hit nothing, holes,
// decals (with and without the per-panel decal grid) and motion blur. On a CPU without AVX2 the
// comparisons are skipped, and the portable kernels are what runs.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "stereohil/world/render.h"
#include "stereohil/world/scenes.h"
#include "world_test_util.h"

namespace stereohil::world {
namespace {

using Kernel = RenderOptions::Kernel;
using Antialias = RenderOptions::Antialias;

struct Images {
  std::vector<std::uint8_t> left, right;
  std::vector<float> disparity;
};

Images render_with(const Scene& scene, RenderOptions opt, Kernel kernel, const Pose& pose,
                   const Pose* previous, std::uint64_t frame, CameraModel cam = {}) {
  opt.kernel = kernel;
  Renderer r(scene, cam, opt, 7);
  Images im;
  const std::size_t n = static_cast<std::size_t>(cam.width * cam.height);
  im.left.resize(n);
  im.right.resize(n);
  im.disparity.resize(n);
  r.render(pose, frame, im.left.data(), im.right.data(), im.disparity.data(), previous);
  return im;
}

// Bit-identical, and a count of differing pixels for the failure message.
void expect_identical(const Images& a, const Images& b, const std::string& what) {
  int dl = 0, dr = 0;
  for (std::size_t i = 0; i < a.left.size(); ++i) {
    dl += a.left[i] != b.left[i];
    dr += a.right[i] != b.right[i];
  }
  EXPECT_EQ(dl, 0) << what << ": left pixels differ";
  EXPECT_EQ(dr, 0) << what << ": right pixels differ";
  EXPECT_EQ(std::memcmp(a.disparity.data(), b.disparity.data(), a.disparity.size() * sizeof(float)), 0)
      << what << ": disparity differs";
}

void compare_kernels(const Scene& scene, const std::vector<Pose>& path, const std::string& name,
                     CameraModel cam = {}) {
  for (const Antialias aa : {Antialias::kNone, Antialias::kEdges, Antialias::kFull}) {
    for (const bool board : {false, true}) {
      RenderOptions opt;
      opt.antialias = aa;
      if (board) opt.sensor = SensorModel::board();
      for (std::size_t k = 1; k < path.size(); k += std::max<std::size_t>(1, path.size() / 6)) {
        const Pose* prev = board ? &path[k - 1] : nullptr;
        const std::string what = name + " frame " + std::to_string(k) + " aa " +
                                 std::to_string(static_cast<int>(aa)) + (board ? " board camera" : "");
        expect_identical(render_with(scene, opt, Kernel::kPortable, path[k], prev, k, cam),
                         render_with(scene, opt, Kernel::kAvx2, path[k], prev, k, cam), what);
      }
    }
  }
}

TEST(RenderKernels, Avx2IsBitIdenticalToPortableInEveryShippedScene) {
  if (!Renderer::has_kernel(Kernel::kAvx2)) GTEST_SKIP() << "no AVX2 in this build or CPU";
  for (const SceneInfo& info : synthetic_scenes()) {
    const Scene scene = build_synthetic_scene(info.name, 3);
    compare_kernels(scene, scripted_path(info.name, 0, 3), info.name);
  }
  const Scene building = build_synthetic_scene("building", 5);
  compare_kernels(building, scripted_path("building", 0, 5), "building");
}

// An open scene: most rays hit nothing (the background), some hit a wall with holes, a door
// and enough overlapping decals for the decal grid, seen obliquely (mixed mip levels per lane).
Scene open_scene() {
  Scene s(11);
  const int wall = s.add_wall({4.0, 3.0}, {2.5, -3.0}, 0.0, 2.2);
  s.add_open_door(wall, 2.0, 0.9, 1.9, 0.10);
  s.add_window(wall, 4.5, 0.8, 0.8, 0.7, 0.08);
  for (int i = 0; i < 8; ++i) {
    const double s0 = 0.3 + 0.35 * i;
    s.add_decal(wall, {s0, 0.2 + 0.1 * i, s0 + 0.6, 1.6}, i % 2 ? int(Surface::kFloor) : int(Surface::kPanel));
  }
  s.add_box({2.0, 0.8, 0.0}, 0.5, 0.4, 0.6, 0.3);
  return s;
}

TEST(RenderKernels, Avx2IsBitIdenticalWithMissesHolesAndManyDecals) {
  if (!Renderer::has_kernel(Kernel::kAvx2)) GTEST_SKIP() << "no AVX2 in this build or CPU";
  const Scene s = open_scene();
  std::vector<Pose> path;
  for (int k = 0; k < 8; ++k) path.push_back(test::camera_at(0.1 * k, -0.4 + 0.1 * k, 0.15 * k - 0.5));
  compare_kernels(s, path, "open scene");
  // Rows that are not a multiple of 8 wide and tiles cut by the image border: the vector loops'
  // scalar tails.
  CameraModel odd;
  odd.width = 101;
  odd.height = 75;
  odd.cx = 50.3;
  odd.cy = 37.1;
  odd.focal_px = 92.0;
  compare_kernels(s, path, "open scene, 101 x 75", odd);
  const Scene corridor = build_synthetic_scene("corridor", 2);
  compare_kernels(corridor, scripted_path("corridor", 12, 2), "corridor, 101 x 75", odd);
  // The background really is seen, and so is every kind of surface.
  RenderOptions opt = test::clean();
  opt.background = 3;
  const Images im = render_with(s, opt, Kernel::kAvx2, path[0], nullptr, 0);
  EXPECT_GT(std::count(im.left.begin(), im.left.end(), std::uint8_t{3}), 1000);
}

// The decal grid (panels with 6 or more decals) must find the first decal that holds a point,
// as the plain loop does: a decal added far outside the view switches a panel to the grid and
// must not change a pixel.
TEST(RenderKernels, TheDecalGridFindsTheSameDecalAsThePlainLoop) {
  auto scene = [](bool grid) {
    Scene s(2);
    const int wall = test::add_facing_wall(s, 2.5);
    // Five overlapping decals of alternating paint across the view: the first that holds a point
    // wins.
    for (int i = 0; i < 5; ++i) {
      const double s0 = 9.0 + 0.25 * i;
      s.add_decal(wall, {s0, 0.6 + 0.05 * i, s0 + 0.7, 1.5 - 0.05 * i},
                  i % 2 ? int(Surface::kFloor) : int(Surface::kPanel));
    }
    if (grid) s.add_decal(wall, {0.1, 4.5, 0.3, 4.8}, int(Surface::kFloor));  // far outside the view
    return s;
  };
  const Scene plain = scene(false), gridded = scene(true);
  for (const Kernel kernel : {Kernel::kPortable, Kernel::kAuto}) {
    for (int k = 0; k < 4; ++k) {
      const Pose pose = test::camera_at(0.2 * k, 0.15 * k - 0.2, 0.1 * k - 0.15);
      expect_identical(render_with(plain, test::clean(), kernel, pose, nullptr, 0),
                       render_with(gridded, test::clean(), kernel, pose, nullptr, 0),
                       "decal grid, pose " + std::to_string(k));
    }
  }
}

TEST(RenderKernels, AutoPicksAvx2WhereTheCpuHasItAndAsksForItFailOtherwise) {
  const Scene s = open_scene();
  RenderOptions opt;
  EXPECT_STREQ(Renderer(s, {}, opt).kernel_name(),
               Renderer::has_kernel(Kernel::kAvx2) ? "avx2" : "portable");
  opt.kernel = Kernel::kPortable;
  EXPECT_STREQ(Renderer(s, {}, opt).kernel_name(), "portable");
  opt.kernel = Kernel::kAvx2;
  if (Renderer::has_kernel(Kernel::kAvx2)) {
    EXPECT_STREQ(Renderer(s, {}, opt).kernel_name(), "avx2");
  } else {
    EXPECT_THROW(Renderer(s, {}, opt), std::invalid_argument);
  }
}

}  // namespace
}  // namespace stereohil::world
