add_executable(world_tests
  camera_truth_test.cc
  render_test.cc
  render_kernel_test.cc
  vehicle_test.cc
  closed_loop_test.cc
  scenes_test.cc
  scene_file_test.cc
  sensor_test.cc
  core_in_loop_test.cc
  door_set_test.cc
)
target_compile_features(world_tests PRIVATE cxx_std_20)
target_link_libraries(world_tests PRIVATE stereohil::world opencv_core GTest::gtest GTest::gtest_main)
# The firmware core in the loop: proves the renderer makes images the core can see.
if(TARGET stereohil_core AND TARGET stereohil_core_clock_fake)
  target_link_libraries(world_tests PRIVATE stereohil_core stereohil_core_clock_fake)
  target_compile_definitions(world_tests PRIVATE STEREOHIL_WORLD_HAVE_CORE=1)
endif()
target_compile_definitions(world_tests PRIVATE STEREOHIL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
stereohil_host_warnings(world_tests)
gtest_discover_tests(world_tests DISCOVERY_TIMEOUT 60)
