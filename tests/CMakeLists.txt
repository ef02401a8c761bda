# Test support first, then one folder of tests per component.
add_library(fdp_test_main support/test_main.cc)
add_library(fdp::test_main ALIAS fdp_test_main)
target_link_libraries(fdp_test_main PUBLIC GTest::gtest fdp::common)
target_include_directories(fdp_test_main PUBLIC ${PROJECT_SOURCE_DIR})

foreach(dir policy learner data sim transport graph)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if(dir MATCHES "^(policy|learner)$" AND NOT Torch_FOUND)
      continue()
    endif()
    add_subdirectory(${dir})
  endif()
endforeach()
