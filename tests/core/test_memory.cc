#include <gtest/gtest.h>

#include <cstdio>

#include "stereohil/core/pipeline.h"

namespace stereohil::core {
namespace {

TEST(MemoryReport, CoreStaticMemoryWithin64KiB) {
  const MemoryReport m = memory_report();
  std::printf("core static memory (bytes), frame buffers excluded:\n");
  std::printf("  disparity map    %6zu\n", m.disparity_map);
  std::printf("  stereo workspace %6zu\n", m.stereo_workspace);
  std::printf("  droplet table    %6zu\n", m.droplet_table);
  std::printf("  droplet state    %6zu\n", m.droplet_state);
  std::printf("  controller       %6zu\n", m.controller);
  std::printf("  prng             %6zu\n", m.prng);
  std::printf("  params           %6zu\n", m.params);
  std::printf("  gate stats       %6zu\n", m.gate_stats);
  std::printf("  Pipeline total   %6zu\n", m.pipeline_total);
  EXPECT_EQ(m.disparity_map, kPixels * 2);
  EXPECT_EQ(m.droplet_table, (kWidth + kHeight) * 2u);  // separable: a column and a row table
  EXPECT_LE(m.pipeline_total, 64u * 1024u);
  EXPECT_EQ(m.stereo_workspace, (5u * kWidth * 20u) + (kWidth * 20u * 2u));
  EXPECT_GE(m.pipeline_total, m.disparity_map + m.stereo_workspace + m.droplet_table + m.controller + m.params);
}

}  // namespace
}  // namespace stereohil::core
