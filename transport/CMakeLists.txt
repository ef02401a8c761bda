# fdp::transport: DDS behind one interface (transport/participant.h), two backends chosen at run
# time. Each backend is its own library so it sees only its vendor's generated "fdp.h".
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)
# The generated message types (idl/), also when FDP_ONLY names transport but not idl.
if(NOT TARGET fdp::idl_fastdds)
  add_subdirectory(${PROJECT_SOURCE_DIR}/idl ${PROJECT_BINARY_DIR}/idl)
endif()

fdp_library(transport_fastdds
  SOURCES fastdds/fastdds_backend.cc
  DEPS fdp::common
  PRIVATE_DEPS fdp::idl_fastdds fastrtps)
fdp_library(transport_cyclonedds
  SOURCES cyclonedds/cyclonedds_backend.cc
  DEPS fdp::common
  PRIVATE_DEPS fdp::idl_cyclonedds CycloneDDS::ddsc)

fdp_library(transport
  SOURCES participant.cc vendor.cc qos.cc parameter_stream.cc
  DEPS fdp::common
  PRIVATE_DEPS fdp::transport_fastdds fdp::transport_cyclonedds)
# Profiles are found in the source tree unless FDP_DDS_PROFILE_DIR says otherwise.
target_compile_definitions(fdp_transport_lib PRIVATE
  FDP_DDS_PROFILE_DIR="${PROJECT_SOURCE_DIR}/deploy/dds")
