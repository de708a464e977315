#include "stereohil/replay/run_data.h"

#include "stereohil/board_spec.h"
#include "stereohil/world/closed_loop.h"

namespace stereohil::replay {
namespace {

template <class Row>
const Row* lookup(const std::map<std::int64_t, std::size_t>& at, const std::vector<Row>& rows, std::int64_t seq) {
  const auto it = at.find(seq);
  return it == at.end() ? nullptr : &rows[it->second];
}

}  // namespace

void RunData::index() {
  frame_at_.clear();
  control_at_.clear();
  pose_at_.clear();
  truth_at_.clear();
  gates_at_.clear();
  for (std::size_t i = 0; i < frames.size(); ++i) frame_at_[frames[i].frame_seq] = i;
  for (std::size_t i = 0; i < controls.size(); ++i) control_at_[controls[i].frame_seq] = i;
  for (std::size_t i = 0; i < trajectory.size(); ++i) pose_at_[trajectory[i].frame_seq] = i;
  for (std::size_t i = 0; i < truth.size(); ++i) truth_at_[truth[i].frame_seq] = i;
  for (std::size_t i = 0; i < gates.size(); ++i) gates_at_.emplace(gates[i].frame_seq, i);
}

const store::FrameRow* RunData::frame(std::int64_t seq) const { return lookup(frame_at_, frames, seq); }
const store::ControlRow* RunData::control(std::int64_t seq) const { return lookup(control_at_, controls, seq); }
const store::TrajectoryRow* RunData::pose(std::int64_t seq) const { return lookup(pose_at_, trajectory, seq); }
const store::FrameTruthRow* RunData::truth_of(std::int64_t seq) const { return lookup(truth_at_, truth, seq); }

std::vector<const store::GateRow*> RunData::gates_of(std::int64_t seq) const {
  std::vector<const store::GateRow*> out;
  const auto [a, b] = gates_at_.equal_range(seq);
  for (auto it = a; it != b; ++it) {
    if (!gates[it->second].is_door) out.push_back(&gates[it->second]);
  }
  return out;
}

const store::GateRow* RunData::door_of(std::int64_t seq) const {
  const auto [a, b] = gates_at_.equal_range(seq);
  for (auto it = a; it != b; ++it) {
    if (gates[it->second].is_door) return &gates[it->second];
  }
  return nullptr;
}

double RunData::time_s(std::int64_t seq) const {
  if (const auto* p = pose(seq)) return p->t_s;
  // The camera's clock: frame k was taken k periods after the first, whatever rate it was sent at.
  return static_cast<double>(seq) * board::kFramePeriodS;
}

const char* flight_state_name(int state) { return world::flight_state_name(state); }

RunData load_run_data(store::Store& store, std::int64_t run_id) {
  RunData d;
  d.report = report::load_report(store, run_id);
  d.frames = store.frames(run_id);
  d.gates = store.gates(run_id);
  d.controls = store.controls(run_id);
  d.trajectory = store.trajectory(run_id);
  d.truth = store.frame_truth(run_id);
  d.index();
  return d;
}

}  // namespace stereohil::replay
