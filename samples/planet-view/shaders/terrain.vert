// Places one tile's mesh on the body.
//
// A vertex at grid position g in [0, 1]^2 of the tile (x right, y down, as
// the tile's image) comes with its surface point P0 and ellipsoid normal,
// which the library placed (planet/tile_geometry.h, TileSurfaceGrid of the
// grid's corners: coords.h steps 5 -> 2), P0 relative to the tile's centre.
// The height, sampled from the elevation tile in use, moves it along the
// normal. Skirt vertices (z = 1) hang u_skirt metres lower.

layout(location = 0) in vec3 a_grid;      // (gx, gy, 1 on skirt vertices)
layout(location = 1) in vec3 a_position;  // P0 - the tile's centre, metres (ECEF axes)
layout(location = 2) in vec3 a_normal;    // unit ellipsoid normal at P0

uniform vec3 u_centre;            // the tile's centre - the eye, metres
uniform mat4 u_view_projection;   // eye-relative ECEF -> clip space
uniform float u_exaggeration;
uniform float u_skirt;            // metres
uniform int u_elevation_layer;    // < 0: no elevation data (height 0)
uniform int u_elevation_size;     // stored pixels per side, N + 2B
uniform vec4 u_elevation_pixels;  // stored pixel = (gx x + y, gy z + w)
uniform vec4 u_imagery_pixels;    // likewise in the imagery tile
uniform sampler2DArray u_elevation;

out vec2 v_elevation_px;  // position in the elevation tile, stored pixels
out vec2 v_imagery_px;    // position in the imagery tile, stored pixels
out vec3 v_normal;        // ellipsoid normal
out vec3 v_surface;       // P0 - eye, metres (the fragment shader's tangents)
out vec2 v_grid;          // g
out float v_height;       // height of the data (not exaggerated), metres

// Height at stored pixel position p (pixel-is-area: texel i covers [i, i+1)),
// bilinear over the taps with data, as PyramidSampler does; 0 without data.
float Height(vec2 p) {
  if (u_elevation_layer < 0) return 0.0;
  vec2 q = p - 0.5;
  vec2 base = floor(q);
  vec2 f = q - base;
  ivec2 i0 = ivec2(base);
  ivec2 last = ivec2(u_elevation_size - 1);
  float sum = 0.0, weight = 0.0;
  for (int k = 0; k < 4; ++k) {
    ivec2 o = ivec2(k & 1, k >> 1);
    float h = texelFetch(u_elevation, ivec3(clamp(i0 + o, ivec2(0), last), u_elevation_layer), 0).r;
    float w = (o.x == 1 ? f.x : 1.0 - f.x) * (o.y == 1 ? f.y : 1.0 - f.y);
    if (!isnan(h)) {
      sum += w * h;
      weight += w;
    }
  }
  return weight > 0.0 ? sum / weight : 0.0;
}

void main() {
  vec2 g = a_grid.xy;
  vec3 n = a_normal;
  v_elevation_px = vec2(g.x * u_elevation_pixels.x + u_elevation_pixels.y,
                        g.y * u_elevation_pixels.z + u_elevation_pixels.w);
  v_imagery_px = vec2(g.x * u_imagery_pixels.x + u_imagery_pixels.y,
                      g.y * u_imagery_pixels.z + u_imagery_pixels.w);
  float h = Height(v_elevation_px);
  v_height = h;
  v_normal = n;
  v_grid = g;
  // Eye-relative: the tile's offset from the eye is taken in double
  // precision on the CPU, so that only metres-scale numbers meet here.
  v_surface = a_position + u_centre;
  vec3 relative = v_surface + (h * u_exaggeration - a_grid.z * u_skirt) * n;
  gl_Position = u_view_projection * vec4(relative, 1.0);
}
