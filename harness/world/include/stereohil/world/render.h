// Ray-cast stereo renderer with exact ground truth.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stereohil/frame/stereo_frame.h"
#include "stereohil/world/camera.h"
#include "stereohil/world/scene.h"
#include "stereohil/world/sensor.h"

namespace stereohil::world {

struct RenderOptions {
  // kEdges: one ray per pixel, plus a 2x2 supersample wherever neighbouring pixels see different
  // surfaces or paint (geometric edges anti-aliased like a real sensor's pixel area; textures are
  // pre-filtered by mip-mapping anyway). kFull: 2x2 everywhere. kNone: one ray per pixel.
  enum class Antialias : std::uint8_t { kNone, kEdges, kFull };
  Antialias antialias = Antialias::kEdges;
  // The camera model applied after shading (sensor.h); noise, gain and misalignment are seeded by
  // (seed, frame, camera). The default is SensorModel::ideal(): pixel noise sigma 1, nothing else.
  SensorModel sensor;
  // Gray value of rays that hit nothing (open scenes only; every scenario is closed).
  std::uint8_t background = 128;
  // The ray-trace and shading loops: kPortable (scalar C++), kAvx2 (8 rays at a time; x86-64
  // with AVX2 only), kAuto (AVX2 where the CPU has it). Images are bit-identical under all three.
  enum class Kernel : std::uint8_t { kAuto, kPortable, kAvx2 };
  Kernel kernel = Kernel::kAuto;
};

// Truth of one frame object (door, gate or distractor) in the LEFT image.
struct ObjectTruth {
  int frame = -1;  // index into Scene::frames()
  FrameKind kind = FrameKind::kOpenDoor;
  std::string name;
  // Centre line of the frame bars (what the core reports, docs/DESIGN.md "Snake-gate"), TL, TR, BR, BL in pixels
  // (origin at the top-left pixel centre). For 3-sided frames BL/BR are the posts' bottom ends.
  // Only meaningful when in_front.
  std::array<std::array<double, 2>, 4> corners{};
  bool in_front = false;  // all four corners in front of the camera
  bool in_view = false;   // ... and inside the image
  double visible = 0;     // share of centre-line samples on the image and not occluded (0..1)
  double distance_m = 0;  // left camera to the centre of the opening
  // Core conventions (snake_gate.h), from the corners: centre, half sizes and angles.
  double cx = 0, cy = 0, half_width = 0, half_height = 0;
  double bearing_rad = 0, elevation_rad = 0, width_rad = 0, height_rad = 0;
};

struct Truth {
  Pose pose;
  std::vector<ObjectTruth> frames;  // every frame object of the scene, in Scene::frames() order
  // Nearest obstacle straight ahead (horizontal, along the heading) within the vehicle's width
  // (2 x 0.14 m); +infinity when nothing is within 30 m. Door openings do not count.
  double obstacle_distance_m = 0;
  // Left-image disparity, px (f * B / Z of the surface seen at each pixel centre), row-major
  // 128 x 96; 0 where the ray hits nothing.
  std::vector<float> disparity;
};

struct RenderedPair {
  std::vector<std::uint8_t> left, right;  // 128 x 96 gray, row-major
  Truth truth;
};

// KITTI convention: uint16 value = round(d * 256), 0 = unknown.
std::vector<std::uint16_t> disparity_to_kitti(const std::vector<float>& disparity);

// Obstacle distance ahead for a vehicle at `pose` (see Truth::obstacle_distance_m).
double obstacle_distance(const Scene& scene, const Pose& pose, double half_width_m = 0.14,
                         double max_range_m = 30.0);

// Truth of the frame objects seen from `pose` (no disparity).
std::vector<ObjectTruth> object_truth(const Scene& scene, const CameraModel& cam, const Pose& pose);

// The doors the board is asked to find in a rendered frame: open doors and gates in front of the
// camera with at least 30 % of their centre line visible. One must be detected when it is wholly
// in the image and at least half visible; a door less visible than that may be reported or not.
std::vector<frame::DoorTruth> doors_to_detect(const Truth& truth);
// The truth that travels with a rendered pair: those doors and the disparity (KITTI convention).
frame::FrameTruth frame_truth(const Truth& truth);
// The rendered pair as the data path carries it, stamped with the frame's simulated time.
frame::StereoFrame to_stereo_frame(const RenderedPair& pair, double t_s);

class Renderer {
 public:
  // The scene must outlive the renderer and must not change while it is used. Not thread-safe
  // (scratch memory); use one renderer per thread. seed drives the sensor model only.
  // Throws std::invalid_argument for a sensor model out of range (SensorModel::validate) or a
  // kernel this build or CPU cannot run (has_kernel).
  Renderer(const Scene& scene, CameraModel cam = {}, RenderOptions options = {},
           std::uint32_t seed = 1);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders both images (width * height bytes each) and, when disparity != nullptr, the left
  // disparity truth (width * height floats). frame_index seeds the sensor model, so the same
  // (pose, previous, frame_index, seed) gives bit-identical images. previous: the pose one frame
  // period earlier, from which the motion blur takes the image motion over the exposure (null:
  // the camera is still). Truth is geometric, of the left camera at `pose` (the middle of the
  // exposure), and the same under every sensor model.
  void render(const Pose& pose, std::uint64_t frame_index, std::uint8_t* left,
              std::uint8_t* right, float* disparity = nullptr, const Pose* previous = nullptr);

  // Images plus all truth.
  RenderedPair render_frame(const Pose& pose, std::uint64_t frame_index,
                            const Pose* previous = nullptr);

  // Whether this build and CPU can run `kernel` (kAuto and kPortable always can); the
  // constructor throws std::invalid_argument for one that cannot.
  static bool has_kernel(RenderOptions::Kernel kernel);
  // The kernels in use: "portable" or "avx2".
  const char* kernel_name() const;

  const CameraModel& camera() const { return cam_; }
  const RenderOptions& options() const { return opt_; }
  const Scene& scene() const { return scene_; }

 private:
  struct Impl;
  const Scene& scene_;
  CameraModel cam_;
  RenderOptions opt_;
  std::uint32_t seed_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stereohil::world
