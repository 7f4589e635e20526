add_executable(mapping_bench mapping_bench.cc)
target_link_libraries(mapping_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)
