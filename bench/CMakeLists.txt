add_executable(mapping_bench mapping_bench.cc)
target_link_libraries(mapping_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)

add_executable(face_diff face_diff.cc)
target_link_libraries(face_diff PRIVATE OpenImageIO::OpenImageIO)
target_compile_definitions(face_diff PRIVATE FMT_EXCEPTIONS=1)
# lat/lon -> tile against S2 (libs2-dev; S2 stays in s2_compare.cc).
add_executable(tile_bench tile_bench.cc s2_compare.cc)
target_link_libraries(tile_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)
target_include_directories(tile_bench PRIVATE ${S2_INCLUDE_DIR})
target_link_libraries(tile_bench PRIVATE ${S2_LIBRARY})

# Two pyramids tile by tile (bench/mosaic.sh): identical tiles, largest difference, gaps.
add_executable(pyramid_diff pyramid_diff.cc)
target_link_libraries(pyramid_diff PRIVATE planet::planet planet_warnings)

# A tile's points in space (tile_geometry.h) against the per-point chain.
add_executable(tile_geometry_bench tile_geometry_bench.cc)
target_link_libraries(tile_geometry_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)

# Point samples and streaming of a pyramid (tile_cache.h, tile_stream.h).
add_executable(stream_bench stream_bench.cc)
target_link_libraries(stream_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)
