# The core's door detector on the hard door set (harness/world door_set.h).
add_library(stereohil_doorset STATIC src/doorset.cc)
target_include_directories(stereohil_doorset PUBLIC include)
target_compile_features(stereohil_doorset PUBLIC cxx_std_20)
target_link_libraries(stereohil_doorset PUBLIC stereohil_world stereohil_core nlohmann_json::nlohmann_json
  PRIVATE stereohil_frame stereohil_stats)
stereohil_host_warnings(stereohil_doorset)
