# fdp::transport: DDS behind one interface (transport/participant.h), two backends chosen at run
# time. Each backend is its own library so it sees only its vendor's generated "fdp.h".
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)
find_package(OpenSSL REQUIRED)  # Ed25519 module signatures
# The generated message types (idl/), also when FDP_ONLY names transport but not idl.
if(NOT TARGET fdp::idl_fastdds)
  add_subdirectory(${PROJECT_SOURCE_DIR}/idl ${PROJECT_BINARY_DIR}/idl)
endif()

# DDS-Security files (security.h), shared by both backends and the vendor-neutral layer.
fdp_library(transport_security
  SOURCES security.cc
  DEPS fdp::common)
# Where Debian's Cyclone DDS keeps its security plugins (libddsc0debian/ beside libddsc).
get_target_property(fdp_ddsc_location CycloneDDS::ddsc LOCATION)
get_filename_component(fdp_ddsc_dir "${fdp_ddsc_location}" DIRECTORY)

fdp_library(transport_fastdds
  SOURCES fastdds/fastdds_backend.cc
  DEPS fdp::common fdp::transport_security
  PRIVATE_DEPS fdp::idl_fastdds fastrtps)
fdp_library(transport_cyclonedds
  SOURCES cyclonedds/cyclonedds_backend.cc
  DEPS fdp::common fdp::transport_security
  PRIVATE_DEPS fdp::idl_cyclonedds CycloneDDS::ddsc)

fdp_library(transport
  SOURCES participant.cc vendor.cc qos.cc parameter_stream.cc module_signature.cc
  DEPS fdp::common fdp::transport_security
  PRIVATE_DEPS fdp::transport_fastdds fdp::transport_cyclonedds OpenSSL::Crypto)
# Profiles are found in the source tree unless FDP_DDS_PROFILE_DIR says otherwise.
target_compile_definitions(fdp_transport_lib PRIVATE
  FDP_DDS_PROFILE_DIR="${PROJECT_SOURCE_DIR}/deploy/dds")
target_compile_definitions(fdp_transport_cyclonedds_lib PRIVATE
  FDP_CYCLONE_SECURITY_DIR="${fdp_ddsc_dir}/libddsc0debian")
