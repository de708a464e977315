add_executable(sweep_tests sweep_statistics_test.cc)
target_compile_features(sweep_tests PRIVATE cxx_std_20)
target_link_libraries(sweep_tests PRIVATE stereohil_sweep stereohil_report GTest::gtest_main
  stereohil_core_clock_host)  # last: it resolves what the endpoint and core (linked in by the sweep) ask for
stereohil_host_warnings(sweep_tests)
gtest_discover_tests(sweep_tests DISCOVERY_TIMEOUT 60)
