# A throw-away project that only calls find_package(<PROBE_PACKAGE> CONFIG REQUIRED). It runs in a
# child CMake (see dlvins_optional_config_package) because some packages' config files stop the
# configure step with a hard error when one of their own dependencies is missing (oneDNN's, on
# OpenCL), which find_package(... QUIET) in the main project cannot catch.
cmake_minimum_required(VERSION 3.22)
project(dlvins_probe LANGUAGES C CXX)
find_package(${PROBE_PACKAGE} CONFIG REQUIRED)
