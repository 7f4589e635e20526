#include "planet/tile.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "angles.h"
#include "dual.h"
#include "fast_sigmoid.h"
#include "mapping_impl.h"
#include "simd2.h"

namespace planet {
namespace {

// ---------------------------------------------------------------------------
// Hilbert curve tables, as S2 builds them: 4 levels (8 bits of curve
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
  // The inverse, in two tables laid out for TileKey::id, both indexed by
  // (orientation << 8 | x4 << 4 | y4): the orientation after, times 256 (the
  // offset of the next lookup: a load feeds the next load directly), and pos8.
  std::uint16_t xy_to_orientation[1 << (2 * kLookupBits + 2)];
  std::uint8_t xy_to_pos[1 << (2 * kLookupBits + 2)];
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
      t.xy_to_orientation[(start << 8) | xy] = static_cast<std::uint16_t>(orientation << 8);
      t.xy_to_pos[(start << 8) | xy] = static_cast<std::uint8_t>(pos);
    }
  }
  return t;
}

constexpr HilbertTables kHilbert = MakeHilbertTables();

constexpr int kMaxLevel = TileKey::kMaxLevel;

// The 8 nibbles of v, each in the low half of its own byte of the result.
inline std::uint64_t SpreadNibbles(std::uint32_t v) {
  std::uint64_t r = v;
  r = (r | (r << 16)) & 0x0000FFFF0000FFFFull;
  r = (r | (r << 8)) & 0x00FF00FF00FF00FFull;
  return (r | (r << 4)) & 0x0F0F0F0F0F0F0F0Full;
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
  if (x < n && y < n) return {};  // valid: no strings built (2 M keys a pyramid build)
  const std::string range =
      " is out of range 0.." + std::to_string(n - 1) + " at level " + std::to_string(level);
  if (x >= n) return "x " + std::to_string(x) + range;
  if (y >= n) return "y " + std::to_string(y) + range;
  return {};
}

[[noreturn]] void ThrowBadLevel(int level) {
  throw std::invalid_argument("level " + std::to_string(level) + " is out of range 0.." +
                              std::to_string(kMaxLevel));
}

inline void CheckLevel(int level) {
  if (level < 0 || level > kMaxLevel) [[unlikely]]
    ThrowBadLevel(level);
}

[[noreturn]] void ThrowBadLatLon(double lat, double lon) {
  char buf[64];
  if (!(lat >= -90.0 && lat <= 90.0)) {
    std::snprintf(buf, sizeof buf, "%.17g", lat);
    throw std::invalid_argument(std::string("latitude ") + buf + " is outside [-90, 90] degrees");
  }
  std::snprintf(buf, sizeof buf, "%.17g", lon);
  throw std::invalid_argument(std::string("longitude ") + buf + " is not finite");
}

// lat in [-90, 90] (not NaN), lon finite; the message names the first bad one.
inline void CheckLatLon(double lat, double lon) {
  if (!(lat >= -90.0 && lat <= 90.0) || !std::isfinite(lon)) [[unlikely]]
    ThrowBadLatLon(lat, lon);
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
  // The Hilbert position of (x, y), 4 levels per lookup as S2CellId does:
  // pad the coordinates to a multiple of 4 levels, then drop the padding's
  // position bits (a position's prefix does not depend on deeper levels).
  // Only ceil(level / 4) lookups, each indexed by the orientation so far and
  // one byte of the nibble interleave of x and y (x4 << 4 | y4, computed for
  // all levels at once).
  const int level = this->level();
  const int chunks = (level + kLookupBits - 1) / kLookupBits;
  const int pad = chunks * kLookupBits - level;
  const std::uint64_t xy = (SpreadNibbles(x() << pad) << kLookupBits) | SpreadNibbles(y() << pad);
  std::uint64_t pos = 0;
  std::uint32_t orientation = 0;  // times 256; every face starts in orientation 0
  const auto step = [&](int k) {
    const std::uint32_t cell = (xy >> (8 * k)) & 0xFF;
    pos = (pos << 8) | kHilbert.xy_to_pos[orientation + cell];
    orientation = kHilbert.xy_to_orientation[orientation + cell];
  };
  // The steps from the top, unrolled (constant shifts, no loop counter).
  // clang-format off
  switch (chunks) {
    case 8: step(7); [[fallthrough]];
    case 7: step(6); [[fallthrough]];
    case 6: step(5); [[fallthrough]];
    case 5: step(4); [[fallthrough]];
    case 4: step(3); [[fallthrough]];
    case 3: step(2); [[fallthrough]];
    case 2: step(1); [[fallthrough]];
    case 1: step(0); break;
    default: break;  // level 0
  }
  // clang-format on
  pos >>= 2 * pad;
  return (static_cast<std::uint64_t>(face()) << (2 * kMaxLevel + 1)) |
         (pos << (2 * (kMaxLevel - level) + 1)) | LowestBitForLevel(level);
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
  return std::to_string(face()) + "/" + std::to_string(level()) + "/" + std::to_string(x()) + "/" +
         std::to_string(y());
}

TileKey TileKey::parent() const {
  if (level() == 0) throw std::logic_error("TileKey " + ToString() + " at level 0 has no parent");
  return TileKey(Unchecked{}, face(), level() - 1, x() >> 1, y() >> 1);
}

TileKey TileKey::parent(int ancestor_level) const {
  if (ancestor_level < 0 || ancestor_level > level()) {
    throw std::invalid_argument("TileKey " + ToString() + ": ancestor level " +
                                std::to_string(ancestor_level) + " is out of range 0.." +
                                std::to_string(level()));
  }
  const int shift = level() - ancestor_level;
  return TileKey(Unchecked{}, face(), ancestor_level, x() >> shift, y() >> shift);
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
  return (other.x() >> shift) == x() && (other.y() >> shift) == y();
}

// Work on the cube [-n, n]^3 with n = 2^L: a tile centre is the point
// n normal + U u_axis + V v_axis with U = 2x + 1 - n, V = n - 2y - 1 (odd
// integers), and a step to the next tile moves U or V by 2. A step past the
// face edge is folded over the cube edge onto the adjacent face.
std::optional<TileKey> TileKey::Step(int dx, int dy) const {
  const std::int64_t n = std::int64_t{1} << level();
  const std::int64_t u = 2 * static_cast<std::int64_t>(x()) + 1 - n + 2 * dx;
  const std::int64_t v = n - 2 * static_cast<std::int64_t>(y()) - 1 - 2 * dy;
  const bool out_u = u > n || u < -n;
  const bool out_v = v > n || v < -n;
  if (!out_u && !out_v) {
    return TileKey(Unchecked{}, face(), level(), static_cast<std::uint32_t>(x() + dx),
                   static_cast<std::uint32_t>(y() + dy));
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

namespace detail {
struct TileKeyFactory {
  static TileKey Make(Face face, int level, std::uint32_t x, std::uint32_t y) {
    return TileKey(TileKey::Unchecked{}, face, level, x, y);
  }
};
}  // namespace detail

namespace {

// Steps 1 -> 4: the face and standard (u, v) of geodetic (lat, lon) degrees,
// through the unnormalised geocentric direction (cos lat cos lon,
// cos lat sin lon, (b/a)^2 sin lat): u and v are ratios of its components,
// so it needs no normalisation and no GeographicLib call.
inline FaceUV<double> GeodeticToFaceUV(const Body& body, double lat, double lon) {
  const detail::SinCos2 t = detail::SinCosDegrees(detail::Double2{lat, WrapLongitude(lon)});
  const double cos_lat = t.cos[0], sin_lat = t.sin[0], cos_lon = t.cos[1], sin_lon = t.sin[1];
  return DirectionToFaceUV(
      Vec3{cos_lat * cos_lon, cos_lat * sin_lon, body.axis_ratio_squared() * sin_lat});
}

// Step 4 -> 5 for method M: Mapping::Forward with the method known.
template <MappingMethod M>
inline UV<double> ForwardExact(const Mapping::Constants& k, double u, double v) {
  return detail::Forward<double>(M, detail::CastConstants<double>(k), u, v);
}

// ForwardExact<M> for one coordinate w of a separable method M: the same
// function of mapping_impl.h that Forward applies to u and to v.
template <MappingMethod M>
inline double ForwardExact1(const detail::Consts<double>& k, double w) {
  if constexpr (M == MappingMethod::kTangent) {
    return detail::TangentForward(w, k);
  } else if constexpr (M == MappingMethod::kLogistic) {
    return detail::LogisticForward(w, k);
  } else {
    static_assert(M == MappingMethod::kTanh);
    return detail::TanhForward(w, k);
  }
}

// The methods whose forward mapping LocateTile evaluates with fast_sigmoid.h.
template <MappingMethod M>
constexpr bool kHasFastForward =
    M == MappingMethod::kTangent || M == MappingMethod::kLogistic || M == MappingMethod::kTanh;

// Step 4 -> 5 within detail::kFastForwardTolerance of ForwardExact<M>, for
// (u, v) in lanes 0, 1: the same formulas (and the same products c w), with
// FastAtan / FastTanh for libm's atan and mapping_impl.h's Tanh, and a
// product for the division by k1.
template <MappingMethod M>
inline detail::Double2 ForwardFast(const Mapping::Constants& k, detail::Double2 uv) {
  if constexpr (M == MappingMethod::kTangent) {
    return detail::FastAtan(k.c * uv) * k.inverse_k1;
  } else {
    static_assert(M == MappingMethod::kLogistic || M == MappingMethod::kTanh);
    const double c = M == MappingMethod::kLogistic ? 0.5 * k.c : k.c;  // logistic = tanh(c/2)
    return detail::FastTanh(c * uv, detail::GetTanhTable()) * k.inverse_k1;
  }
}

// Step 5 -> 7 for one coordinate: floor(s 2^L) of s = UToS(u') or
// VToT(v'), with s = 1 (and any rounding past the face) clamped to the last
// tile. The product is >= 0 after the clamp, so truncation is the floor.
// Every step is monotonic in s (LocateTileWith's bracket relies on it).
inline std::uint32_t TileIndex(double s, double n, std::uint32_t last) {
  return std::min(static_cast<std::uint32_t>(std::max(s * n, 0.0)), last);
}

// Steps 5 -> 7 for a checked level.
inline TileKey FaceUVToTileUnchecked(Face face, double u, double v, int level) {
  const std::uint32_t last = (std::uint32_t{1} << level) - 1;
  const double n = static_cast<double>(last) + 1.0;
  return detail::TileKeyFactory::Make(face, level, TileIndex(UToS(u), n, last),
                                      TileIndex(VToT(v), n, last));
}

// TileIndex of u' and v' (lanes 0, 1), bit for bit (the same steps lane by
// lane; 1 - v' as 1 + (-v'), which is exact), without branches.
inline detail::Int2 TileIndex2(detail::Double2 uv, double n, double last) {
  using detail::Double2;
  const Double2 st = 0.5 * (uv * Double2{1.0, -1.0} + 1.0);  // (UToS(u'), VToT(v'))
  const Double2 p = st * n;
  const Double2 clamped = p < 0.0 ? detail::Splat(0.0) : p;  // std::max(p, 0.0)
  // min(trunc(p), last) = trunc(min(p, last)) for p >= 0 and an integer last.
  return detail::TruncateToInt(clamped > last ? detail::Splat(last) : clamped);
}

// Steps 1 -> 7 for method M, for checked arguments. Where M has a fast
// forward mapping, a coordinate's tile index is that of the fast value when
// the indices of fast -+ tol agree (fast_sigmoid.h: then the exact value's
// index is the same); otherwise, and for the other methods, the exact
// mapping decides (those methods are separable: one coordinate at a time).
template <MappingMethod M>
TileKey LocateTileWith(const Body& body, const Mapping::Constants& k, double lat, double lon,
                       int level) {
  const FaceUV<double> s = GeodeticToFaceUV(body, lat, lon);
  if constexpr (kHasFastForward<M>) {
    constexpr double kTol = detail::kFastForwardTolerance;
    const std::uint32_t last = (std::uint32_t{1} << level) - 1;
    const double n = static_cast<double>(last) + 1.0;
    const detail::Double2 f = ForwardFast<M>(k, detail::Double2{s.u, s.v});
    const detail::Int2 low = TileIndex2(f - kTol, n, last);
    const detail::Int2 high = TileIndex2(f + kTol, n, last);
    std::uint32_t x = static_cast<std::uint32_t>(low[0]);
    std::uint32_t y = static_cast<std::uint32_t>(low[1]);
    if (low[0] != high[0] || low[1] != high[1]) [[unlikely]] {
      const detail::Consts<double> exact = detail::CastConstants<double>(k);
      if (low[0] != high[0]) x = TileIndex(UToS(ForwardExact1<M>(exact, s.u)), n, last);
      if (low[1] != high[1]) y = TileIndex(VToT(ForwardExact1<M>(exact, s.v)), n, last);
    }
    return detail::TileKeyFactory::Make(s.face, level, x, y);
  } else {
    const UV<double> a = ForwardExact<M>(k, s.u, s.v);
    return FaceUVToTileUnchecked(s.face, a.u, a.v, level);
  }
}

}  // namespace

FaceUV<double> LatLonToFaceUV(const Body& body, const Mapping& mapping, double lat, double lon) {
  CheckLatLon(lat, lon);
  const FaceUV<double> s = GeodeticToFaceUV(body, lat, lon);
  const UV<double> a = mapping.Forward(s.u, s.v);
  return {s.face, std::clamp(a.u, -1.0, 1.0), std::clamp(a.v, -1.0, 1.0)};
}

LatLon FaceUVToLatLon(const Body& body, const Mapping& mapping, const FaceUV<double>& adjusted) {
  const UV<double> s = mapping.Inverse(adjusted.u, adjusted.v);
  return body.DirectionToGeodetic(FaceUVToDirectionUnnormalized(adjusted.face, s.u, s.v));
}

TileKey FaceUVToTile(const FaceUV<double>& adjusted, int level) {
  CheckLevel(level);
  return FaceUVToTileUnchecked(adjusted.face, adjusted.u, adjusted.v, level);
}

TileKey LocateTile(const Body& body, const Mapping& mapping, double lat, double lon, int level) {
  CheckLatLon(lat, lon);
  CheckLevel(level);
  // One function per method, each with its mapping inlined.
  using Locate = TileKey (*)(const Body&, const Mapping::Constants&, double, double, int);
  const Locate locate = detail::WithMethod(mapping.method(), [](auto method) -> Locate {
    return &LocateTileWith<decltype(method)::value>;
  });
  return locate(body, mapping.constants(), lat, lon, level);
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
  CheckLevel(level);
  const FaceUV<double> s = GeodeticToFaceUV(body, lat, lon);
  const UV<double> a = mapping.Forward(s.u, s.v);
  const TileKey tile = FaceUVToTileUnchecked(s.face, a.u, a.v, level);
  const double n = static_cast<double>(tile.tiles_per_side());
  const double size = layout.tile_size;
  return {tile, (UToS(a.u) * n - tile.x()) * size + layout.border,
          (VToT(a.v) * n - tile.y()) * size + layout.border};
}

namespace detail {

const TanhTable& GetTanhTable() {
  static const TanhTable table = [] {
    TanhTable t{};
    for (int j = 0; j < kTanhTableSize; ++j) t.value[j] = std::tanh(0.125 * j);
    return t;
  }();
  return table;
}

}  // namespace detail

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
