add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE dlvins::sim benchmark::benchmark dlvins_warnings)
add_executable(scratch_dump scratch/dump.cpp)
target_link_libraries(scratch_dump PRIVATE dlvins::sim)
