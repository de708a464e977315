// Prints the core's static memory by component (what `stereohil show` will compare on a board).
#include <cstdio>

#include "stereohil/core/pipeline.h"

int main() {
  const stereohil::core::MemoryReport m = stereohil::core::memory_report();
  std::printf("component        bytes\n");
  std::printf("disparity_map    %zu\n", m.disparity_map);
  std::printf("stereo_workspace %zu\n", m.stereo_workspace);
  std::printf("droplet_table    %zu\n", m.droplet_table);
  std::printf("droplet_state    %zu\n", m.droplet_state);
  std::printf("controller       %zu\n", m.controller);
  std::printf("prng             %zu\n", m.prng);
  std::printf("params           %zu\n", m.params);
  std::printf("gate_stats       %zu\n", m.gate_stats);
  std::printf("gate_workspace   %zu\n", m.gate_workspace);
  std::printf("pipeline_total   %zu (limit 65536, frame buffers excluded)\n", m.pipeline_total);
  return m.pipeline_total <= 64u * 1024u ? 0 : 1;
}
