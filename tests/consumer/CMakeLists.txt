# A terrain engine's view of libplanet: find_package and link, nothing else.
cmake_minimum_required(VERSION 3.25)
project(libplanet_consumer LANGUAGES CXX)
# The version it was written for (a test asks for others: they are refused).
set(PLANET_WANT_VERSION 0.2 CACHE STRING "libplanet version to ask find_package for")
find_package(libplanet ${PLANET_WANT_VERSION} REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE planet::planet)
