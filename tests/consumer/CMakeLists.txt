# A terrain engine's view of libplanet: find_package and link, nothing else.
cmake_minimum_required(VERSION 3.25)
project(libplanet_consumer LANGUAGES CXX)
find_package(libplanet 0.2 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE planet::planet)
