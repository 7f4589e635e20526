#include "planet/resample.h"

#include <algorithm>
#include <bit>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <span>
#include <utility>

#include "parallel.h"
#include "raster_block.h"
#include "simd2.h"

namespace planet {
namespace {

// floor() as an int without a libm call (x86-64's baseline has no SSE4.1
// rounding instruction); |x| < 2^31.
inline int FloorInt(double x) {
  const int i = static_cast<int>(x);
  return i - (x < i);
}

// Reads pixels of one raster for one thread: a few recently used blocks are
// kept without locking; wrapping in longitude and across the poles happens
// here.
class PixelReader {
 public:
  explicit PixelReader(const RasterSource& source)
      : source_(source),
        spec_(source.spec()),
        block_(source.block_size()),
        shift_(std::countr_zero(static_cast<unsigned>(block_))),
        columns_((spec_.width + block_ - 1) / block_),
        decoder_(source.decoder()),
        period_(spec_.geo.PeriodColumns(spec_.width)) {
    // A global raster whose first (last) row ends exactly at a pole: the row
    // beyond it is the same row half way round the planet.
    north_pole_ = period_ > 0 && std::fabs(spec_.geo.north - 90) < 1e-9 * 90;
    const double south = spec_.geo.north - spec_.height * spec_.geo.lat_step;
    south_pole_ = period_ > 0 && std::fabs(south + 90) < 1e-9 * 90;
  }

  int period() const { return period_; }

  // The block holding in-range pixel (i, j) (0 <= i < width, 0 <= j < height),
  // as this thread's table holds it (valid until the next lookup). A
  // direct-mapped table of this thread's recent blocks keeps most lookups
  // away from the shared cache (its lock and reference counts).
  [[gnu::always_inline]] const std::shared_ptr<const RasterBlock>& BlockRef(int i, int j) {
    const int bx = i >> shift_, by = j >> shift_;
    const long long key = static_cast<long long>(by) * columns_ + bx;
    Slot& s = slots_[((by & 15) << 4) | (bx & 15)];
    if (s.key != key) [[unlikely]] {
      s.block = source_.Block(i, j);
      s.key = key;
    }
    return s.block;
  }
  [[gnu::always_inline]] const RasterBlock* BlockAt(int i, int j) { return BlockRef(i, j).get(); }

  // Decodes pixel (i, j) into out[0..channels); false where there is no
  // valid pixel (outside the raster, or no data).
  bool Get(int i, int j, float* out) {
    const int h = spec_.height;
    if (j < 0) {
      if (!north_pole_ || j < -h) return false;
      j = -1 - j;
      i += period_ / 2;
    } else if (j >= h) {
      if (!south_pole_ || j >= 2 * h) return false;
      j = 2 * h - 1 - j;
      i += period_ / 2;
    }
    if (period_ > 0) {
      if (i < 0 || i >= period_) {
        i %= period_;
        if (i < 0) i += period_;
      }
    } else if (i < 0 || i >= spec_.width) {
      return false;
    }
    return decoder_.Decode(*BlockAt(i, j), i, j, out);
  }

  const PixelDecoder& decoder() const { return decoder_; }

 private:
  static constexpr int kSlots = 256;
  struct Slot {
    long long key = -1;
    std::shared_ptr<const RasterBlock> block;
  };
  const RasterSource& source_;
  const RasterSpec& spec_;
  int block_, shift_, columns_;
  PixelDecoder decoder_;
  int period_;
  bool north_pole_ = false, south_pole_ = false;
  std::vector<Slot> slots_ = std::vector<Slot>(kSlots);
};

// Keys' cubic convolution kernel with a = -0.5 (Catmull-Rom).
double CubicWeight(double x) {
  x = std::fabs(x);
  if (x < 1) return (1.5 * x - 2.5) * x * x + 1;
  if (x < 2) return ((-0.5 * x + 2.5) * x - 4) * x + 2;
  return 0;
}

// The chain from image coordinates of a face to raster pixel coordinates.
class PixelChain {
 public:
  PixelChain(const Body& body, const Mapping& mapping, const GeoReference& geo)
      : body_(body), mapping_(mapping), geo_(geo) {}

  // Raster pixel coordinates (x, y) of image point (s, t) of `face`.
  void ImageToPixel(Face face, double s, double t, double* x, double* y) const {
    const FaceUV<double> f = UnfoldAdjusted(face, SToU(s), TToV(t));
    const UV<double> uv = mapping_.Inverse(f.u, f.v);
    const LatLon ll = body_.DirectionToGeodetic(FaceUVToDirection(f.face, uv.u, uv.v));
    double d = ll.lon - geo_.west;
    d -= 360.0 * std::floor(d / 360.0);
    *x = d / geo_.lon_step;
    *y = (geo_.north - ll.lat) / geo_.lat_step;
  }

 private:
  const Body& body_;
  const Mapping& mapping_;
  const GeoReference& geo_;
};

// x continued from `from` across the antimeridian (period > 0): within half
// a period of it.
inline double Unwrap(double period, double from, double x) {
  if (period > 0) {
    const double d = x - from;
    if (d > period / 2) return x - period;
    if (d < -period / 2) return x + period;
  }
  return x;
}

// Longest run of pixels interpolated between exact points along a row.
constexpr int kSpan = 64;
// Widest coordinate cell, lattice columns (cells are as tall as a chunk).
constexpr int kCellColumns = 128;
// Cells under this many lattice steps a side go row by row (no biquadratic).
constexpr int kSmallCell = 8;
// Cells crossing a face diagonal narrower than this go row by row (narrower
// strips compute more points exactly: 8 columns cost 30% more exact points
// in a full build than 64).
constexpr int kDiagonalColumns = 64;

// Fills xs[0..n), ys[0..n) with the raster pixel coordinates of the image
// points (s0 + i ds, t), i in [0, n). The exact chain runs at both ends and
// the middle of runs of kSpan points; in between, coordinates follow the
// quadratic through those three where the exact values at the quarter points
// are within max_error / 2 of it; otherwise each half is treated alike, down to
// runs of 4 that are computed exactly; runs end at the face edges, middle and
// diagonals. In a global raster x continues across
// the antimeridian (it may leave [0, period)).
void PixelCoordinateRow(const PixelChain& chain, Face face, double s0, double ds, double t, int n,
                        double period, double max_error, double* xs, double* ys,
                        std::vector<char>& known) {
  known.assign(static_cast<std::size_t>(n), 0);
  auto exact = [&](int i) {
    if (!known[i]) chain.ImageToPixel(face, s0 + i * ds, t, &xs[i], &ys[i]);
    known[i] = 1;
  };
  auto unwrap = [&](double from, double x) { return Unwrap(period, from, x); };
  // Fills the run [a, b], whose end points are exact.
  auto refine = [&](auto&& self, int a, int b) -> void {
    if (b - a < 2) return;
    if (b - a < 4 || max_error <= 0) {
      for (int i = a + 1; i < b; ++i) exact(i);
      return;
    }
    const int m = (a + b) / 2, q1 = (a + m) / 2, q3 = (m + b) / 2;
    exact(m);
    exact(q1);
    exact(q3);
    // The quadratic through a, m, b (Lagrange form, in unwrapped x).
    const double xm = unwrap(xs[a], xs[m]), xb = unwrap(xs[a], xs[b]);
    const double fm = double(m - a) / (b - a);
    auto quad = [&](int i, double va, double vm, double vb) {
      const double f = double(i - a) / (b - a);
      return va * (f - fm) * (f - 1) / fm + vm * f * (f - 1) / (fm * (fm - 1)) +
             vb * f * (f - fm) / (1 - fm);
    };
    // The residual can peak between the check points (at up to ~1.4 times
    // their value on the tests' maps): check against half the allowed error.
    const double check = 0.5 * max_error;
    bool ok = true;
    for (int q : {q1, q3}) {
      ok = ok && std::fabs(quad(q, xs[a], xm, xb) - unwrap(xs[a], xs[q])) <= check &&
           std::fabs(quad(q, ys[a], ys[m], ys[b]) - ys[q]) <= check;
    }
    if (!ok) {
      self(self, a, m);
      self(self, m, b);
      return;
    }
    // Accepted: evaluate the quadratic as A + B f + C f^2 (coefficients once
    // per run, no division per pixel).
    auto coefficients = [&](double va, double vm, double vb, double* A, double* B, double* C) {
      // Through (0, va), (fm, vm), (1, vb).
      *A = va;
      *C = ((vm - va) / fm - (vb - va)) / (fm - 1);
      *B = (vb - va) - *C;
    };
    double ax, bx, cx, ay, by, cy;
    coefficients(xs[a], xm, xb, &ax, &bx, &cx);
    coefficients(ys[a], ys[m], ys[b], &ay, &by, &cy);
    const double inv = 1.0 / (b - a);
    for (int i = a + 1; i < b; ++i) {
      if (known[i]) continue;
      const double f = (i - a) * inv;
      xs[i] = ax + f * (bx + f * cx);
      ys[i] = ay + f * (by + f * cy);
    }
  };
  // Runs never straddle the places where the coordinates have kinks or
  // inflections that a quadratic cannot follow: the face edges s = 0 and 1
  // (where the grid continues on the next face), the face's middle u' = 0 and
  // its diagonals u' = +-v' (QSC's kinks, Everitt's |w|).
  const double v = TToV(t);
  int breaks[12] = {0, n - 1};
  int count = 2;
  for (double sb : {0.0, 1.0, 0.5, UToS(v), UToS(-v)}) {
    const double x = (sb - s0) / ds;  // fractional index of the break
    if (!(x > -1 && x < n)) continue;
    const int i = FloorInt(x);
    for (int k : {i, i + 1}) {
      if (k > 0 && k < n - 1) breaks[count++] = k;
    }
  }
  // Sorted, without repeats (a dozen at most: insertion).
  int sorted = 0;
  for (int k = 0; k < count; ++k) {
    const int value = breaks[k];
    int at = sorted;
    while (at > 0 && breaks[at - 1] > value) --at;
    if (at > 0 && breaks[at - 1] == value) continue;
    for (int m = sorted; m > at; --m) breaks[m] = breaks[m - 1];
    breaks[at] = value;
    ++sorted;
  }
  count = sorted;
  exact(0);
  for (int r = 0; r + 1 < count; ++r) {
    for (int a = breaks[r]; a < breaks[r + 1]; a += kSpan) {
      const int b = std::min(breaks[r + 1], a + kSpan);
      exact(b);
      refine(refine, a, b);
    }
  }
}

// Raster pixel coordinates of a lattice of output pixel centres: lattice
// column k is the centre of grid column k - 1 (k in [0, width + 1], one
// beyond the grid on either side), lattice row r that of grid row r.
//
// Plan(r0, r1) covers rows r0..r1 with cells, at most kCellColumns lattice columns
// wide, that never straddle the face's edges, middle lines or diagonals (the
// places where the coordinates have kinks; see PixelCoordinateRow). In a
// cell, coordinates follow the biquadratic through the exact chain at its
// corners, edge midpoints and centre where the exact chain at the 16 other
// points of the 5 x 5 grid of its halves and quarters agrees with it within
// max_error / 2; otherwise the cell splits into four, down to cells under 8
// lattice steps, whose rows go through PixelCoordinateRow. A cell past a face
// edge (tile borders) goes row by row at once; one crossing a diagonal
// splits (without checking) until under kDiagonalColumns wide, so that only a
// strip of cells along the diagonal goes row by row (its rows interpolate on
// either side of the diagonal). So the exact chain runs about 25
// times per cell (128 x 129 pixels for a chunk of 128 rows), not 4 times per 64
// pixels of every row.
class LatticeCoordinates {
 public:
  LatticeCoordinates(const PixelChain& chain, const FaceGrid& grid, double period,
                     double max_error)
      : chain_(chain), grid_(grid), period_(period), max_error_(max_error),
        columns_(grid.width + 2) {}

  // Prepares grid rows [r0, r1] (r0 >= -1, r1 <= height): all lattice
  // columns, or (`spans` not empty) the cells that reach any of the
  // lattice column ranges [first, last] in `spans` (cells do not depend on
  // one another, so those columns come out as they would with all cells).
  void Plan(int r0, int r1, std::span<const std::pair<int, int>> spans = {}) {
    cells_.clear();
    top_.clear();
    std::vector<int> rows = Breaks(r0, r1, /*rows=*/true);
    std::vector<int> cols = Breaks(0, columns_ - 1, /*rows=*/false);
    auto wanted = [&](int c0, int c1) {
      if (spans.empty()) return true;
      for (const auto& [first, last] : spans) {
        if (c0 <= last && c1 >= first) return true;
      }
      return false;
    };
    for (std::size_t a = 0; a + 1 < rows.size(); ++a) {
      Band band{rows[a], rows[a + 1], {}};
      for (std::size_t b = 0; b + 1 < cols.size(); ++b) {
        if (!wanted(cols[b], cols[b + 1])) continue;
        band.cells.push_back(Build(cols[b], cols[b + 1], rows[a], rows[a + 1], nullptr));
      }
      top_.push_back(std::move(band));
    }
  }

  // Fills xs[0..width + 2), ys with lattice row r (a row Plan covered; only
  // the planned cells' columns, and with `spans` at least the columns in
  // them, each with the value it has in the whole row); in a global raster
  // x is wrapped into [0, period).
  void Row(int r, double* xs, double* ys, std::span<const std::pair<int, int>> spans = {}) {
    for (const Band& band : top_) {
      if (r < band.r0 || r > band.r1) continue;
      for (int cell : band.cells) {
        if (spans.empty()) {
          Eval(cell, r, xs, ys);
          continue;
        }
        // Once per cell, in the same order as for the whole row: cells that
        // meet share their boundary column, which the later one writes.
        const Cell& c = cells_[cell];
        int lo = INT_MAX, hi = INT_MIN;
        for (const auto& [first, last] : spans) {
          if (first <= c.c1 && last >= c.c0) {
            lo = std::min(lo, first);
            hi = std::max(hi, last);
          }
        }
        if (lo <= hi) Eval(cell, r, xs, ys, lo, hi);
      }
      break;
    }
    if (period_ > 0) {
      // Only the columns asked for (edge strips need a few of the row's).
      auto wrap = [&](int k0, int k1) {
        for (int k = std::max(k0, 0); k <= std::min(k1, columns_ - 1); ++k) {
          double x = xs[k];
          if (x < 0) {
            x += period_;
          } else if (x >= period_) {
            x -= period_;
          }
          xs[k] = x;
        }
      };
      if (spans.empty()) {
        wrap(0, columns_ - 1);
      } else {
        for (const auto& [first, last] : spans) wrap(first, last);
      }
    }
  }

 private:
  enum class Kind { kQuadratic, kSplit, kRows };
  // The exact values on the 3 x 3 nodes of a cell (x unwrapped).
  struct Nodes {
    double x[3][3], y[3][3];  // [row node][column node]
  };
  struct Cell {
    int c0, c1, r0, r1;
    Kind kind;
    int children[4] = {-1, -1, -1, -1};  // kSplit: top-left, top-right, bottom-left, bottom-right
    int rm = 0;                           // kSplit: the split row (in both halves)
    double fm = 0.5, gm = 0.5;  // kQuadratic: the middle nodes' fractions
    Nodes nodes{};
  };
  struct Band {
    int r0, r1;
    std::vector<int> cells;
  };

  double S(int k) const { return grid_.s0 + (k - 0.5) * grid_.step; }
  double T(int r) const { return grid_.t0 + (r + 0.5) * grid_.step; }
  void Exact(int k, int r, double* x, double* y) const {
    chain_.ImageToPixel(grid_.face, S(k), T(r), x, y);
  }

  // Segment ends over [lo, hi]: every kCellColumns (columns only) and both sides of
  // the lines 0, 1/2 and 1 in s (columns) or t (rows).
  std::vector<int> Breaks(int lo, int hi, bool rows) const {
    std::vector<int> b = {lo, hi};
    if (!rows) {
      // Every kCellColumns, but for a last sliver under kSmallCell columns
      // (it would go row by row), which joins the cell before it (a grid of 256 pixels has 258 lattice
      // columns: cells of 128 and 129, not 128 + 128 + 2 that go row by row).
      for (int k = lo + kCellColumns; k < hi; k += kCellColumns) {
        if (hi - k >= kSmallCell) b.push_back(k);
      }
    }
    for (double line : {0.0, 0.5, 1.0}) {
      // Fractional index of the line.
      const double f = rows ? (line - grid_.t0) / grid_.step - 0.5 : (line - grid_.s0) / grid_.step + 0.5;
      if (!(f > lo - 1 && f < hi + 1)) continue;
      const int i = FloorInt(f);
      for (int k : {i, i + 1}) {
        if (k > lo && k < hi) b.push_back(k);
      }
    }
    std::sort(b.begin(), b.end());
    b.erase(std::unique(b.begin(), b.end()), b.end());
    return b;
  }

  // Whether the cell reaches past the face.
  bool PastFace(int c0, int c1, int r0, int r1) const {
    return S(c0) < 0 || S(c1) > 1 || T(r0) < 0 || T(r1) > 1;
  }
  // Whether the cell crosses one of the face's diagonals.
  bool CrossesDiagonal(int c0, int c1, int r0, int r1) const {
    const double sa = S(c0), sb = S(c1), ta = T(r0), tb = T(r1);
    const bool main = std::max(sa, ta) < std::min(sb, tb);           // s = t
    const bool anti = std::max(sa, 1 - tb) < std::min(sb, 1 - ta);  // s = 1 - t
    return main || anti;
  }

  // The biquadratic through `n` at fractions (f, g) of the cell.
  static double Interpolate(const double v[3][3], double fm, double gm, double f, double g) {
    const double l0 = (g - gm) * (g - 1) / gm, l1 = g * (g - 1) / (gm * (gm - 1)),
                 l2 = g * (g - gm) / (1 - gm);
    double c[3];
    for (int a = 0; a < 3; ++a) c[a] = v[0][a] * l0 + v[1][a] * l1 + v[2][a] * l2;
    const double C = ((c[1] - c[0]) / fm - (c[2] - c[0])) / (fm - 1);
    const double B = (c[2] - c[0]) - C;
    return c[0] + f * (B + f * C);
  }

  // Builds the cell [c0, c1] x [r0, r1]; `given`: its nodes, known from the
  // parent (null for a top-level cell). Returns its index.
  int Build(int c0, int c1, int r0, int r1, const Nodes* given) {
    const int index = static_cast<int>(cells_.size());
    cells_.push_back(Cell{c0, c1, r0, r1, Kind::kRows});
    if (max_error_ <= 0 || c1 - c0 < kSmallCell || r1 - r0 < kSmallCell ||
        PastFace(c0, c1, r0, r1)) {
      return index;
    }
    const int cm = (c0 + c1) / 2, rm = (r0 + r1) / 2;
    if (CrossesDiagonal(c0, c1, r0, r1)) {
      // Split until the quarters off the diagonal are smooth; those on it
      // go row by row once under kDiagonalColumns wide, a strip along the
      // diagonal (whose rows interpolate on either side of it).
      if (c1 - c0 < kDiagonalColumns) return index;
      int children[4];
      children[0] = Build(c0, cm, r0, rm, nullptr);
      children[1] = Build(cm, c1, r0, rm, nullptr);
      children[2] = Build(c0, cm, rm, r1, nullptr);
      children[3] = Build(cm, c1, rm, r1, nullptr);
      Cell& self = cells_[index];
      self.kind = Kind::kSplit;
      self.rm = rm;
      std::copy(children, children + 4, self.children);
      return index;
    }
    // The 5 x 5 grid of ends, quarters and middle along both axes.
    const int cs[5] = {c0, (c0 + cm) / 2, cm, (cm + c1) / 2, c1};
    const int rs[5] = {r0, (r0 + rm) / 2, rm, (rm + r1) / 2, r1};
    double gx[5][5], gy[5][5];
    for (int b = 0; b < 5; ++b) {
      for (int a = 0; a < 5; ++a) {
        if (given && a % 2 == 0 && b % 2 == 0) {
          gx[b][a] = given->x[b / 2][a / 2];
          gy[b][a] = given->y[b / 2][a / 2];
        } else {
          Exact(cs[a], rs[b], &gx[b][a], &gy[b][a]);
        }
      }
    }
    const double ref = gx[0][0];
    for (auto& row : gx) {
      for (double& x : row) x = Unwrap(period_, ref, x);
    }
    Cell cell{c0, c1, r0, r1, Kind::kQuadratic};
    cell.fm = double(cm - c0) / (c1 - c0);
    cell.gm = double(rm - r0) / (r1 - r0);
    for (int b = 0; b < 3; ++b) {
      for (int a = 0; a < 3; ++a) {
        cell.nodes.x[b][a] = gx[2 * b][2 * a];
        cell.nodes.y[b][a] = gy[2 * b][2 * a];
      }
    }
    // The residual can peak between the check points: check against half
    // the allowed error, as PixelCoordinateRow does.
    const double check = 0.5 * max_error_;
    bool ok = true;
    for (int b = 0; b < 5 && ok; ++b) {
      const double g = double(rs[b] - r0) / (r1 - r0);
      for (int a = (b % 2 == 0) ? 1 : 0; a < 5 && ok; a += (b % 2 == 0) ? 2 : 1) {
        const double f = double(cs[a] - c0) / (c1 - c0);
        ok = std::fabs(Interpolate(cell.nodes.x, cell.fm, cell.gm, f, g) - gx[b][a]) <= check &&
             std::fabs(Interpolate(cell.nodes.y, cell.fm, cell.gm, f, g) - gy[b][a]) <= check;
      }
    }
    if (ok) {
      cells_[index] = cell;
      return index;
    }
    // Split into four; their nodes are this grid's points.
    Nodes quarter[4];
    for (int q = 0; q < 4; ++q) {
      const int oa = (q & 1) * 2, ob = (q >> 1) * 2;
      for (int b = 0; b < 3; ++b) {
        for (int a = 0; a < 3; ++a) {
          quarter[q].x[b][a] = gx[ob + b][oa + a];
          quarter[q].y[b][a] = gy[ob + b][oa + a];
        }
      }
    }
    int children[4];
    children[0] = Build(c0, cm, r0, rm, &quarter[0]);
    children[1] = Build(cm, c1, r0, rm, &quarter[1]);
    children[2] = Build(c0, cm, rm, r1, &quarter[2]);
    children[3] = Build(cm, c1, rm, r1, &quarter[3]);
    Cell& self = cells_[index];  // after the children: cells_ may have grown
    self.kind = Kind::kSplit;
    self.rm = rm;
    std::copy(children, children + 4, self.children);
    return index;
  }

  // Lattice row r of cell `index` into xs, ys: columns [lo, hi] of it
  // (quadratic cells; a row-by-row cell always gives its whole row, whose
  // exact points depend on where it starts).
  void Eval(int index, int r, double* xs, double* ys, int lo = 0, int hi = INT_MAX) {
    const Cell& cell = cells_[index];
    switch (cell.kind) {
      case Kind::kQuadratic: {
        const double g = double(r - cell.r0) / (cell.r1 - cell.r0);
        const double gm = cell.gm;
        const double l0 = (g - gm) * (g - 1) / gm, l1 = g * (g - 1) / (gm * (gm - 1)),
                     l2 = g * (g - gm) / (1 - gm);
        double cx[3], cy[3];
        for (int a = 0; a < 3; ++a) {
          cx[a] = cell.nodes.x[0][a] * l0 + cell.nodes.x[1][a] * l1 + cell.nodes.x[2][a] * l2;
          cy[a] = cell.nodes.y[0][a] * l0 + cell.nodes.y[1][a] * l1 + cell.nodes.y[2][a] * l2;
        }
        const double fm = cell.fm;
        const double Cx = ((cx[1] - cx[0]) / fm - (cx[2] - cx[0])) / (fm - 1);
        const double Bx = (cx[2] - cx[0]) - Cx;
        const double Cy = ((cy[1] - cy[0]) / fm - (cy[2] - cy[0])) / (fm - 1);
        const double By = (cy[2] - cy[0]) - Cy;
        const double inv = 1.0 / (cell.c1 - cell.c0);
        const int k1 = std::min(cell.c1, hi);
        for (int k = std::max(cell.c0, lo); k <= k1; ++k) {
          const double f = (k - cell.c0) * inv;
          xs[k] = cx[0] + f * (Bx + f * Cx);
          ys[k] = cy[0] + f * (By + f * Cy);
        }
        break;
      }
      case Kind::kSplit: {
        const int top = r <= cell.rm ? 0 : 2;
        const int left = cell.children[top], right = cell.children[top + 1];
        Eval(left, r, xs, ys, lo, hi);
        Eval(right, r, xs, ys, lo, hi);
        break;
      }
      case Kind::kRows:
        PixelCoordinateRow(chain_, grid_.face, S(cell.c0), grid_.step, T(r), cell.c1 - cell.c0 + 1,
                           period_, max_error_, xs + cell.c0, ys + cell.c0, known_);
        break;
    }
  }

  const PixelChain& chain_;
  const FaceGrid& grid_;
  double period_, max_error_;
  int columns_;
  std::vector<Cell> cells_;
  std::vector<Band> top_;
  std::vector<char> known_;
};

// How the fast paths read taps: through the 8- or 16-bit table, or float32
// times scale plus offset; kGeneral: always the general path.
enum class Taps { kGeneral, kLut8, kLut16, kFloat32 };

// One worker's sampling of a raster of NC channels: the filtered value at
// raster pixel coordinates. The point filters have fast paths for taps that
// lie in one block (or at least in the raster, unwrapped) and are all valid;
// everything else (wrapping, poles, no data, raster edges) goes the general
// way, which gives the same values where both apply.
template <int NC>
class Sampler {
 public:
  static constexpr bool kAlpha = NC == 2 || NC == 4;

  Sampler(const RasterSource& source, ResampleFilter filter)
      : reader_(source), filter_(filter), spec_(source.spec()), d_(source.decoder()) {
    // The specialised run and footprint functions for this filter and
    // sample type.
    const bool valid_by_table = d_.lut_always_valid;
    Taps taps = Taps::kGeneral;
    if (!d_.multi_nodata) {
      switch (spec_.type) {
        case SampleType::kUInt8: taps = Taps::kLut8; break;
        case SampleType::kUInt16:
        case SampleType::kInt16: taps = Taps::kLut16; break;
        default: taps = Taps::kFloat32; break;  // float64 is stored as float32
      }
    }
    if (filter == ResampleFilter::kBicubic) taps = Taps::kGeneral;
    auto choose = [&]<ResampleFilter F>() {
      switch (taps) {
        case Taps::kGeneral: Use<F, Taps::kGeneral, true>(); break;
        case Taps::kLut8:
          valid_by_table ? Use<F, Taps::kLut8, false>() : Use<F, Taps::kLut8, true>();
          break;
        case Taps::kLut16:
          valid_by_table ? Use<F, Taps::kLut16, false>() : Use<F, Taps::kLut16, true>();
          break;
        case Taps::kFloat32: Use<F, Taps::kFloat32, true>(); break;
      }
    };
    if (filter == ResampleFilter::kNearest) {
      choose.template operator()<ResampleFilter::kNearest>();
    } else {
      choose.template operator()<ResampleFilter::kBilinear>();
    }
  }

  int period() const { return reader_.period(); }

  // out[i * NC ..] for n points (xs[i], ys[i]): the point filter's value
  // (colour un-premultiplied), NaN where the pixel under the point is not
  // valid.
  void PointRun(const double* xs, const double* ys, int n, float* out) {
    (this->*run_)(xs, ys, n, out);
  }
  // The mean of na x nb point samples spread evenly over the parallelogram
  // (ax, ay), (bx, by) around (x, y), into out[0..NC) as PointRun writes it.
  void Footprint(double x, double y, double ax, double ay, double bx, double by, int na, int nb,
                 float* out) {
    (this->*footprint_)(x, y, ax, ay, bx, by, na, nb, out);
  }
  // Valid samples of the last Footprint.
  int last_valid() const { return last_valid_; }

 private:
  using RunFn = void (Sampler::*)(const double*, const double*, int, float*);
  using FootprintFn = void (Sampler::*)(double, double, double, double, double, double, int, int,
                                        float*);

  template <ResampleFilter F, Taps K, bool kCheck>
  void Use() {
    run_ = &Sampler::Run<F, K, kCheck>;
    footprint_ = &Sampler::Mean<F, K, kCheck>;
  }

  // Writes value (premultiplied) to out, un-premultiplied, or NaN if invalid.
  [[gnu::always_inline]] static void Store(bool valid, const float* value, float* out) {
    if (!valid) {
      for (int c = 0; c < NC; ++c) out[c] = std::numeric_limits<float>::quiet_NaN();
      return;
    }
    if constexpr (kAlpha) {
      const float a = value[NC - 1];
      for (int c = 0; c < NC - 1; ++c) out[c] = a > 0 ? value[c] / a : 0.0f;
      out[NC - 1] = a;
    } else {
      for (int c = 0; c < NC; ++c) out[c] = value[c];
    }
  }

  // What the fast paths' taps need of the decoder, copied into a local of
  // each run (so that the compiler keeps it in registers: through d_ it
  // would reload it after every store to a float output).
  struct TapDecoder {
    const float* lut;
    const float* alpha_lut;
    bool float_nodata;
    float nodata_f, scale, offset;
  };
  TapDecoder TapsOfDecoder() const {
    return {d_.lut, d_.alpha_lut, d_.float_nodata, d_.nodata_f, d_.scale, d_.offset};
  }

  template <ResampleFilter F, Taps K, bool kCheck>
  void Run(const double* xs, const double* ys, int n, float* out) {
    const TapDecoder t = TapsOfDecoder();
    int i = 0;
    if constexpr (kPairs<F, K>) {
      for (; i + 2 <= n; i += 2) {
        float v[2][NC];
        bool valid[2];
        PointPair<F, K, kCheck>(t, xs + i, ys + i, v, valid);
        Store(valid[0], v[0], out + static_cast<std::size_t>(i) * NC);
        Store(valid[1], v[1], out + static_cast<std::size_t>(i + 1) * NC);
      }
    }
    for (; i < n; ++i) {
      float v[NC];
      const bool valid = Point<F, K, kCheck>(t, xs[i], ys[i], v);
      Store(valid, v, out + static_cast<std::size_t>(i) * NC);
    }
  }

  // Whether PointPair serves filter F with taps K.
  template <ResampleFilter F, Taps K>
  static constexpr bool kPairs = F == ResampleFilter::kBilinear && K != Taps::kGeneral;

  // Point at (xs[0], ys[0]) and (xs[1], ys[1]) into v[0], v[1] (valid[l]
  // as Point returns it): the tap positions and weights of both in vector
  // lanes (simd2.h: lane by lane what Point computes), the taps as Point
  // reads them; a pair that leaves the current block goes through Point.
  template <ResampleFilter F, Taps K, bool kCheck>
  [[gnu::always_inline]] void PointPair(const TapDecoder& t, const double* xs, const double* ys,
                                        float (*v)[NC], bool* valid) {
    using detail::Double2;
    using detail::Int2;
    typedef float Float2 __attribute__((vector_size(8)));
    const Double2 half = detail::Splat(0.5);
    Double2 x, y;
    std::memcpy(&x, xs, 16);
    std::memcpy(&y, ys, 16);
    const Double2 fx = x - half, fy = y - half;
    // Floor: truncate, then one less where that rounded up.
    const Int2 tx = detail::TruncateToInt(fx), ty = detail::TruncateToInt(fy);
    const Int2 ix = tx + __builtin_convertvector(fx < __builtin_convertvector(tx, Double2), Int2);
    const Int2 iy = ty + __builtin_convertvector(fy < __builtin_convertvector(ty, Double2), Int2);
    if (!InBlock(ix[0], iy[0], 1) || !InBlock(ix[1], iy[1], 1)) {
      valid[0] = Point<F, K, kCheck>(t, xs[0], ys[0], v[0]);
      valid[1] = Point<F, K, kCheck>(t, xs[1], ys[1], v[1]);
      return;
    }
    const Float2 wx = __builtin_convertvector(fx - __builtin_convertvector(ix, Double2), Float2);
    const Float2 wy = __builtin_convertvector(fy - __builtin_convertvector(iy, Double2), Float2);
    for (int l = 0; l < 2; ++l) {
      valid[l] = Bilinear<K, kCheck>(t, InCurrent<K>(ix[l], iy[l]), wx[l], wy[l], v[l]) ||
                 Sample(xs[l], ys[l], v[l]);  // a tap is not valid: the general way
    }
  }

  template <ResampleFilter F, Taps K, bool kCheck>
  void Mean(double x, double y, double ax, double ay, double bx, double by, int na, int nb,
            float* out) {
    const TapDecoder t = TapsOfDecoder();
    double acc[NC] = {};
    int count = 0;
    // The samples' offsets along a (fractions of the footprint), once per
    // footprint rather than once per sample; by reciprocals, not a division
    // each. (More samples than the table holds are computed as they come.)
    double fas[kFootprintTable];
    const bool table = na <= kFootprintTable;
    const double inv_na = 1.0 / na, inv_nb = 1.0 / nb;
    if (table) {
      for (int a = 0; a < na; ++a) fas[a] = (a + 0.5) * inv_na - 0.5;
    }
    for (int b = 0; b < nb; ++b) {
      const double fb = (b + 0.5) * inv_nb - 0.5;
      const double rx = fb * bx, ry = fb * by;
      int a = 0;
      if constexpr (kPairs<F, K>) {
        if (table) {
          for (; a + 2 <= na; a += 2) {
            const double xs[2] = {x + fas[a] * ax + rx, x + fas[a + 1] * ax + rx};
            const double ys[2] = {y + fas[a] * ay + ry, y + fas[a + 1] * ay + ry};
            float sub[2][NC];
            bool valid[2];
            PointPair<F, K, kCheck>(t, xs, ys, sub, valid);
            for (int l = 0; l < 2; ++l) {
              if (!valid[l]) continue;
              for (int c = 0; c < NC; ++c) acc[c] += sub[l][c];
              ++count;
            }
          }
        }
      }
      for (; a < na; ++a) {
        const double fa = table ? fas[a] : (a + 0.5) * inv_na - 0.5;
        float sub[NC];
        if (!Point<F, K, kCheck>(t, x + fa * ax + rx, y + fa * ay + ry, sub)) continue;
        for (int c = 0; c < NC; ++c) acc[c] += sub[c];
        ++count;
      }
    }
    float value[NC];
    for (int c = 0; c < NC; ++c) value[c] = static_cast<float>(acc[c] / std::max(count, 1));
    Store(count > 0, value, out);
    last_valid_ = count;
  }

  // Footprint sample offsets Mean keeps in a table (the CLI's cap, 64).
  static constexpr int kFootprintTable = 64;

  // Bytes of one sample as blocks store them for taps K.
  template <Taps K>
  static constexpr std::size_t kSampleBytes = K == Taps::kLut8 ? 1 : K == Taps::kLut16 ? 2 : 4;

  // Makes the block of in-raster pixel (i, j) the current one.
  void Enter(int i, int j) {
    current_ = reader_.BlockRef(i, j);  // held: the slot may be reused
    const RasterBlock& b = *current_;
    bx0_ = b.x0;
    by0_ = b.y0;
    // Blocks hold at least one pixel.
    bw_[0] = static_cast<unsigned>(b.width);
    bh_[0] = static_cast<unsigned>(b.height);
    bw_[1] = bw_[0] - 1;
    bh_[1] = bh_[0] - 1;
    stride_ = b.stride;
    base_ = b.pixels;
  }
  // The bytes of pixel (i, j) of the current block.
  template <Taps K>
  [[gnu::always_inline]] const unsigned char* InCurrent(int i, int j) const {
    return base_ + static_cast<std::size_t>(j - by0_) * stride_ +
           static_cast<std::size_t>(i - bx0_) * (NC * kSampleBytes<K>);
  }
  // Whether pixels (i..i + extra, j..j + extra) lie in the current block
  // (extra 0 or 1).
  [[gnu::always_inline]] bool InBlock(int i, int j, int extra) const {
    return static_cast<unsigned>(i - bx0_) < bw_[extra] &&
           static_cast<unsigned>(j - by0_) < bh_[extra];
  }
  [[gnu::always_inline]] bool InRaster(int i, int j, int extra) const {
    return i >= 0 && j >= 0 && i + extra < spec_.width && j + extra < spec_.height;
  }

  // The value of channel c of the pixel whose bytes start at p, and whether
  // the raw sample is the (one-channel float) nodata value.
  template <Taps K>
  [[gnu::always_inline]] static float Tap(const TapDecoder& t, const unsigned char* p, int c) {
    if constexpr (K == Taps::kLut8) {
      return (kAlpha && c == NC - 1) ? t.alpha_lut[p[c]] : t.lut[p[c]];
    } else if constexpr (K == Taps::kLut16) {
      std::uint16_t code;
      std::memcpy(&code, p + 2 * c, 2);
      return (kAlpha && c == NC - 1) ? t.alpha_lut[code] : t.lut[code];
    } else {
      float r;
      std::memcpy(&r, p + 4 * c, 4);
      if (t.float_nodata && r == t.nodata_f) return std::numeric_limits<float>::quiet_NaN();
      return r * t.scale + t.offset;
    }
  }
  // Decodes a pixel (as PixelDecoder::DecodeN does, for the cases the fast
  // paths take); false if not valid.
  template <Taps K, bool kCheck>
  [[gnu::always_inline]] static bool Decode(const TapDecoder& t, const unsigned char* p, float* v) {
    for (int c = 0; c < NC; ++c) v[c] = Tap<K>(t, p, c);
    if constexpr (kCheck) {
      bool valid = true;
      for (int c = 0; c < NC; ++c) valid = valid && v[c] - v[c] == 0;  // finite
      if (!valid) return false;
    }
    if constexpr (kAlpha) {
      for (int c = 0; c < NC - 1; ++c) v[c] *= v[NC - 1];
    }
    return true;
  }

  // The point filter F at (x, y).
  template <ResampleFilter F, Taps K, bool kCheck>
  [[gnu::always_inline]] bool Point(const TapDecoder& t, double x, double y, float* out) {
    if constexpr (K == Taps::kGeneral) {
      return Sample(x, y, out);
    } else if constexpr (F == ResampleFilter::kNearest) {
      const int i = FloorInt(x), j = FloorInt(y);
      if (!InBlock(i, j, 0)) {
        if (!InRaster(i, j, 0)) return Sample(x, y, out);
        Enter(i, j);
      }
      return Decode<K, kCheck>(t, InCurrent<K>(i, j), out);
    } else {
      const double fx = x - 0.5, fy = y - 0.5;
      const int ix = FloorInt(fx), iy = FloorInt(fy);
      constexpr std::size_t kPixel = NC * kSampleBytes<K>;
      const unsigned char* p[4];
      if (InBlock(ix, iy, 1)) [[likely]] {
        p[0] = InCurrent<K>(ix, iy);
        p[1] = p[0] + kPixel;
        p[2] = p[0] + stride_;
        p[3] = p[2] + kPixel;
      } else if (InRaster(ix, iy, 1)) {
        Enter(ix, iy);
        if (InBlock(ix, iy, 1)) {
          p[0] = InCurrent<K>(ix, iy);
          p[1] = p[0] + kPixel;
          p[2] = p[0] + stride_;
          p[3] = p[2] + kPixel;
        } else {  // taps in two or four blocks
          for (int k = 0; k < 4; ++k) {
            const int i = ix + (k & 1), j = iy + (k >> 1);
            p[k] = reader_.BlockAt(i, j)->PixelBytes(i, j);
          }
        }
      } else {
        return Sample(x, y, out);
      }
      const float wx = static_cast<float>(fx - ix), wy = static_cast<float>(fy - iy);
      if (!Mix4<K, kCheck>(t, p, wx, wy, out)) return Sample(x, y, out);
      return true;
    }
  }
  // The bilinear mix of the four taps at p[0..3] (top left, top right,
  // bottom left, bottom right) with weights wx, wy, into out; false (out
  // undefined) where a tap is not valid.
  template <Taps K, bool kCheck>
  [[gnu::always_inline]] static bool Mix4(const TapDecoder& t, const unsigned char* const p[4], float wx,
                                          float wy, float* out) {
    float tap[4][NC];
    for (int k = 0; k < 4; ++k) {
      if (!Decode<K, kCheck>(t, p[k], tap[k])) return false;
    }
    for (int c = 0; c < NC; ++c) {
      const float top = tap[0][c] + wx * (tap[1][c] - tap[0][c]);
      const float bottom = tap[2][c] + wx * (tap[3][c] - tap[2][c]);
      out[c] = top + wy * (bottom - top);
    }
    return true;
  }
  // Mix4 of the 2 x 2 pixels from p0 in the current block.
  template <Taps K, bool kCheck>
  [[gnu::always_inline]] bool Bilinear(const TapDecoder& t, const unsigned char* p0, float wx, float wy,
                                       float* out) const {
    constexpr std::size_t kPixel = NC * kSampleBytes<K>;
    const unsigned char* const p[4] = {p0, p0 + kPixel, p0 + stride_, p0 + stride_ + kPixel};
    return Mix4<K, kCheck>(t, p, wx, wy, out);
  }

  // The row of the pixel under y; y = height exactly (latitude -90 at the
  // south edge) belongs to the last row.
  int CentreRow(double y) const {
    const int cy = FloorInt(y);
    return cy == spec_.height && y <= spec_.height * (1 + 1e-12) ? spec_.height - 1 : cy;
  }

  // The general path: any filter, taps anywhere (wrapped in longitude and
  // across the poles), no data renormalised; false where the pixel under
  // (x, y) is not valid.
  [[gnu::noinline]] bool Sample(double x, double y, float* out) {
    if (filter_ == ResampleFilter::kNearest) return reader_.Get(FloorInt(x), CentreRow(y), out);
    const double fx = x - 0.5, fy = y - 0.5;
    const int ix = FloorInt(fx), iy = FloorInt(fy);
    const double wx = fx - ix, wy = fy - iy;
    if (filter_ == ResampleFilter::kBicubic) {
      float centre[NC];
      if (!reader_.Get(FloorInt(x), CentreRow(y), centre)) return false;
      if (Bicubic(ix, iy, wx, wy, out)) return true;
    }
    float p[4][NC];
    bool ok[4];
    for (int k = 0; k < 4; ++k) ok[k] = reader_.Get(ix + (k & 1), iy + (k >> 1), p[k]);
    if (ok[0] && ok[1] && ok[2] && ok[3]) {
      for (int c = 0; c < NC; ++c) {
        const float top = p[0][c] + static_cast<float>(wx) * (p[1][c] - p[0][c]);
        const float bottom = p[2][c] + static_cast<float>(wx) * (p[3][c] - p[2][c]);
        out[c] = top + static_cast<float>(wy) * (bottom - top);
      }
      return true;
    }
    const int centre = (FloorInt(x) - ix) + 2 * (CentreRow(y) - iy);
    if (centre < 0 || centre > 3 || !ok[centre]) return false;
    // Some taps missing: renormalise over the valid ones.
    double acc[NC] = {}, wsum = 0;
    const double w[4] = {(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy};
    for (int k = 0; k < 4; ++k) {
      if (!ok[k] || w[k] == 0) continue;
      for (int c = 0; c < NC; ++c) acc[c] += w[k] * p[k][c];
      wsum += w[k];
    }
    if (!(wsum > 0)) {  // the centre tap has weight 0 only at an exact pixel edge
      for (int c = 0; c < NC; ++c) out[c] = p[centre][c];
      return true;
    }
    for (int c = 0; c < NC; ++c) out[c] = static_cast<float>(acc[c] / wsum);
    return true;
  }

  bool Bicubic(int ix, int iy, double wx, double wy, float* out) {
    double kx[4], ky[4];
    for (int k = 0; k < 4; ++k) {
      kx[k] = CubicWeight(wx - (k - 1));
      ky[k] = CubicWeight(wy - (k - 1));
    }
    double acc[NC] = {};
    for (int b = 0; b < 4; ++b) {
      for (int a = 0; a < 4; ++a) {
        float p[NC];
        if (!reader_.Get(ix - 1 + a, iy - 1 + b, p)) return false;
        const double w = kx[a] * ky[b];
        for (int c = 0; c < NC; ++c) acc[c] += w * p[c];
      }
    }
    for (int c = 0; c < NC; ++c) out[c] = static_cast<float>(acc[c]);
    return true;
  }

  PixelReader reader_;
  ResampleFilter filter_;
  const RasterSpec& spec_;
  const PixelDecoder& d_;
  RunFn run_ = nullptr;
  FootprintFn footprint_ = nullptr;
  int last_valid_ = 0;
  // The current block of the fast paths (none at first: width 0).
  std::shared_ptr<const RasterBlock> current_;
  int bx0_ = 0, by0_ = 0;
  unsigned bw_[2] = {0, 0}, bh_[2] = {0, 0};  // width, width - 1 (height likewise)
  std::size_t stride_ = 0;
  const unsigned char* base_ = nullptr;
};

constexpr int kChunkRows = 128;
// Rows ResampleRows hands to its sink at a time (a chunk in two bands, so
// that the workers' buffers stay small).
constexpr int kSinkRows = 32;

// Resamples rows [j0, j1) of `grid` into out (rows j0.. at out[0]): one
// worker's chunk.
template <int NC>
class ChunkResampler {
 public:
  ChunkResampler(const RasterSource& source, const Body& body, const Mapping& mapping,
                 const FaceGrid& grid, const ResampleOptions& options)
      : grid_(grid),
        sampler_(source, options.filter),
        chain_(body, mapping, source.spec().geo),
        half_period_(sampler_.period() / 2.0),
        // x wraps every 360 degrees (PixelChain) also where the raster is
        // not global: a step across the wrap is the shorter way round.
        half_wrap_(half_period_ > 0 ? half_period_ : 180.0 / source.spec().geo.lon_step),
        cap_(std::max(1, options.max_supersample)),
        lattice_(chain_, grid_, 2 * half_period_, options.max_coordinate_error),
        columns_(grid.width + 2),
        column_region_(static_cast<std::size_t>(grid.width) + 1) {
    for (auto& r : rows_) {
      r.x.resize(columns_);
      r.y.resize(columns_);
    }
    // Which face region a lattice point lies in: the grid's face (0), past
    // one of its edges (1..4), or past a corner (-1, where only three faces
    // meet and UnfoldAdjusted clamps).
    for (int i = 0; i <= grid.width; ++i) {
      const double s = grid.s0 + (i + 0.5) * grid.step;
      column_region_[i] = s < 0 ? 1 : s > 1 ? 2 : 0;
      if (i < grid.width && column_region_[i] != 0) interior_ = false;
    }
    wide_.resize(grid.width);
  }

  // Resamples rows [j0, j1) into `out`, which holds `band` rows: rows go
  // to out in bands of that many, each handed to deliver(first, end, out)
  // when complete.
  // Resamples rows [j0, j1) into `out`, which holds `band` rows: rows go
  // to out in bands of that many, each handed to deliver(first, end, out)
  // when complete. With `rects`, only the pixels inside them (the others
  // are left alone), with the values the whole chunk would give them.
  // Where Run also writes each pixel's coverage (grid rows, from row 0);
  // null: nowhere.
  void set_coverage(float* coverage) { coverage_ = coverage; }

  template <typename Deliver>
  void Run(int j0, int j1, float* out, int band, Deliver&& deliver,
           std::span<const PixelRect> rects = {}) {
    const int w = grid_.width;
    // The lattice columns the pixels wanted need (a pixel's own and its two
    // neighbours', for the footprint), and whether any row of the chunk is.
    std::vector<std::pair<int, int>> spans;
    if (!rects.empty()) {
      for (const PixelRect& r : rects) {
        if (r.y0 < j1 && r.y1 > j0 && r.x0 < r.x1) spans.emplace_back(r.x0, r.x1 + 1);
      }
      if (spans.empty()) return;
    }
    int band_start = j0;
    lattice_.Plan(j0 - 1, j1, spans);
    // With rects, only the lattice rows a rect's pixels need (their own and
    // the two beside them) and, in each, only the columns of the rects that
    // need it (a tile's side strips need every row, but two columns of it).
    std::vector<std::pair<int, int>> row_spans;
    auto lattice_row = [&](int r, Row* row) {
      if (rects.empty()) {
        lattice_.Row(r, row->x.data(), row->y.data());
        return;
      }
      row_spans.clear();
      for (const PixelRect& rect : rects) {
        if (r >= rect.y0 - 1 && r <= rect.y1 && rect.x0 < rect.x1) row_spans.emplace_back(rect.x0, rect.x1 + 1);
      }
      if (!row_spans.empty()) lattice_.Row(r, row->x.data(), row->y.data(), row_spans);
    };
    // Coordinate rows j - 1, j, j + 1 in turn.
    Row* prev = &rows_[0];
    Row* cur = &rows_[1];
    Row* next = &rows_[2];
    lattice_row(j0 - 1, prev);
    lattice_row(j0, cur);
    for (int j = j0; j < j1; ++j) {
      lattice_row(j + 1, next);
      float* row = out + static_cast<std::size_t>(j - band_start) * w * NC;
      const Rows r{j, cur, next, prev};
      if (rects.empty()) {
        SampleRow(r, 0, w, row);
      } else {
        for (const PixelRect& rect : rects) {
          if (j >= rect.y0 && j < rect.y1) SampleRow(r, std::max(0, rect.x0), std::min(w, rect.x1), row);
        }
      }
      if (j + 1 - band_start == band || j + 1 == j1) {
        deliver(band_start, j + 1, static_cast<const float*>(out));
        band_start = j + 1;
      }
      Row* done = prev;
      prev = cur;
      cur = next;
      next = done;
    }
  }

 private:
  struct Row {
    std::vector<double> x, y;
  };
  // Grid row j's coordinate rows: its own, the next and the previous.
  struct Rows {
    int j;
    const Row *cur, *next, *prev;
  };

  // Pixels [a, b) of grid row r.j into row (the row's first pixel at row).
  void SampleRow(const Rows& r, int a, int b, float* row) {
    if (a >= b) return;
    const int w = grid_.width;
    const int rt = RowRegion(r.j), rt_next = RowRegion(r.j + 1);
    const double* x = r.cur->x.data() + 1;  // pixel i at x[i]
    const double* y = r.cur->y.data() + 1;
    const double* xn = r.next->x.data() + 1;
    const double* yn = r.next->y.data() + 1;
    const double* xp = r.prev->x.data() + 1;
    const double* yp = r.prev->y.data() + 1;
    // Which pixels cover 1.5 input pixels or more along an axis (their
    // value is a footprint mean); the others are point samples.
    std::uint8_t* wide = wide_.data();
    if (cap_ == 1) {
      std::fill(wide + a, wide + b, 0);
    } else if (rt == 0 && rt_next == 0 && interior_) {
      // Forward differences throughout (but for the last pixel, whose
      // right neighbour may lie on another face): a loop that vectorises.
      // Across the antimeridian a step is the shorter way round (x is
      // wrapped into [0, period)); only its length matters here, and the
      // test gives what FootprintOf gives.
      const double period = 2 * half_wrap_;
      const int last = std::min(b, w - 1);
      // Two pixels at a time (simd2.h: the same arithmetic lane by lane).
      using detail::Double2;
      using detail::Mask2;
      const Double2 period2 = detail::Splat(period), limit = detail::Splat(2.25);
      int i = a;
      for (; i + 2 <= last; i += 2) {
        Double2 x0, x1, xn0, y0, y1, yn0;
        std::memcpy(&x0, x + i, 16);
        std::memcpy(&x1, x + i + 1, 16);
        std::memcpy(&xn0, xn + i, 16);
        std::memcpy(&y0, y + i, 16);
        std::memcpy(&y1, y + i + 1, 16);
        std::memcpy(&yn0, yn + i, 16);
        Double2 ax = detail::Abs(x1 - x0), bx = detail::Abs(xn0 - x0);
        const Double2 ax_other = period2 - ax, bx_other = period2 - bx;
        ax = ax_other < ax ? ax_other : ax;  // std::min(ax, period - ax)
        bx = bx_other < bx ? bx_other : bx;
        const Double2 ay = y1 - y0, by = yn0 - y0;
        const Mask2 hit = (ax * ax + ay * ay >= limit) | (bx * bx + by * by >= limit);
        wide[i] = hit[0] != 0;
        wide[i + 1] = hit[1] != 0;
      }
      for (; i < last; ++i) {
        double ax = std::fabs(x[i + 1] - x[i]), bx = std::fabs(xn[i] - x[i]);
        ax = std::min(ax, period - ax);
        bx = std::min(bx, period - bx);
        const double ay = y[i + 1] - y[i], by = yn[i] - y[i];
        wide[i] = (ax * ax + ay * ay >= 2.25) | (bx * bx + by * by >= 2.25);
      }
      if (b == w) {
        const Extent extent = FootprintOf(w - 1, rt, rt_next, x, y, xn, yn, xp, yp);
        wide[w - 1] = extent.na > 1 || extent.nb > 1;
      }
    } else {
      for (int i = a; i < b; ++i) {
        const Extent extent = FootprintOf(i, rt, rt_next, x, y, xn, yn, xp, yp);
        wide[i] = extent.na > 1 || extent.nb > 1;
      }
    }
    // Runs of point samples between footprint means.
    for (int i = a; i < b;) {
      const auto* hit = static_cast<const std::uint8_t*>(std::memchr(wide + i, 1, b - i));
      const int end = hit ? static_cast<int>(hit - wide) : b;
      if (end > i) sampler_.PointRun(x + i, y + i, end - i, row + static_cast<std::size_t>(i) * NC);
      float* cov = coverage_ ? coverage_ + static_cast<std::size_t>(r.j) * w : nullptr;
      if (cov) {
        for (int k = i; k < end; ++k) {
          const float v = row[static_cast<std::size_t>(k) * NC];
          cov[k] = v == v ? 1.0f : 0.0f;
        }
      }
      if (end == b) break;
      const Extent e = FootprintOf(end, rt, rt_next, x, y, xn, yn, xp, yp);
      // Box filter over the footprint: the mean of na x nb samples.
      sampler_.Footprint(x[end], y[end], e.ax, e.ay, e.bx, e.by, e.na, e.nb,
                         row + static_cast<std::size_t>(end) * NC);
      if (cov) {
        cov[end] = static_cast<float>(sampler_.last_valid()) / static_cast<float>(e.na * e.nb);
      }
      i = end + 1;
    }
  }
  // A pixel's footprint: its steps to the neighbouring pixel centres along
  // its two axes, in input pixels, and the samples per axis of its mean.
  struct Extent {
    double ax, ay, bx, by;
    int na, nb;
  };
  // The footprint of pixel i of a row (coordinates x, y; the next row's xn,
  // yn; the previous row's xp, yp), from the difference to the next pixel
  // centre, or to the previous one where the next lies on another face (so
  // that a border pixel and the neighbouring face's own pixel get the same
  // footprint).
  Extent FootprintOf(int i, int rt, int rt_next, const double* x, const double* y,
                     const double* xn, const double* yn, const double* xp,
                     const double* yp) const {
    const int rs = column_region_[i];
    const bool corner = rs && rt;
    const bool fwd_a = column_region_[i + 1] == rs && !corner;
    const bool fwd_b = rt_next == rt && !corner;
    Extent e;
    e.ax = fwd_a ? x[i + 1] - x[i] : x[i] - x[i - 1];
    e.bx = fwd_b ? xn[i] - x[i] : x[i] - xp[i];
    e.ay = fwd_a ? y[i + 1] - y[i] : y[i] - y[i - 1];
    e.by = fwd_b ? yn[i] - y[i] : y[i] - yp[i];
    if (e.ax > half_wrap_) e.ax -= 2 * half_wrap_;
    if (e.ax < -half_wrap_) e.ax += 2 * half_wrap_;
    if (e.bx > half_wrap_) e.bx -= 2 * half_wrap_;
    if (e.bx < -half_wrap_) e.bx += 2 * half_wrap_;
    const double ea2 = e.ax * e.ax + e.ay * e.ay, eb2 = e.bx * e.bx + e.by * e.by;
    // Samples per axis: the extent rounded to the nearest integer, where it
    // is 1.5 or more.
    e.na = ea2 >= 2.25 ? std::min(cap_, static_cast<int>(std::sqrt(ea2) + 0.5)) : 1;
    e.nb = eb2 >= 2.25 ? std::min(cap_, static_cast<int>(std::sqrt(eb2) + 0.5)) : 1;
    return e;
  }

  int RowRegion(int j) const {
    const double t = grid_.t0 + (j + 0.5) * grid_.step;
    return t < 0 ? 3 : t > 1 ? 4 : 0;
  }

  const FaceGrid& grid_;
  Sampler<NC> sampler_;
  PixelChain chain_;
  double half_period_;
  double half_wrap_;  // half of 360 degrees in columns: steps are corrected by it
  int cap_;
  LatticeCoordinates lattice_;
  int columns_;
  std::vector<int> column_region_;
  bool interior_ = true;  // every pixel column lies on the grid's face
  float* coverage_ = nullptr;
  std::vector<std::uint8_t> wide_;
  Row rows_[3];
};

// Runs the chunks of `grid` on the workers: a chunk's rows go to target(j0)
// where that is not null, else to the worker's own buffer, handed to
// deliver(first, end, values) band by band.
template <typename Target, typename Deliver>
void RunChunks(const RasterSource& source, const Body& body, const Mapping& mapping,
               const FaceGrid& grid, const ResampleOptions& options, Target target,
               Deliver deliver, std::span<const PixelRect> rects = {},
               float* coverage = nullptr) {
  const int nc = source.spec().channels;
  const int chunks = (grid.height + kChunkRows - 1) / kChunkRows;
  // Each worker resamples the chunks it takes with its own resampler (made
  // at its first chunk) and buffer; a chunk's values do not depend on which
  // worker computes it.
  const std::size_t workers = static_cast<std::size_t>(internal::WorkerThreads(options.threads));
  auto work = [&](auto channels) {
    constexpr int NC = decltype(channels)::value;
    std::vector<std::unique_ptr<ChunkResampler<NC>>> resamplers(workers);
    std::vector<std::vector<float>> own(workers);
    internal::ParallelFor(static_cast<std::size_t>(chunks), options.threads,
                          [&](std::size_t c, int w) {
      std::unique_ptr<ChunkResampler<NC>>& chunk = resamplers[static_cast<std::size_t>(w)];
      if (!chunk) {
        chunk = std::make_unique<ChunkResampler<NC>>(source, body, mapping, grid, options);
        chunk->set_coverage(coverage);
      }
      const int j0 = static_cast<int>(c) * kChunkRows, j1 = std::min(grid.height, j0 + kChunkRows);
      if (float* values = target(j0)) {
        chunk->Run(j0, j1, values, kChunkRows, [](int, int, const float*) {}, rects);
      } else {
        // Into this worker's buffer, handed over in bands of kSinkRows.
        std::vector<float>& buffer = own[static_cast<std::size_t>(w)];
        buffer.resize(static_cast<std::size_t>(kSinkRows) * grid.width * NC);
        chunk->Run(j0, j1, buffer.data(), kSinkRows, deliver);
      }
    });
  };
  switch (nc) {
    case 1: work(std::integral_constant<int, 1>{}); break;
    case 2: work(std::integral_constant<int, 2>{}); break;
    case 3: work(std::integral_constant<int, 3>{}); break;
    default: work(std::integral_constant<int, 4>{}); break;
  }
}

}  // namespace

const char* ResampleFilterName(ResampleFilter filter) {
  switch (filter) {
    case ResampleFilter::kNearest: return "nearest";
    case ResampleFilter::kBilinear: return "bilinear";
    case ResampleFilter::kBicubic: return "bicubic";
  }
  return "unknown";
}

std::optional<ResampleFilter> ParseResampleFilter(std::string_view name) {
  for (ResampleFilter f :
       {ResampleFilter::kNearest, ResampleFilter::kBilinear, ResampleFilter::kBicubic}) {
    if (name == ResampleFilterName(f)) return f;
  }
  return std::nullopt;
}

void Resample(const RasterSource& source, const Body& body, const Mapping& mapping,
              const FaceGrid& grid, const ResampleOptions& options, float* out) {
  const std::size_t row_floats = static_cast<std::size_t>(grid.width) * source.spec().channels;
  RunChunks(
      source, body, mapping, grid, options, [&](int j0) { return out + j0 * row_floats; },
      [](int, int, const float*) {});  // never called: rows go straight to out
}

void ResampleCoverage(const RasterSource& source, const Body& body, const Mapping& mapping,
                      const FaceGrid& grid, const ResampleOptions& options, float* out,
                      float* coverage, std::span<const PixelRect> rects) {
  const std::size_t row_floats = static_cast<std::size_t>(grid.width) * source.spec().channels;
  RunChunks(
      source, body, mapping, grid, options, [&](int j0) { return out + j0 * row_floats; },
      [](int, int, const float*) {}, rects, coverage);
}

void ResampleRows(const RasterSource& source, const Body& body, const Mapping& mapping,
                  const FaceGrid& grid, const ResampleOptions& options, const ResampleSink& sink) {
  RunChunks(
      source, body, mapping, grid, options, [](int) -> float* { return nullptr; },
      [&](int j0, int j1, const float* values) { sink(j0, j1, values); });
}

void ResamplePixels(const RasterSource& source, const Body& body, const Mapping& mapping,
                    const FaceGrid& grid, const ResampleOptions& options,
                    std::span<const PixelRect> rects, float* out) {
  if (rects.empty()) return;
  const std::size_t row_floats = static_cast<std::size_t>(grid.width) * source.spec().channels;
  RunChunks(
      source, body, mapping, grid, options, [&](int j0) { return out + j0 * row_floats; },
      [](int, int, const float*) {}, rects);
}

std::vector<float> Resample(const RasterSource& source, const Body& body, const Mapping& mapping,
                            const FaceGrid& grid, const ResampleOptions& options) {
  std::vector<float> out(static_cast<std::size_t>(grid.width) * grid.height *
                         source.spec().channels);
  Resample(source, body, mapping, grid, options, out.data());
  return out;
}

}  // namespace planet
