// `stereohil record SOURCE -o DIR`: any source written as a recording, with its ground truth.
// A closed-loop source needs a board to close the loop; the firmware core runs in-process for it.
#include <cstdio>
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <memory>

#include "cli.h"
#include "stereohil/core/pipeline.h"
#include "stereohil/recording/writer.h"
#include "stereohil/session/source.h"

namespace stereohil::cli {

int record_command(const RecordArgs& args) {
  std::unique_ptr<session::FrameSource> source;
  try {
    source = session::open_source(args.source);
  } catch (const session::SourceError& e) {
    throw InputError(e.what());
  }
  if (source->closed_loop() && args.stride != 1) {
    throw UsageError("--stride: a closed-loop source has to be flown frame by frame");
  }
  // Stored and scripted sources: one pass, every stride-th frame, at most --frames of them.
  const std::size_t pass = (source->size() + args.stride - 1) / args.stride;
  const std::size_t limit = args.frames != 0 ? args.frames : pass;
  if (limit == 0 && !source->closed_loop()) throw InputError("--source " + args.source + ": no frames");

  recording::RecordingInfo info;
  info.name = std::filesystem::path(args.out).filename().string();
  if (info.name.empty()) info.name = std::filesystem::path(args.out).parent_path().filename().string();
  info.description = "written by stereohil record from " + args.source;
  info.rate_hz = (source->native_rate_hz() > 0 ? source->native_rate_hz() : 26.0) / static_cast<double>(args.stride);
  info.source = {{"spec", args.source}, {"content_hash", source->content_hash()}, {"stride", args.stride},
                 {"stereohil_version", STEREOHIL_VERSION}, {"git_sha", STEREOHIL_GIT_SHA}};
  std::unique_ptr<recording::RecordingWriter> writer;
  try {
    writer = std::make_unique<recording::RecordingWriter>(args.out, info);
  } catch (const recording::RecordingError& e) {
    throw InputError(e.what());
  }

  auto pipeline = std::make_unique<core::Pipeline>();
  if (source->closed_loop()) pipeline->configure(core::Params{});
  auto result = std::make_unique<proto::Result>();
  std::int64_t last_t = -1;
  std::size_t i = 0;
  for (; source->closed_loop() ? (!source->finished() && (args.frames == 0 || i < args.frames)) : i < limit; ++i) {
    const session::SourceFrame& f = source->frame(source->closed_loop() ? i : i * args.stride);
    recording::StereoFrame out;
    out.left = f.left;
    out.right = f.right;
    // A looped source repeats its timestamps; a recording's must increase.
    out.t_ns = f.t_ns > last_t ? f.t_ns : last_t + 38461538;
    last_t = out.t_ns;
    if (f.truth.is_object()) {
      recording::FrameTruth truth;
      for (const auto& d : f.truth.value("doors", nlohmann::json::array())) {
        recording::DoorTruth door;
        for (std::size_t c = 0; c < 4; ++c) {
          door.corners[c] = {d["corners"][c][0].get<float>(), d["corners"][c][1].get<float>()};
        }
        door.in_view = d.value("in_view", true);
        truth.doors.push_back(door);
      }
      out.truth = truth;
    }
    if (source->closed_loop()) {
      if (f.reset_board) pipeline->reset();
      *result = proto::Result{};
      pipeline->process(f.left.data(), f.right.data(), result.get());
      source->on_result(i, result.get());
    }
    try {
      writer->add(out, f.truth_disparity);
    } catch (const recording::RecordingError& e) {
      throw InputError(e.what());
    }
  }
  nlohmann::json provenance = info.source;
  provenance["frames"] = i;
  if (source->closed_loop()) provenance["closed_loop_board"] = "firmware core in-process (stereohil record)";
  const nlohmann::json evaluation = source->evaluation();
  if (!evaluation.is_null()) provenance["evaluation"] = evaluation;
  writer->set_source(provenance);
  const recording::Recording written = writer->finish();
  if (args.json) {
    std::cout << nlohmann::json{{"dir", args.out}, {"frames", written.size()}, {"content_hash", written.content_hash()}}.dump()
              << std::endl;
  } else {
    std::printf("recorded %zu frames of %s to %s (content hash %s)\n", written.size(), args.source.c_str(),
                args.out.c_str(), written.content_hash().c_str());
  }
  return 0;
}

}  // namespace stereohil::cli
