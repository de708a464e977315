// Closed-loop flights with the board in the loop (docs/DESIGN.md "Honest simulation"): the renderer driven by the vehicle
// model, which obeys the board's results, with mission bookkeeping.
//
// Lockstep protocol (what the harness does each frame):
//   while (!world.done()) {
//     const ClosedLoopFrame& f = world.render();   // images at the vehicle's current pose
//     if (f.reset_board) { ...optional: RESET + CONFIGURE the board... }
//     send f.frame to the board;  wait for its result;
//     if (got result) world.apply(result); else world.apply_lost();
//   }
//   world.outcome(), world.trajectory()
// apply() takes ControlOutput::turn_rate_rps (vehicle.h) and advances the world by one frame
// period: the command computed from frame k is flown between frames k and k+1.
//
// Re-launches: scenarios with several attempts (gate, double-gate) put the vehicle back at a
// new start pose after each attempt and flag that frame attempt_start (and reset_board for every
// attempt after the first). A harness that can should reset the board's state before sending it.
// One that cannot loses nothing but time: the vehicle is held at the start ("in the pilot's
// hand", held = true, not flying, no draughts) until a result reports the state machine in
// EXPLORE or TRACK_DOOR again (i.e. out of a leftover TRAVERSE/OFFSET), at most max_hold_s.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "stereohil/protocol/messages.h"
#include "stereohil/world/render.h"
#include "stereohil/world/scene.h"
#include "stereohil/world/scene_file.h"
#include "stereohil/world/scenes.h"
#include "stereohil/world/vehicle.h"

namespace stereohil::world {

struct ScenarioInfo {
  std::string name;
  std::string description;
};
// The shipped scenes with a mission (double-gate, gate, two-rooms) and the procedural building.
const std::vector<ScenarioInfo>& closed_loop_scenarios();

// The scenario's world alone (same geometry and textures as the flight), e.g. to plot a stored
// run. The scenario may be a FILE.json. Throws std::invalid_argument for an unknown name.
Scene build_scenario_scene(const std::string& scenario, std::uint32_t seed);

enum class EndReason : std::uint8_t {
  kNone = 0,       // still flying
  kPassage,        // flew through the gate (gate scenarios)
  kCollision,      // touched a wall, box, floor, ceiling or a door's frame
  kFalseDoor,      // flew into a window, closed door or picture frame (a door that isn't)
  kTimeout,        // attempt time limit
  kMissionTime,    // mission time limit (traversal missions)
};
const char* to_string(EndReason r);
// The name a flight state (proto::FlightState's value) has in attempt records and exports:
// EXPLORE, TRACK_DOOR, TRAVERSE, OFFSET; "none" for any other value.
const char* flight_state_name(int state);

struct AttemptRecord {
  int index = 0;
  EndReason reason = EndReason::kNone;
  std::size_t first_frame = 0;  // frame index of the attempt's first (held) frame
  std::size_t last_frame = 0;   // last frame rendered in the attempt
  double flight_time_s = 0;     // flying time (holds excluded)
  Pose start, end;
  std::string object;           // what was passed or hit (object name), empty for timeouts
  // What kind of thing that was: wall, floor, ceiling, box (furniture, clutter, door leaves, gate
  // posts) or a frame's kind (open_door, gate, closed_door, window, picture); empty for timeouts.
  std::string object_kind;
  // The flight state the board reported in its last result of the attempt (EXPLORE, TRACK_DOOR,
  // TRAVERSE, OFFSET); empty when no result arrived. Together with the two above: how it ended.
  std::string board_state;
  int passages = 0;             // door / gate passages in this attempt
  int traversals = 0;           // room-to-room traversals in this attempt (two-rooms)
};

struct MissionOutcome {
  std::string scenario;
  std::uint32_t seed = 0;
  bool done = false;
  int attempts = 0;        // started attempts (two-rooms: one flight)
  int passages = 0;        // gate or door passages
  int collisions = 0;
  int false_doors = 0;
  int timeouts = 0;        // attempt timeouts and the mission time limit
  int traversals = 0;      // two-rooms: entries into the other room (gate scenarios: = passages)
  double time_s = 0;       // simulated time, holds included
  double flight_time_s = 0;
  std::size_t frames = 0;  // frames applied
  std::size_t lost_results = 0;
  EndReason end_reason = EndReason::kNone;  // of the last finished attempt
  std::vector<AttemptRecord> attempt_log;
};

struct TrajectoryPoint {
  std::size_t frame = 0;
  double t_s = 0;
  Vec3 position;
  double yaw = 0;
  int attempt = 0;
  bool held = false;
  int state = -1;           // proto::FlightState reported for this frame, -1 = no result
  double command_rps = 0;   // turn-rate command in force after this frame
};
using Trajectory = std::vector<TrajectoryPoint>;

// The mission itself comes from the scene file (scene_file.h: Mission); tests and tools may
// override parts of it here (the harness overrides nothing, so a (scenario, seed) pair names one
// flight).
struct ScenarioOptions {
  VehicleParams vehicle;
  RenderOptions render;
  std::optional<int> attempts;
  std::optional<double> attempt_timeout_s;
  std::optional<double> start_heading_max_rad;
  std::optional<double> mission_time_s;
  // Longest hold in the pilot's hand at a re-launch (header comment).
  double max_hold_s = 10.0;
};

struct ClosedLoopFrame {
  std::size_t index = 0;     // frame index in the run
  double t_s = 0;            // simulated time of the frame
  int attempt = 0;
  bool attempt_start = false;
  bool reset_board = false;  // see the header comment
  bool held = false;
  double imu_heading_rad = 0;  // the autopilot's IMU heading (vehicle.h), unwrapped: sent to the board
  RenderedPair frame;         // images + truth (pose, frames, obstacle distance, disparity)
};

class ClosedLoopWorld {
 public:
  // Throws std::invalid_argument for an unknown scenario.
  ClosedLoopWorld(const std::string& scenario, std::uint32_t seed, ScenarioOptions options = {});
  ~ClosedLoopWorld();
  ClosedLoopWorld(const ClosedLoopWorld&) = delete;
  ClosedLoopWorld& operator=(const ClosedLoopWorld&) = delete;

  bool done() const { return done_; }
  // The frame at the current state (rendered once per step; repeated calls return the same).
  // Throws std::logic_error when done().
  const ClosedLoopFrame& render();
  // The board's result for the frame last rendered: flies its turn-rate command for one frame
  // period. frame_seq is not interpreted (the harness pairs frames and results).
  void apply(const proto::Result& result);
  // No result for the frame (lost / timed out): the last command stays in force.
  void apply_lost();

  MissionOutcome outcome() const;
  const Trajectory& trajectory() const { return trajectory_; }
  const Scene& scene() const { return *scene_; }
  const std::string& scenario() const { return scenario_; }
  std::uint32_t seed() const { return seed_; }
  const ScenarioOptions& options() const { return opt_; }
  const Mission& mission() const { return mission_; }
  const Vehicle& vehicle() const { return *vehicle_; }
  std::size_t frame_index() const { return frame_; }
  // Start poses of the attempts (gate attempts: mission().attempts of them; traversals: one).
  const std::vector<Pose>& start_poses() const { return starts_; }

 private:
  void step(const proto::Result* result);
  void begin_attempt(int index);
  void end_attempt(EndReason reason, const std::string& object, const std::string& object_kind);
  int room_of(Vec3 p) const;

  std::string scenario_;
  std::uint32_t seed_;
  ScenarioOptions opt_;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Vehicle> vehicle_;
  Mission mission_;
  bool multi_attempt_ = false;
  std::vector<Pose> starts_;

  bool done_ = false;
  std::size_t frame_ = 0;
  double t_ = 0;
  bool rendered_ = false;
  ClosedLoopFrame current_;
  Trajectory trajectory_;
  MissionOutcome out_;

  // current attempt
  int attempt_ = 0;
  bool held_ = true;
  bool attempt_start_ = true;
  double hold_s_ = 0;
  double flight_s_ = 0;
  AttemptRecord rec_;
  int pending_passage_ = -1;  // frame index of a door plane just crossed inside its opening
  // Motion blur (from Vehicle::motion_reference) only while the vehicle flies: held in the hand
  // or just re-launched, the camera is still.
  bool moving_ = false;
  int last_room_ = 0;
};

}  // namespace stereohil::world
