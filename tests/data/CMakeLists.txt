# Tests of fdp::data (prefix data_). The robomimic-compatibility test runs an independent h5py
# writer with Debian's python3 (python3-h5py), not whatever python3 is first on PATH.
find_program(FDP_SYSTEM_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
fdp_test(data_dataset_test SOURCES dataset_test.cc DEPS fdp::data TIMEOUT 120)
target_compile_definitions(data_dataset_test PRIVATE
  FDP_PYTHON3="${FDP_SYSTEM_PYTHON3}"
  FDP_ROBOMIMIC_WRITER="${CMAKE_CURRENT_SOURCE_DIR}/write_robomimic.py"
  FDP_HDF5_CRASHER="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/dataset_reader/libhdf5-heap-overflow-in-H5Aexists"
  FDP_HDF5_MEMORY_HOG="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/dataset_reader/libhdf5-3gib-allocation-touched"
  FDP_HDF5_HEAP_CLAIMS="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/dataset_reader/libhdf5-1gib-group-heap-sizes"
  FDP_HDF5_ENDLESS_HEAP="${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/dataset_reader/libhdf5-endless-local-heap-load")
# The test counts the files the HDF5 library holds open (a failed open must close its own).
find_package(HDF5 REQUIRED COMPONENTS C)
target_include_directories(data_dataset_test PRIVATE ${HDF5_C_INCLUDE_DIRS})
target_link_libraries(data_dataset_test PRIVATE ${HDF5_C_LIBRARIES})
fdp_test(data_sampler_test SOURCES sampler_test.cc DEPS fdp::data TIMEOUT 60)
