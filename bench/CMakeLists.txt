add_executable(mapping_bench mapping_bench.cc)
target_link_libraries(mapping_bench PRIVATE planet::planet planet_warnings benchmark::benchmark)

add_executable(face_diff face_diff.cc)
target_link_libraries(face_diff PRIVATE OpenImageIO::OpenImageIO)
target_compile_definitions(face_diff PRIVATE FMT_EXCEPTIONS=1)
