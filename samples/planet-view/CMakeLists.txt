# planet-view: renders pyramids with OpenGL 4.5 (offscreen through EGL, or in
# a GLFW window). See docs/renderer.md.
# Its dependencies are found in cmake/PlanetDependencies.cmake.

# The shaders are compiled into the program: shader_sources.cc holds them.
set(PLANET_VIEW_SHADERS
  kTerrainVertex=${CMAKE_CURRENT_SOURCE_DIR}/shaders/terrain.vert
  kTerrainFragment=${CMAKE_CURRENT_SOURCE_DIR}/shaders/terrain.frag)
set(shader_files)
foreach(entry IN LISTS PLANET_VIEW_SHADERS)
  string(REGEX REPLACE "^[^=]*=" "" path "${entry}")
  list(APPEND shader_files ${path})
endforeach()
list(JOIN PLANET_VIEW_SHADERS "|" shader_arg)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/shader_sources.cc
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/shader_sources.cc
          "-DSHADERS=${shader_arg}" -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${shader_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding planet-view's shaders"
  VERBATIM)

# Everything but main(): the tests link it too.
add_library(planet_view_core STATIC
  camera.cc
  gl_context.cc
  renderer.cc
  terrain.cc
  tile_residency.cc
  tile_upload.cc
  viewer.cc
  ${CMAKE_CURRENT_BINARY_DIR}/shader_sources.cc)
target_include_directories(planet_view_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(planet_view_core
  PUBLIC planet::planet glm::glm OpenGL::OpenGL OpenGL::EGL Threads::Threads
  PRIVATE planet_warnings)

add_executable(planet-view main.cc)
target_link_libraries(planet-view PRIVATE planet_view_core planet_warnings CLI11::CLI11)
if(TARGET glfw)
  target_sources(planet-view PRIVATE window.cc)
  target_link_libraries(planet-view PRIVATE glfw)
  target_compile_definitions(planet-view PRIVATE PLANET_VIEW_WINDOW=1)
  message(STATUS "planet-view: windowed mode with GLFW ${glfw3_VERSION}")
else()
  message(STATUS "planet-view: no GLFW 3.3 found, headless only")
endif()
install(TARGETS planet-view RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT viewer)
