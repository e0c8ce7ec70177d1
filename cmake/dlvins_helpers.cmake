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

# jemalloc keeps freed pages instead of returning them to the OS every frame: on machines where a
# first-touch page fault is expensive this more than halves the front-end's time (see README).
# Links it, with its options (apps/common/jemalloc_conf.cpp), into an executable; without
# libjemalloc the target keeps glibc's allocator.
find_library(DLVINS_JEMALLOC NAMES jemalloc libjemalloc.so.2)
function(dlvins_use_jemalloc target)
  if(DLVINS_JEMALLOC)
    target_sources(${target} PRIVATE ${PROJECT_SOURCE_DIR}/apps/common/jemalloc_conf.cpp)
    target_link_libraries(${target} PRIVATE ${DLVINS_JEMALLOC})
  endif()
endfunction()
