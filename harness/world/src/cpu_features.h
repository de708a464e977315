// Whether the running CPU can execute the world's AVX2 kernels (render_avx2.cc, sensor_avx2.cc).
// Private to the world module; false on builds for other architectures.
#pragma once

namespace stereohil::world::detail {

bool cpu_has_avx2();

}  // namespace stereohil::world::detail
