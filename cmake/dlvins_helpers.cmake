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

# dlvins_optional_config_package(PACKAGE [OPTION VAR]): find_package(PACKAGE CONFIG) for an optional
# dependency that must never stop the configure step. The package is first found in a child CMake
# (cmake/probe_config_package); only when that succeeds is it found here. Sets PACKAGE_FOUND, and
# PACKAGE_WHY_NOT to a one-line reason when it is not used. OPTION names a cache switch (ON by
# default) that turns the dependency off.
function(dlvins_optional_config_package package)
  cmake_parse_arguments(P "" "OPTION" "" ${ARGN})
  set(${package}_FOUND FALSE PARENT_SCOPE)
  if(P_OPTION AND NOT ${P_OPTION})
    set(${package}_WHY_NOT "turned off (-D${P_OPTION}=OFF)" PARENT_SCOPE)
    return()
  endif()
  set(probe_dir ${CMAKE_BINARY_DIR}/probe/${package})
  file(REMOVE_RECURSE ${probe_dir})
  set(probe_args -S ${PROJECT_SOURCE_DIR}/cmake/probe_config_package -B ${probe_dir} -DPROBE_PACKAGE=${package})
  foreach(var CMAKE_PREFIX_PATH ${package}_DIR CMAKE_C_COMPILER CMAKE_CXX_COMPILER)
    if(DEFINED ${var} AND NOT "${${var}}" STREQUAL "")
      list(JOIN ${var} "\\;" value)
      list(APPEND probe_args "-D${var}=${value}")
    endif()
  endforeach()
  execute_process(COMMAND ${CMAKE_COMMAND} ${probe_args} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    # The first line that says why: "Could NOT find X (missing: ...)", else the first error text.
    string(REGEX MATCH "Could NOT find[^\n]*" why "${err}")
    if(NOT why)
      string(REGEX MATCH "CMake Error[^\n]*\n[^\n]*" why "${err}")
      string(REGEX REPLACE "[ \n]+" " " why "${why}")
    endif()
    set(${package}_WHY_NOT "its CMake config failed: ${why}" PARENT_SCOPE)
    return()
  endif()
  find_package(${package} CONFIG QUIET)
  if(${package}_FOUND)
    set(${package}_FOUND TRUE PARENT_SCOPE)
    set(${package}_VERSION ${${package}_VERSION} PARENT_SCOPE)
  else()
    set(${package}_WHY_NOT "not found" PARENT_SCOPE)
  endif()
endfunction()
