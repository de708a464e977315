find_package(CLI11 REQUIRED)
add_executable(stereohil main.cc run_command.cc runs_command.cc vision_command.cc record_command.cc plot_command.cc
  png_output.cc gate_commands.cc sweep_command.cc overlay_command.cc export_command.cc remote_run.cc
  boards_command.cc world_command.cc import_command.cc doorset_command.cc)
target_compile_features(stereohil PRIVATE cxx_std_20)
target_compile_definitions(stereohil PRIVATE
  STEREOHIL_VERSION="${PROJECT_VERSION}" STEREOHIL_GIT_SHA="${STEREOHIL_GIT_SHA}")
target_link_libraries(stereohil PRIVATE
  stereohil_run stereohil_serve stereohil_check stereohil_compare stereohil_sweep stereohil_report stereohil_replay
  stereohil_plot stereohil_overlay stereohil_export stereohil_protocol_json stereohil_source stereohil_store
  stereohil_recording stereohil_world stereohil_doorset
  stereohil_transport stereohil_core CLI11::CLI11 fmt::fmt ${OpenCV_LIBS}
  # The core's clock backend last: it resolves what the endpoint and core libraries ask for.
  stereohil_core_clock_host)
target_include_directories(stereohil PRIVATE ${OpenCV_INCLUDE_DIRS})
stereohil_host_warnings(stereohil)
