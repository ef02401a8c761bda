# Transport tests: real DDS participants on both vendors, real processes (fdp_transport_probe).
fdp_library(transport_test_support
  SOURCES child_process.cc pki.cc
  DEPS fdp::common)
target_compile_definitions(fdp_transport_test_support_lib PRIVATE
  FDP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

fdp_executable(fdp_transport_probe
  SOURCES probe_main.cc
  DEPS fdp::transport fdp::common)

fdp_test(fdp_transport_unit_test
  SOURCES transport_unit_test.cc parameter_stream_test.cc module_signature_test.cc
  DEPS fdp::transport
  TIMEOUT 60)

fdp_test(fdp_transport_test
  SOURCES transport_test.cc
  DEPS fdp::transport fdp::transport_test_support
  TIMEOUT 60)
target_compile_definitions(fdp_transport_test PRIVATE
  FDP_TRANSPORT_PROBE="$<TARGET_FILE:fdp_transport_probe>")
add_dependencies(fdp_transport_test fdp_transport_probe)

fdp_test(fdp_transport_security_test
  SOURCES security_test.cc
  DEPS fdp::transport fdp::transport_test_support
  TIMEOUT 120)
target_compile_definitions(fdp_transport_security_test PRIVATE
  FDP_TRANSPORT_PROBE="$<TARGET_FILE:fdp_transport_probe>")
add_dependencies(fdp_transport_security_test fdp_transport_probe)
