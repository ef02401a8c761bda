# DDS message types, defined once in fdp.idl and generated at build time for each vendor:
#   fdp::idl_fastdds     fastddsgen -replace -d OUT fdp.idl   (no -typeobject, no -typeros2)
#   fdp::idl_cyclonedds  idlc -o OUT fdp.idl
# Both name the types fdp::msg::<Name> on the wire. Each target exposes only its own output
# folder (both generators write "fdp.h"), so a translation unit sees one vendor's types.
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(CycloneDDS REQUIRED)
find_program(FDP_FASTDDSGEN fastddsgen REQUIRED)
if(TARGET CycloneDDS::idlc)
  set(FDP_IDLC $<TARGET_FILE:CycloneDDS::idlc>)
else()
  find_program(FDP_IDLC idlc REQUIRED)
endif()

set(idl ${CMAKE_CURRENT_SOURCE_DIR}/fdp.idl)
set(fast_out ${CMAKE_CURRENT_BINARY_DIR}/fastdds)
set(cyclone_out ${CMAKE_CURRENT_BINARY_DIR}/cyclonedds)
set(fast_files ${fast_out}/fdp.h ${fast_out}/fdp.cxx ${fast_out}/fdpPubSubTypes.h
               ${fast_out}/fdpPubSubTypes.cxx)
set(cyclone_files ${cyclone_out}/fdp.h ${cyclone_out}/fdp.c)

add_custom_command(
  OUTPUT ${fast_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${fast_out}
  COMMAND ${FDP_FASTDDSGEN} -replace -d ${fast_out} ${idl}
  DEPENDS ${idl}
  COMMENT "fastddsgen fdp.idl"
  VERBATIM)
add_custom_command(
  OUTPUT ${cyclone_files}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_out}
  COMMAND ${FDP_IDLC} -o ${cyclone_out} ${idl}
  DEPENDS ${idl}
  COMMENT "idlc fdp.idl"
  VERBATIM)

add_library(fdp_idl_fastdds STATIC ${fast_out}/fdp.cxx ${fast_out}/fdpPubSubTypes.cxx)
add_library(fdp::idl_fastdds ALIAS fdp_idl_fastdds)
target_include_directories(fdp_idl_fastdds PUBLIC ${fast_out})
target_link_libraries(fdp_idl_fastdds PUBLIC fastrtps fastcdr)

add_library(fdp_idl_cyclonedds STATIC ${cyclone_out}/fdp.c)
add_library(fdp::idl_cyclonedds ALIAS fdp_idl_cyclonedds)
target_include_directories(fdp_idl_cyclonedds PUBLIC ${cyclone_out})
target_link_libraries(fdp_idl_cyclonedds PUBLIC CycloneDDS::ddsc)
