add_executable(mapping_bench mapping_bench.cc)
target_link_libraries(mapping_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)

# lat/lon -> tile against S2 (libs2-dev; S2 stays in s2_compare.cc).
if(S2_LIBRARY AND S2_INCLUDE_DIR)
  add_executable(tile_bench tile_bench.cc s2_compare.cc)
  target_link_libraries(tile_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)
  target_include_directories(tile_bench PRIVATE ${S2_INCLUDE_DIR})
  target_link_libraries(tile_bench PRIVATE ${S2_LIBRARY})
else()
  message(WARNING "libs2 not found (libs2-dev): tile_bench is not built")
endif()
