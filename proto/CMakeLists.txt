# Protobuf schemas shared by every process: policy configs and checkpoints (more later:
# task specs, graphs). Generated once into fdp::proto.
set(FDP_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/fdp/policy_config.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/fdp/checkpoint.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/fdp/graph.proto)
file(GLOB FDP_EXTRA_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/fdp/*.proto)
list(APPEND FDP_PROTOS ${FDP_EXTRA_PROTOS})
list(REMOVE_DUPLICATES FDP_PROTOS)

set(generated)
foreach(p ${FDP_PROTOS})
  get_filename_component(stem ${p} NAME_WE)
  set(out_cc ${PROJECT_BINARY_DIR}/fdp/${stem}.pb.cc)
  set(out_h ${PROJECT_BINARY_DIR}/fdp/${stem}.pb.h)
  add_custom_command(
    OUTPUT ${out_cc} ${out_h}
    COMMAND protobuf::protoc --cpp_out=${PROJECT_BINARY_DIR} -I ${CMAKE_CURRENT_SOURCE_DIR} ${p}
    DEPENDS ${p} protobuf::protoc
    COMMENT "protoc ${stem}.proto")
  list(APPEND generated ${out_cc})
endforeach()

add_library(fdp_proto ${generated})
add_library(fdp::proto ALIAS fdp_proto)
target_include_directories(fdp_proto PUBLIC ${PROJECT_BINARY_DIR})
target_link_libraries(fdp_proto PUBLIC protobuf::libprotobuf)
