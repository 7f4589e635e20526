// planet-view: the GLSL sources of shaders/, compiled into the program
// (embed_shaders.cmake writes them into shader_sources.cc at build time).
#pragma once

namespace planet::view::shaders {

/// shaders/terrain.vert: places a tile's mesh on the body.
extern const char* const kTerrainVertex;
/// shaders/terrain.frag: imagery or height ramp, lighting.
extern const char* const kTerrainFragment;

}  // namespace planet::view::shaders
