find_package(GTest REQUIRED)
include(GoogleTest)
if(STEREOHIL_SANITIZE)
  # The sanitizer build compiles the test bodies at -O0: they are assertions, not hot loops, and
  # GCC's code generation for gtest's macros under ASan is most of their compile time
  # (store_test.cc: 22.3 s at -O1, 15.5 s at -O0). The code under test is in the libraries, which
  # keep the flavour's -O1. The last -O on the command line wins.
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-O0>)
endif()
add_subdirectory(protocol)
add_subdirectory(core)
add_subdirectory(endpoint)
add_subdirectory(drivers)
if(STEREOHIL_HOST)
  add_subdirectory(harness)
  # Every board endpoint against protocol/PROTOCOL.md (needs the stub and the transports).
  add_subdirectory(conformance)
  add_subdirectory(stub)
endif()
if(STEREOHIL_FUZZ)
  add_subdirectory(fuzz)
endif()
# The firmware images and the emulated board (skips itself without the cross toolchain/QEMU).
add_subdirectory(board)
