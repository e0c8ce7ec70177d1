# dlvins_module(NAME SOURCES ... DEPS ...): one static library per module under src/dlvins.
function(dlvins_module name)
  cmake_parse_arguments(M "" "" "SOURCES;DEPS" ${ARGN})
  add_library(dlvins_${name} STATIC ${M_SOURCES})
  add_library(dlvins::${name} ALIAS dlvins_${name})
  target_include_directories(dlvins_${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(dlvins_${name} PUBLIC ${M_DEPS} PRIVATE dlvins_warnings)
endfunction()

# dlvins_test(NAME SOURCES ... DEPS ...): one gtest executable, tests discovered by ctest.
function(dlvins_test name)
  cmake_parse_arguments(T "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_DEPS} dlvins_test_support GTest::gtest GTest::gmock GTest::gtest_main dlvins_warnings)
  gtest_discover_tests(${name} WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()
