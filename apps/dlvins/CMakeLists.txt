# The plot script is compiled into the binary so `dlvins plot` works from any directory.
file(READ ${PROJECT_SOURCE_DIR}/tools/plot_trajectories.py DLVINS_PLOT_SCRIPT)
configure_file(plot_script.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/plot_script.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/plot_trajectories.py)

add_executable(dlvins main.cpp cmd_eval.cpp cmd_plot.cpp cmd_demo.cpp cmd_simulate.cpp cmd_run.cpp cmd_models.cpp cmd_extract.cpp cmd_match.cpp cmd_vocab.cpp common.cpp
                      ${CMAKE_CURRENT_BINARY_DIR}/plot_script.cpp)
target_include_directories(dlvins PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dlvins PRIVATE DLVINS_DEFAULT_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
target_link_libraries(dlvins PRIVATE dlvins::eval dlvins::sim dlvins::pipeline dlvins::loop dlvins::dnn dlvins::io CLI11::CLI11 nlohmann_json::nlohmann_json
                                     spdlog::spdlog dlvins_warnings)
set_target_properties(dlvins PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

dlvins_use_jemalloc(dlvins)  # cmake/dlvins_helpers.cmake
