// Colours one fragment of the terrain: imagery where there is some (its
// alpha blends over the height ramp), else a colour ramp by height; lit by a
// directional light with normals from the elevation tile's gradient.
// Colours are linear light; the framebuffer encodes sRGB.

in vec2 v_elevation_px;
in vec2 v_imagery_px;
in vec3 v_normal;
in vec3 v_surface;
in vec2 v_grid;
in float v_height;

uniform sampler2DArray u_elevation;  // linear filtering
uniform sampler2DArray u_imagery;    // linear filtering, sRGB-decoding when the pyramid is sRGB
uniform int u_elevation_layer;       // < 0: none
uniform int u_elevation_size;
uniform vec4 u_elevation_pixels;
uniform int u_imagery_layer;         // < 0: none
uniform int u_imagery_size;
uniform float u_exaggeration;
uniform bool u_lighting;
uniform vec3 u_sun;                  // unit direction towards the light, ECEF
uniform float u_ambient;

out vec4 o_colour;

// Hypsometric tints, linear light, by height in metres: sea floor to coast
// in blues, then green lowlands, brown hills, grey rock and snow.
vec3 Ramp(float h) {
  const int kStops = 8;
  const float heights[kStops] = float[](-8000.0, -2000.0, 0.0, 0.1, 500.0, 1500.0, 3000.0, 5000.0);
  const vec3 colours[kStops] = vec3[](vec3(0.004, 0.01, 0.06), vec3(0.01, 0.05, 0.2),
                                      vec3(0.05, 0.2, 0.4), vec3(0.06, 0.2, 0.04),
                                      vec3(0.2, 0.3, 0.08), vec3(0.35, 0.25, 0.1),
                                      vec3(0.35, 0.33, 0.3), vec3(0.9, 0.9, 0.9));
  if (h <= heights[0]) return colours[0];
  for (int i = 1; i < kStops; ++i) {
    if (h < heights[i]) {
      return mix(colours[i - 1], colours[i], (h - heights[i - 1]) / (heights[i] - heights[i - 1]));
    }
  }
  return colours[kStops - 1];
}

float Sample(vec2 p) {
  return texture(u_elevation, vec3(p / float(u_elevation_size), float(u_elevation_layer))).r;
}

void main() {
  vec3 n = normalize(v_normal);
  float h = v_height;
  vec3 normal = n;
  if (u_elevation_layer >= 0) {
    float centre = Sample(v_elevation_px);
    if (!isnan(centre)) h = centre;
    if (u_lighting) {
      // Gradient over one texel (the border keeps these taps in the tile).
      float left = Sample(v_elevation_px - vec2(0.5, 0.0));
      float right = Sample(v_elevation_px + vec2(0.5, 0.0));
      float up = Sample(v_elevation_px - vec2(0.0, 0.5));
      float down = Sample(v_elevation_px + vec2(0.0, 0.5));
      // The surface's tangents along the grid, dP0/dgx and dP0/dgy, from the
      // screen-space derivatives of P0 and of g (constant over a triangle).
      vec3 sx = dFdx(v_surface), sy = dFdy(v_surface);
      vec2 gx = dFdx(v_grid), gy = dFdy(v_grid);
      float det = gx.x * gy.y - gy.x * gx.y;
      if (!isnan(left + right + up + down) && abs(det) > 0.0) {
        vec3 tx = (sx * gy.y - sy * gx.y) / det;
        vec3 ty = (sy * gx.x - sx * gy.x) / det;
        float hx = (right - left) * u_elevation_pixels.x * u_exaggeration;
        float hy = (down - up) * u_elevation_pixels.z * u_exaggeration;
        vec3 m = cross(tx + hx * n, ty + hy * n);
        float len = length(m);
        if (len > 0.0) normal = (dot(m, n) < 0.0 ? -m : m) / len;
      }
    }
  }
  vec3 colour = Ramp(h);
  if (u_imagery_layer >= 0) {
    vec4 image = texture(u_imagery, vec3(v_imagery_px / float(u_imagery_size), float(u_imagery_layer)));
    colour = mix(colour, image.rgb, image.a);
  }
  if (u_lighting) colour *= u_ambient + (1.0 - u_ambient) * max(dot(normal, u_sun), 0.0);
  o_colour = vec4(colour, 1.0);
}
