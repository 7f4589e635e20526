// Places one tile's mesh on the body (compiled after mapping.glsl).
//
// A vertex at grid position g in [0, 1]^2 of the tile (x right, y down, as
// the tile's image) sits at adjusted (u', v') of the tile's square; the
// mapping's inverse gives the standard (u, v), the face frame the direction
// d, and the ray from the centre along d meets the ellipsoid at the surface
// point P0 (coords.h steps 5 -> 2). The height, sampled from the elevation
// tile in use, moves it along the ellipsoid normal. Skirt vertices (z = 1)
// hang u_skirt metres lower.

layout(location = 0) in vec3 a_grid;  // (gx, gy, 1 on skirt vertices)

uniform vec3 u_face_normal, u_face_u, u_face_v;  // the face's frame (coords.h)
uniform vec4 u_tile_uv;           // u'_min, u'_max, v'_min, v'_max
uniform vec2 u_radii;             // a, b: equatorial and polar radius, metres
uniform vec3 u_eye_high, u_eye_low;  // the eye, ECEF metres: high + low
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

// The surface point (height 0) at adjusted (u', v') of the tile's face.
vec3 SurfacePoint(vec2 adjusted) {
  vec2 st = AdjustInverse(adjusted);
  vec3 d = u_face_normal + st.x * u_face_u + st.y * u_face_v;
  vec3 q = d / vec3(u_radii.x, u_radii.x, u_radii.y);
  return d * inversesqrt(dot(q, q));
}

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
  vec2 adjusted = vec2(mix(u_tile_uv.x, u_tile_uv.y, g.x), mix(u_tile_uv.w, u_tile_uv.z, g.y));
  vec3 p0 = SurfacePoint(adjusted);
  vec3 n = normalize(p0 / vec3(u_radii.x * u_radii.x, u_radii.x * u_radii.x, u_radii.y * u_radii.y));

  v_elevation_px = vec2(g.x * u_elevation_pixels.x + u_elevation_pixels.y,
                        g.y * u_elevation_pixels.z + u_elevation_pixels.w);
  v_imagery_px = vec2(g.x * u_imagery_pixels.x + u_imagery_pixels.y,
                      g.y * u_imagery_pixels.z + u_imagery_pixels.w);
  float h = Height(v_elevation_px);
  v_height = h;
  v_normal = n;
  v_grid = g;
  // Eye-relative, so that the eye's large coordinates cancel in two steps.
  v_surface = (p0 - u_eye_high) - u_eye_low;
  vec3 relative = v_surface + (h * u_exaggeration - a_grid.z * u_skirt) * n;
  gl_Position = u_view_projection * vec4(relative, 1.0);
}
