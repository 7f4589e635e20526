#include "planet/tile.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "angles.h"
#include "dual.h"
#include "mapping_impl.h"

namespace planet {
namespace {

// ---------------------------------------------------------------------------
// Hilbert curve decoding table, as S2 builds it: 4 levels (8 bits of curve
// position -> 4 bits of x and of y) per lookup. An orientation is a combination of
// kSwap (exchange x and y) and kInvert (reflect both).

constexpr int kSwap = 1;
constexpr int kInvert = 2;
constexpr int kLookupBits = 4;
// Sub-square (x bit << 1 | y bit) at curve position 0..3, per orientation.
constexpr int kPosToXY[4][4] = {{0, 1, 3, 2}, {0, 2, 3, 1}, {3, 2, 0, 1}, {3, 1, 0, 2}};
// Orientation change entering the sub-square at position 0..3.
constexpr int kPosToOrientation[4] = {kSwap, 0, 0, kInvert | kSwap};

struct HilbertTables {
  // (pos8 << 2 | orientation) -> (x4 << 6 | y4 << 2 | orientation after)
  std::uint16_t pos_to_xy[1 << (2 * kLookupBits + 2)];
};

constexpr HilbertTables MakeHilbertTables() {
  HilbertTables t{};
  for (int start = 0; start < 4; ++start) {
    for (int pos = 0; pos < (1 << (2 * kLookupBits)); ++pos) {
      int orientation = start, x = 0, y = 0;
      for (int level = kLookupBits - 1; level >= 0; --level) {
        const int index = (pos >> (2 * level)) & 3;
        const int xy = kPosToXY[orientation][index];
        x = (x << 1) | (xy >> 1);
        y = (y << 1) | (xy & 1);
        orientation ^= kPosToOrientation[index];
      }
      const int xy = (x << kLookupBits) | y;
      t.pos_to_xy[(pos << 2) | start] = static_cast<std::uint16_t>((xy << 2) | orientation);
    }
  }
  return t;
}

constexpr HilbertTables kHilbert = MakeHilbertTables();

constexpr int kMaxLevel = TileKey::kMaxLevel;

// Spreads the low 32 bits of v to the even bits of the result.
inline std::uint64_t SpreadBits(std::uint64_t v) {
  v &= 0xFFFFFFFFull;
  v = (v | (v << 16)) & 0x0000FFFF0000FFFFull;
  v = (v | (v << 8)) & 0x00FF00FF00FF00FFull;
  v = (v | (v << 4)) & 0x0F0F0F0F0F0F0F0Full;
  v = (v | (v << 2)) & 0x3333333333333333ull;
  v = (v | (v << 1)) & 0x5555555555555555ull;
  return v;
}

// The position (64 bits) of cell (x, y), x, y < 2^32, along the same Hilbert
// curve as the tables above (orientation 0 at the top), without the tables'
// chain of dependent lookups: the curve's state machine is composed over all
// levels at once by a parallel prefix scan (5 rounds of bit operations on
// the per-level transforms A, B, C, D), the method of "2D Hilbert curves in
// O(1)" (rawrunprotected, 2016), here for 32-bit coordinates. FromId (table
// based) inverts it exactly; the tests check both against each other.
inline std::uint64_t HilbertPosition32(std::uint64_t x, std::uint64_t y) {
  constexpr std::uint64_t kAll = 0xFFFFFFFFull;
  std::uint64_t a = x ^ y, b = kAll ^ a, c = kAll ^ (x | y), d = x & (y ^ kAll);
  std::uint64_t ta = a | (b >> 1);
  std::uint64_t tb = (a >> 1) ^ a;
  std::uint64_t tc = ((c >> 1) ^ (b & (d >> 1))) ^ c;
  std::uint64_t td = ((a & (c >> 1)) ^ (d >> 1)) ^ d;
  for (int step = 2; step <= 16; step *= 2) {
    a = ta, b = tb, c = tc, d = td;
    ta = (a & (a >> step)) ^ (b & (b >> step));
    tb = (a & (b >> step)) ^ (b & ((a ^ b) >> step));
    tc ^= (a & (c >> step)) ^ (b & (d >> step));
    td ^= (b & (c >> step)) ^ ((a ^ b) & (d >> step));
  }
  const std::uint64_t p = tc ^ (tc >> 1), q = td ^ (td >> 1);
  const std::uint64_t low = (x ^ y) & kAll;
  const std::uint64_t high = (q | (kAll ^ (low | p))) & kAll;
  return (SpreadBits(high) << 1) | SpreadBits(low);
}

inline std::uint64_t LowestBitForLevel(int level) {
  return std::uint64_t{1} << (2 * (kMaxLevel - level));
}

std::string ValidationError(Face face, int level, std::uint64_t x, std::uint64_t y) {
  if (face < 0 || face >= kFaceCount) {
    return "face " + std::to_string(face) + " is out of range 0..5";
  }
  if (level < 0 || level > kMaxLevel) {
    return "level " + std::to_string(level) + " is out of range 0.." + std::to_string(kMaxLevel);
  }
  const std::uint64_t n = std::uint64_t{1} << level;
  const std::string range =
      " is out of range 0.." + std::to_string(n - 1) + " at level " + std::to_string(level);
  if (x >= n) return "x " + std::to_string(x) + range;
  if (y >= n) return "y " + std::to_string(y) + range;
  return {};
}

void CheckLevel(int level) {
  if (level < 0 || level > kMaxLevel) {
    throw std::invalid_argument("level " + std::to_string(level) + " is out of range 0.." +
                                std::to_string(kMaxLevel));
  }
}

void CheckLatLon(double lat, double lon) {
  if (!std::isfinite(lat) || lat < -90.0 || lat > 90.0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", lat);
    throw std::invalid_argument(std::string("latitude ") + buf + " is outside [-90, 90] degrees");
  }
  if (!std::isfinite(lon)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", lon);
    throw std::invalid_argument(std::string("longitude ") + buf + " is not finite");
  }
}

// Integer vectors on the surface of the cube [-n, n]^3.
struct IVec {
  std::int64_t x, y, z;
};
IVec operator+(IVec a, IVec b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
IVec operator*(std::int64_t k, IVec a) { return {k * a.x, k * a.y, k * a.z}; }
std::int64_t Dot(IVec a, IVec b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
IVec ToIVec(const Vec3& v) {
  return {static_cast<std::int64_t>(v.x), static_cast<std::int64_t>(v.y),
          static_cast<std::int64_t>(v.z)};
}
struct IFrame {
  IVec normal, u_axis, v_axis;
};
IFrame GetIFrame(Face face) {
  const FaceFrame f = GetFaceFrame(face);
  return {ToIVec(f.normal), ToIVec(f.u_axis), ToIVec(f.v_axis)};
}

}  // namespace

// ---------------------------------------------------------------------------
// TileKey

TileKey::TileKey(Face face, int level, std::uint32_t x, std::uint32_t y) {
  const std::string error = ValidationError(face, level, x, y);
  if (!error.empty()) throw std::invalid_argument("TileKey: " + error);
  *this = TileKey(Unchecked{}, face, level, x, y);
}

bool TileKey::IsValidId(std::uint64_t id) {
  // A face in 0..5 and a sentinel bit at an even position.
  return (id >> (2 * kMaxLevel + 1)) < kFaceCount && (id & (~id + 1) & 0x1555555555555555ULL) != 0;
}

TileKey TileKey::FromId(std::uint64_t id) {
  if (!IsValidId(id)) {
    throw std::invalid_argument("TileKey: " + std::to_string(id) + " is not a valid tile id");
  }
  const int level = kMaxLevel - std::countr_zero(id) / 2;
  const Face face = static_cast<Face>(id >> (2 * kMaxLevel + 1));
  std::uint32_t x = 0, y = 0;
  int bits = 0;
  for (int k = 7; k >= 0; --k) {
    const int nbits = k == 7 ? kMaxLevel - 7 * kLookupBits : kLookupBits;
    bits += static_cast<int>((id >> (k * 2 * kLookupBits + 1)) &
                             ((std::uint64_t{1} << (2 * nbits)) - 1))
            << 2;
    bits = kHilbert.pos_to_xy[bits];
    x += static_cast<std::uint32_t>(bits >> (kLookupBits + 2)) << (k * kLookupBits);
    y += static_cast<std::uint32_t>((bits >> 2) & ((1 << kLookupBits) - 1)) << (k * kLookupBits);
    bits &= kSwap | kInvert;
  }
  const int shift = kMaxLevel - level;
  return TileKey(Unchecked{}, face, level, x >> shift, y >> shift);
}

std::uint64_t TileKey::id() const {
  if (level() == 0)
    return (static_cast<std::uint64_t>(face()) << (2 * kMaxLevel + 1)) | LowestBitForLevel(0);
  // Hilbert position of (x, y) on the 2^32 grid, keeping its top 2L bits.
  const int shift = 32 - level();
  const std::uint64_t pos =
      HilbertPosition32(std::uint64_t{x_} << shift, std::uint64_t{y_} << shift) >>
      (64 - 2 * level());
  return (static_cast<std::uint64_t>(face()) << (2 * kMaxLevel + 1)) |
         (pos << (2 * (kMaxLevel - level()) + 1)) | LowestBitForLevel(level());
}

std::uint64_t TileKey::id_range_min() const { return id() - (LowestBitForLevel(level()) - 1); }
std::uint64_t TileKey::id_range_max() const { return id() + (LowestBitForLevel(level()) - 1); }

TileKey TileKey::Parse(std::string_view text) {
  const std::string quoted = "tile key '" + std::string(text) + "'";
  std::uint64_t fields[4];
  std::size_t begin = 0;
  for (int i = 0; i < 4; ++i) {
    const std::size_t end = i < 3 ? text.find('/', begin) : text.size();
    const std::string_view field =
        end == std::string_view::npos ? std::string_view() : text.substr(begin, end - begin);
    const bool digits =
        !field.empty() && field.size() <= 19 &&
        std::all_of(field.begin(), field.end(), [](char c) { return c >= '0' && c <= '9'; });
    if (end == std::string_view::npos || !digits) {
      throw std::invalid_argument("malformed " + quoted +
                                  ": expected F/L/X/Y (face/level/x/y, non-negative integers)");
    }
    std::from_chars(field.data(), field.data() + field.size(), fields[i]);
    begin = end + 1;
  }
  const std::uint64_t limit = 1ull << 40;  // beyond any field; keeps the ints small
  const Face face = static_cast<Face>(std::min(fields[0], limit));
  const int level = static_cast<int>(std::min(fields[1], limit));
  const std::string error = ValidationError(face, level, fields[2], fields[3]);
  if (!error.empty()) throw std::invalid_argument(quoted + ": " + error);
  return TileKey(Unchecked{}, face, level, static_cast<std::uint32_t>(fields[2]),
                 static_cast<std::uint32_t>(fields[3]));
}

std::string TileKey::ToString() const {
  return std::to_string(face()) + "/" + std::to_string(level()) + "/" + std::to_string(x_) + "/" +
         std::to_string(y_);
}

TileKey TileKey::parent() const {
  if (level() == 0) throw std::logic_error("TileKey " + ToString() + " at level 0 has no parent");
  return TileKey(Unchecked{}, face(), level() - 1, x_ >> 1, y_ >> 1);
}

TileKey TileKey::parent(int ancestor_level) const {
  if (ancestor_level < 0 || ancestor_level > level()) {
    throw std::invalid_argument("TileKey " + ToString() + ": ancestor level " +
                                std::to_string(ancestor_level) + " is out of range 0.." +
                                std::to_string(level()));
  }
  const int shift = level() - ancestor_level;
  return TileKey(Unchecked{}, face(), ancestor_level, x_ >> shift, y_ >> shift);
}

TileKey TileKey::child(int k) const {
  if (level() == kMaxLevel) {
    throw std::logic_error("TileKey " + ToString() + " at the deepest level has no children");
  }
  if (k < 0 || k > 3) {
    throw std::invalid_argument("child index " + std::to_string(k) + " is out of range 0..3");
  }
  // As S2CellId::child: the children's ids are spaced by the child level's
  // lowest bit times 2 around the parent's id.
  const std::uint64_t new_lsb = LowestBitForLevel(level()) >> 2;
  return FromId(id() + (static_cast<std::uint64_t>(2 * k + 1) - 4) * new_lsb);
}

std::array<TileKey, 4> TileKey::children() const {
  return {child(0), child(1), child(2), child(3)};
}

bool TileKey::Contains(const TileKey& other) const {
  if (other.face() != face() || other.level() < level()) return false;
  const int shift = other.level() - level();
  return (other.x_ >> shift) == x_ && (other.y_ >> shift) == y_;
}

// Work on the cube [-n, n]^3 with n = 2^L: a tile centre is the point
// n normal + U u_axis + V v_axis with U = 2x + 1 - n, V = n - 2y - 1 (odd
// integers), and a step to the next tile moves U or V by 2. A step past the
// face edge is folded over the cube edge onto the adjacent face.
std::optional<TileKey> TileKey::Step(int dx, int dy) const {
  const std::int64_t n = std::int64_t{1} << level();
  const std::int64_t u = 2 * static_cast<std::int64_t>(x_) + 1 - n + 2 * dx;
  const std::int64_t v = n - 2 * static_cast<std::int64_t>(y_) - 1 - 2 * dy;
  const bool out_u = u > n || u < -n;
  const bool out_v = v > n || v < -n;
  if (!out_u && !out_v) {
    return TileKey(Unchecked{}, face(), level(), static_cast<std::uint32_t>(x_ + dx),
                   static_cast<std::uint32_t>(y_ + dy));
  }
  if (out_u && out_v) return std::nullopt;  // past a cube corner
  const IFrame f = GetIFrame(face());
  IVec p = n * f.normal + u * f.u_axis + v * f.v_axis;
  // Past the edge by k = 1 along `axis`: back to the edge, then down the
  // adjacent face (whose normal is `axis`) by the same k.
  const std::int64_t over = out_u ? u : v;
  const IVec axis = (over > 0 ? 1 : -1) * (out_u ? f.u_axis : f.v_axis);
  p = p + (-1) * axis + (-1) * f.normal;
  Face g = 0;
  for (; g < kFaceCount; ++g) {
    if (Dot(p, GetIFrame(g).normal) == n) break;
  }
  const IFrame h = GetIFrame(g);
  const std::int64_t u2 = Dot(p, h.u_axis), v2 = Dot(p, h.v_axis);
  return TileKey(Unchecked{}, g, level(), static_cast<std::uint32_t>((u2 + n - 1) / 2),
                 static_cast<std::uint32_t>((n - 1 - v2) / 2));
}

TileKey TileKey::EdgeNeighbor(TileEdge edge) const {
  switch (edge) {
    case TileEdge::kLeft:
      return *Step(-1, 0);
    case TileEdge::kRight:
      return *Step(1, 0);
    case TileEdge::kTop:
      return *Step(0, -1);
    case TileEdge::kBottom:
      break;
  }
  return *Step(0, 1);
}

std::optional<TileKey> TileKey::CornerNeighbor(TileCorner corner) const {
  switch (corner) {
    case TileCorner::kTopLeft:
      return Step(-1, -1);
    case TileCorner::kTopRight:
      return Step(1, -1);
    case TileCorner::kBottomRight:
      return Step(1, 1);
    case TileCorner::kBottomLeft:
      break;
  }
  return Step(-1, 1);
}

std::array<TileKey, 4> TileKey::EdgeNeighbors() const {
  return {EdgeNeighbor(TileEdge::kLeft), EdgeNeighbor(TileEdge::kRight),
          EdgeNeighbor(TileEdge::kTop), EdgeNeighbor(TileEdge::kBottom)};
}

std::vector<TileKey> TileKey::AllNeighbors() const {
  std::vector<TileKey> all;
  for (const TileKey& t : EdgeNeighbors()) {
    if (std::find(all.begin(), all.end(), t) == all.end()) all.push_back(t);
  }
  for (TileCorner c : {TileCorner::kTopLeft, TileCorner::kTopRight, TileCorner::kBottomRight,
                       TileCorner::kBottomLeft}) {
    const std::optional<TileKey> t = CornerNeighbor(c);
    if (t && std::find(all.begin(), all.end(), *t) == all.end()) all.push_back(*t);
  }
  return all;
}

// ---------------------------------------------------------------------------
// The chain.

FaceUV<double> LatLonToFaceUV(const Body& body, const Mapping& mapping, double lat, double lon) {
  CheckLatLon(lat, lon);
  const Vec3 d = body.GeodeticToDirection(lat, lon);
  const FaceUV<double> s = DirectionToFaceUV(d);
  const UV<double> a = mapping.Forward(s.u, s.v);
  return {s.face, std::clamp(a.u, -1.0, 1.0), std::clamp(a.v, -1.0, 1.0)};
}

LatLon FaceUVToLatLon(const Body& body, const Mapping& mapping, const FaceUV<double>& adjusted) {
  const UV<double> s = mapping.Inverse(adjusted.u, adjusted.v);
  return body.DirectionToGeodetic(FaceUVToDirectionUnnormalized(adjusted.face, s.u, s.v));
}

namespace detail {
struct TileKeyFactory {
  static TileKey Make(Face face, int level, std::uint32_t x, std::uint32_t y) {
    return TileKey(TileKey::Unchecked{}, face, level, x, y);
  }
};
}  // namespace detail

namespace {

// Steps 5 -> 7 for a checked level.
inline TileKey FaceUVToTileUnchecked(Face face, double u, double v, int level) {
  const std::uint32_t last = (std::uint32_t{1} << level) - 1;
  const double n = static_cast<double>(last) + 1.0;
  // floor(s 2^L), with s = 1 (and any rounding past the face) clamped; the
  // product is >= 0 after the clamp, so truncation is the floor.
  const auto x = static_cast<std::uint32_t>(std::max(UToS(u) * n, 0.0));
  const auto y = static_cast<std::uint32_t>(std::max(VToT(v) * n, 0.0));
  return detail::TileKeyFactory::Make(face, level, std::min(x, last), std::min(y, last));
}

}  // namespace

TileKey FaceUVToTile(const FaceUV<double>& adjusted, int level) {
  CheckLevel(level);
  return FaceUVToTileUnchecked(adjusted.face, adjusted.u, adjusted.v, level);
}

namespace {

// The hot path of LocateTile: the (unnormalised) geocentric direction
// (cos lat cos lon, cos lat sin lon, (b/a)^2 sin lat), its face and standard
// (u, v), and the mapping inlined, with no call into GeographicLib.
inline FaceUV<double> LocateAdjusted(const Body& body, const Mapping& mapping, double lat,
                                     double lon) {
  const detail::SinCos p = detail::SinCosDegrees(lat);
  const detail::SinCos l = detail::SinCosDegrees(WrapLongitude(lon));
  const Vec3 d{p.cos * l.cos, p.cos * l.sin, body.axis_ratio_squared() * p.sin};
  const FaceUV<double> s = DirectionToFaceUV(d);
  const UV<double> a = detail::Forward<double>(
      mapping.method(), detail::CastConstants<double>(mapping.constants()), s.u, s.v);
  return {s.face, a.u, a.v};
}

}  // namespace

TileKey LocateTile(const Body& body, const Mapping& mapping, double lat, double lon, int level) {
  CheckLatLon(lat, lon);
  CheckLevel(level);
  const FaceUV<double> a = LocateAdjusted(body, mapping, lat, lon);
  return FaceUVToTileUnchecked(a.face, a.u, a.v, level);
}

PixelLocation LocatePixel(const Body& body, const Mapping& mapping, double lat, double lon,
                          int level, const TileLayout& layout) {
  CheckLatLon(lat, lon);
  if (layout.tile_size < 1) {
    throw std::invalid_argument("tile size " + std::to_string(layout.tile_size) +
                                " must be at least 1");
  }
  if (layout.border < 0) {
    throw std::invalid_argument("border " + std::to_string(layout.border) +
                                " must not be negative");
  }
  const FaceUV<double> a = LocateAdjusted(body, mapping, lat, lon);
  const TileKey tile = FaceUVToTile(a, level);
  const double n = static_cast<double>(tile.tiles_per_side());
  const double size = layout.tile_size;
  return {tile, (UToS(a.u) * n - tile.x()) * size + layout.border,
          (VToT(a.v) * n - tile.y()) * size + layout.border};
}

// ---------------------------------------------------------------------------
// Geometry.

TileUVBounds GetTileUVBounds(const TileKey& tile) {
  const double n = tile.tiles_per_side();
  return {tile.face(), SToU(tile.x() / n), SToU((tile.x() + 1) / n), TToV((tile.y() + 1) / n),
          TToV(tile.y() / n)};
}

std::array<Vec3, 4> TileCornerDirections(const TileKey& tile, const Mapping& mapping) {
  const TileUVBounds b = GetTileUVBounds(tile);
  const UV<double> corners[4] = {
      {b.u_min, b.v_max}, {b.u_max, b.v_max}, {b.u_max, b.v_min}, {b.u_min, b.v_min}};
  std::array<Vec3, 4> out;
  for (int i = 0; i < 4; ++i) {
    const UV<double> s = mapping.Inverse(corners[i].u, corners[i].v);
    out[i] = FaceUVToDirection(tile.face(), s.u, s.v);
  }
  return out;
}

std::array<LatLon, 4> TileCorners(const Body& body, const Mapping& mapping, const TileKey& tile) {
  std::array<LatLon, 4> out;
  const std::array<Vec3, 4> d = TileCornerDirections(tile, mapping);
  for (int i = 0; i < 4; ++i) out[i] = body.DirectionToGeodetic(d[i]);
  return out;
}

LatLon TileCenter(const Body& body, const Mapping& mapping, const TileKey& tile) {
  const TileUVBounds b = GetTileUVBounds(tile);
  return FaceUVToLatLon(body, mapping,
                        {tile.face(), 0.5 * (b.u_min + b.u_max), 0.5 * (b.v_min + b.v_max)});
}

namespace {

using D2 = detail::Dual<2>;

// |dX/du' x dX/dv'| at adjusted (u', v') of `face`: the body's surface
// area per unit area of (u', v').
double AreaDensity(const Body& body, const Mapping& mapping, Face face, double up, double vp) {
  const detail::Consts<D2> k = detail::CastConstants<D2>(mapping.constants());
  const UV<D2> s =
      detail::Inverse<D2>(mapping.method(), k, D2::Variable(up, 0), D2::Variable(vp, 1));
  // The direction normal + u u_axis + v v_axis, as in FaceUVToDirectionUnnormalized.
  const FaceFrame f = GetFaceFrame(face);
  D2 w[3];
  const double n[3] = {f.normal.x, f.normal.y, f.normal.z};
  const double ua[3] = {f.u_axis.x, f.u_axis.y, f.u_axis.z};
  const double va[3] = {f.v_axis.x, f.v_axis.y, f.v_axis.z};
  for (int i = 0; i < 3; ++i) w[i] = D2(n[i]) + D2(ua[i]) * s.u + D2(va[i]) * s.v;
  // The surface point X = w / sqrt((w_x^2 + w_y^2) / a^2 + w_z^2 / b^2).
  const double ia2 = 1.0 / (body.equatorial_radius() * body.equatorial_radius());
  const double ib2 = 1.0 / (body.polar_radius() * body.polar_radius());
  const D2 q = (w[0] * w[0] + w[1] * w[1]) * D2(ia2) + w[2] * w[2] * D2(ib2);
  const D2 t = D2(1) / sqrt(q);
  double du[3], dv[3];
  for (int i = 0; i < 3; ++i) {
    const D2 x = w[i] * t;
    du[i] = x.d[0];
    dv[i] = x.d[1];
  }
  const double cx = du[1] * dv[2] - du[2] * dv[1];
  const double cy = du[2] * dv[0] - du[0] * dv[2];
  const double cz = du[0] * dv[1] - du[1] * dv[0];
  return std::sqrt(cx * cx + cy * cy + cz * cz);
}

// Gauss-Legendre nodes and weights on [-1, 1], by Newton's method on the
// Legendre polynomial P_n (converges to round-off from the Chebyshev guess).
constexpr int kGaussPoints = 10;
struct GaussRule {
  double nodes[kGaussPoints], weights[kGaussPoints];
};
GaussRule MakeGaussRule() {
  GaussRule rule{};
  const int n = kGaussPoints;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      double p0 = 1, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1);
      const double step = p1 / dp;
      x -= step;
      if (std::fabs(step) < 1e-17) break;
    }
    rule.nodes[i] = x;
    rule.weights[i] = 2 / ((1 - x * x) * dp * dp);
  }
  return rule;
}
const GaussRule& GetGaussRule() {
  static const GaussRule rule = MakeGaussRule();
  return rule;
}

}  // namespace

namespace {

// Integral of the area density over the triangle (a, b, c) of `face`, by the
// Duffy map P(s, t) = a + s (b - a) + s t (c - b) of the unit square, whose
// Jacobian s |det(b - a, c - b)| keeps the integrand smooth.
double TriangleArea(const Body& body, const Mapping& mapping, Face face, UV<double> a, UV<double> b,
                    UV<double> c) {
  const GaussRule& rule = GetGaussRule();
  const double det = std::fabs((b.u - a.u) * (c.v - b.v) - (b.v - a.v) * (c.u - b.u));
  double sum = 0;
  for (int i = 0; i < kGaussPoints; ++i) {
    const double s = 0.5 * (rule.nodes[i] + 1);
    for (int j = 0; j < kGaussPoints; ++j) {
      const double t = 0.5 * (rule.nodes[j] + 1);
      const double u = a.u + s * (b.u - a.u) + s * t * (c.u - b.u);
      const double v = a.v + s * (b.v - a.v) + s * t * (c.v - b.v);
      sum += rule.weights[i] * rule.weights[j] * s * AreaDensity(body, mapping, face, u, v);
    }
  }
  return 0.25 * det * sum;
}

// Integral of the area density over [u0, u1] x [v0, v1] of `face`.
double SquareArea(const Body& body, const Mapping& mapping, Face face, double u0, double u1,
                  double v0, double v1) {
  // QSC is not differentiable across the face diagonals |u'| = |v'|. A
  // dyadic square meets a diagonal only corner to corner: split it there.
  if (mapping.method() == MappingMethod::kQsc && (u0 == v0 || u0 == -v1)) {
    if (u0 == v0) {
      return TriangleArea(body, mapping, face, {u0, v0}, {u1, v0}, {u1, v1}) +
             TriangleArea(body, mapping, face, {u0, v0}, {u1, v1}, {u0, v1});
    }
    return TriangleArea(body, mapping, face, {u0, v1}, {u0, v0}, {u1, v0}) +
           TriangleArea(body, mapping, face, {u0, v1}, {u1, v0}, {u1, v1});
  }
  const GaussRule& rule = GetGaussRule();
  const double cu = 0.5 * (u0 + u1), cv = 0.5 * (v0 + v1);
  const double hu = u1 - u0, hv = v1 - v0;
  double sum = 0;
  for (int j = 0; j < kGaussPoints; ++j) {
    for (int i = 0; i < kGaussPoints; ++i) {
      sum += rule.weights[i] * rule.weights[j] *
             AreaDensity(body, mapping, face, cu + 0.5 * hu * rule.nodes[i],
                         cv + 0.5 * hv * rule.nodes[j]);
    }
  }
  return sum * 0.25 * hu * hv;
}

}  // namespace

double TileArea(const Body& body, const Mapping& mapping, const TileKey& tile) {
  // Split low-level tiles into level-3 squares: the density varies a lot
  // over a face, and kinks at u' = 0 or v' = 0 (everitt, nowell) fall on
  // their edges.
  constexpr int kMinQuadratureLevel = 3;
  const int split =
      tile.level() >= kMinQuadratureLevel ? 1 : 1 << (kMinQuadratureLevel - tile.level());
  const TileUVBounds b = GetTileUVBounds(tile);
  const double hu = (b.u_max - b.u_min) / split, hv = (b.v_max - b.v_min) / split;
  double total = 0;
  for (int j = 0; j < split; ++j) {
    for (int i = 0; i < split; ++i) {
      total += SquareArea(body, mapping, tile.face(), b.u_min + i * hu, b.u_min + (i + 1) * hu,
                          b.v_min + j * hv, b.v_min + (j + 1) * hv);
    }
  }
  return total;
}

}  // namespace planet
