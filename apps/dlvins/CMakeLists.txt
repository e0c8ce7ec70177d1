# The plot script is compiled into the binary so `dlvins plot` works from any directory.
file(READ ${PROJECT_SOURCE_DIR}/tools/plot_trajectories.py DLVINS_PLOT_SCRIPT)
file(READ ${PROJECT_SOURCE_DIR}/tools/plot_sweep.py DLVINS_SWEEP_PLOT_SCRIPT)
configure_file(plot_script.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/plot_script.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/plot_trajectories.py
                                                                ${PROJECT_SOURCE_DIR}/tools/plot_sweep.py)

add_executable(dlvins main.cpp cmd_eval.cpp cmd_plot.cpp cmd_demo.cpp cmd_simulate.cpp cmd_run.cpp cmd_models.cpp cmd_extract.cpp cmd_match.cpp cmd_vocab.cpp cmd_bag.cpp cmd_sweep.cpp common.cpp run_output.cpp progress_line.cpp
                      ${CMAKE_CURRENT_BINARY_DIR}/plot_script.cpp)
target_include_directories(dlvins PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dlvins PRIVATE DLVINS_DEFAULT_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
target_link_libraries(dlvins PRIVATE dlvins::bench dlvins::eval dlvins::sim dlvins::pipeline dlvins::bag dlvins::loop dlvins::dnn dlvins::io CLI11::CLI11 nlohmann_json::nlohmann_json
                                     spdlog::spdlog dlvins_warnings)
set_target_properties(dlvins PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

dlvins_use_jemalloc(dlvins)  # cmake/dlvins_helpers.cmake

# The default BoW vocabulary (--loop bow) is made, not committed: trained by the binary on simulator
# images (scripts/train-vocabulary.sh, byte for byte the file whose sha256 models/SHA256SUMS lists)
# into <build>/models, a model root (dnn::modelRoots). About 40 s, once: it depends on the script
# only, not on every relink of dlvins.
set(DLVINS_VOCABULARY ${PROJECT_BINARY_DIR}/models/bow/brief256_k10_l5.dlvbow)
add_custom_command(
  OUTPUT ${DLVINS_VOCABULARY}
  COMMAND ${CMAKE_COMMAND} -E env DLVINS=$<TARGET_FILE:dlvins> ${PROJECT_SOURCE_DIR}/scripts/train-vocabulary.sh
          --verify ${DLVINS_VOCABULARY}
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/models/SHA256SUMS ${PROJECT_BINARY_DIR}/models/SHA256SUMS
  DEPENDS ${PROJECT_SOURCE_DIR}/scripts/train-vocabulary.sh ${PROJECT_SOURCE_DIR}/models/SHA256SUMS
  COMMENT "Training the default BoW vocabulary (scripts/train-vocabulary.sh)"
  VERBATIM)
add_custom_target(default_vocabulary ALL DEPENDS ${DLVINS_VOCABULARY})
add_dependencies(default_vocabulary dlvins)
