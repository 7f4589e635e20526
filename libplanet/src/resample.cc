#include "planet/resample.h"

#include <algorithm>
#include <bit>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>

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

  // The block holding in-range pixel (i, j) (0 <= i < width, 0 <= j < height).
  // A direct-mapped table of this thread's recent blocks keeps most lookups
  // away from the shared cache (its lock and reference counts).
  [[gnu::always_inline]] const RasterBlock* BlockAt(int i, int j) {
    const int bx = i >> shift_, by = j >> shift_;
    const long long key = static_cast<long long>(by) * columns_ + bx;
    Slot& s = slots_[((by & 15) << 4) | (bx & 15)];
    if (s.key != key) [[unlikely]] {
      s.block = source_.Block(i, j);
      s.key = key;
    }
    return s.block.get();
  }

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

// One worker's state: the reader and the chain from image to pixel coords,
// for a raster of NC channels.
template <int NC>
class Sampler {
 public:
  Sampler(const RasterSource& source, const Body& body, const Mapping& mapping,
          ResampleFilter filter)
      : reader_(source), body_(body), mapping_(mapping), filter_(filter),
        spec_(source.spec()) {}

  int period() const { return reader_.period(); }

  // Raster pixel coordinates (x, y) of image point (s, t) of `face`.
  void ImageToPixel(Face face, double s, double t, double* x, double* y) const {
    const FaceUV<double> f = UnfoldAdjusted(face, SToU(s), TToV(t));
    const UV<double> uv = mapping_.Inverse(f.u, f.v);
    const LatLon ll = body_.DirectionToGeodetic(FaceUVToDirection(f.face, uv.u, uv.v));
    double d = ll.lon - spec_.geo.west;
    d -= 360.0 * std::floor(d / 360.0);
    *x = d / spec_.geo.lon_step;
    *y = (spec_.geo.north - ll.lat) / spec_.geo.lat_step;
  }

  // The filtered value at raster pixel coordinates (x, y) into out[0..nc);
  // false where the pixel under (x, y) is not valid.
  bool Sample(double x, double y, float* out) {
    if (filter_ == ResampleFilter::kNearest) {
      int cy = FloorInt(y);
      if (cy == spec_.height && y <= spec_.height * (1 + 1e-12)) cy = spec_.height - 1;  // lat -90
      return reader_.Get(FloorInt(x), cy, out);
    }
    const double fx = x - 0.5, fy = y - 0.5;
    const int ix = FloorInt(fx), iy = FloorInt(fy);
    const double wx = fx - ix, wy = fy - iy;
    if (filter_ == ResampleFilter::kBicubic) {
      float centre[NC];
      if (!reader_.Get(FloorInt(x), CentreRow(y), centre)) return false;
      if (Bicubic(ix, iy, wx, wy, out)) return true;
    }
    // The four taps; the pixel under (x, y) is one of them.
    float p[4][NC];
    bool ok[4];
    const RasterBlock* b = nullptr;
    if (ix >= 0 && iy >= 0 && ix + 1 < spec_.width && iy + 1 < spec_.height) {
      b = reader_.BlockAt(ix, iy);
      if (ix + 1 >= b->x0 + b->width || iy + 1 >= b->y0 + b->height) b = nullptr;
    }
    if (b && b->type == SampleType::kUInt8 && reader_.decoder().lut_always_valid &&
        !reader_.decoder().alpha) {
      // The common imagery case: 8-bit, no alpha, no nodata: all four taps
      // valid, decoded by table from one base pointer.
      const float* lut = reader_.decoder().lut;
      const unsigned char* p00 = b->PixelBytes(ix, iy);
      const std::size_t row = static_cast<std::size_t>(b->width) * NC;
      const float fwx = static_cast<float>(wx), fwy = static_cast<float>(wy);
      for (int c = 0; c < NC; ++c) {
        const float v00 = lut[p00[c]], v10 = lut[p00[NC + c]];
        const float v01 = lut[p00[row + c]], v11 = lut[p00[row + NC + c]];
        const float top = v00 + fwx * (v10 - v00), bottom = v01 + fwx * (v11 - v01);
        out[c] = top + fwy * (bottom - top);
      }
      return true;
    }
    if constexpr (NC == 1) {
      // One-channel elevation: four values from one base pointer; any NaN
      // (no data) goes the general way below.
      if (b && (b->type != SampleType::kUInt8) && !reader_.decoder().float_nodata &&
          !reader_.decoder().multi_nodata) {
        const unsigned char* p00 = b->PixelBytes(ix, iy);
        const std::size_t row = static_cast<std::size_t>(b->width);
        float v[4];
        if (b->type == SampleType::kFloat32) {
          const float* f = reinterpret_cast<const float*>(p00);
          const PixelDecoder& d = reader_.decoder();
          v[0] = f[0] * d.scale + d.offset;
          v[1] = f[1] * d.scale + d.offset;
          v[2] = f[row] * d.scale + d.offset;
          v[3] = f[row + 1] * d.scale + d.offset;
        } else {
          const std::uint16_t* q = reinterpret_cast<const std::uint16_t*>(p00);
          const float* lut = reader_.decoder().lut;
          v[0] = lut[q[0]];
          v[1] = lut[q[1]];
          v[2] = lut[q[row]];
          v[3] = lut[q[row + 1]];
        }
        if (v[0] - v[0] == 0 && v[1] - v[1] == 0 && v[2] - v[2] == 0 && v[3] - v[3] == 0) {
          const float fwx = static_cast<float>(wx), fwy = static_cast<float>(wy);
          const float top = v[0] + fwx * (v[1] - v[0]), bottom = v[2] + fwx * (v[3] - v[2]);
          out[0] = top + fwy * (bottom - top);
          return true;
        }
      }
    }
    if (b) {  // all four inside one block: no wrapping, one lookup
      const PixelDecoder& d = reader_.decoder();
      ok[0] = d.DecodeN<NC>(*b, ix, iy, p[0]);
      ok[1] = d.DecodeN<NC>(*b, ix + 1, iy, p[1]);
      ok[2] = d.DecodeN<NC>(*b, ix, iy + 1, p[2]);
      ok[3] = d.DecodeN<NC>(*b, ix + 1, iy + 1, p[3]);
    } else {
      for (int k = 0; k < 4; ++k) ok[k] = reader_.Get(ix + (k & 1), iy + (k >> 1), p[k]);
    }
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

 private:
  // The row of the pixel under y; y = height exactly (latitude -90 at the
  // south edge) belongs to the last row.
  int CentreRow(double y) const {
    const int cy = FloorInt(y);
    return cy == spec_.height && y <= spec_.height * (1 + 1e-12) ? spec_.height - 1 : cy;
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
        for (int c = 0; c < nc_; ++c) acc[c] += w * p[c];
      }
    }
    for (int c = 0; c < nc_; ++c) out[c] = static_cast<float>(acc[c]);
    return true;
  }

  PixelReader reader_;
  const Body& body_;
  const Mapping& mapping_;
  ResampleFilter filter_;
  const RasterSpec& spec_;
  static constexpr int nc_ = NC;
};

constexpr int kChunkRows = 32;

// Longest run of pixels interpolated between exact points.
constexpr int kSpan = 64;

// Fills xs[0..n), ys[0..n) with the raster pixel coordinates of the image
// points (s0 + i ds, t), i in [0, n). The exact chain runs at both ends and
// the middle of runs of kSpan points; in between, coordinates follow the
// quadratic through those three where the exact values at the quarter points
// are within max_error / 2 of it; otherwise each half is treated alike, down to
// runs of 4 that are computed exactly; runs end at the face edges, middle and
// diagonals. In a global raster x continues across
// the antimeridian (it may leave [0, period)); PixelReader wraps it back.
template <typename SamplerType>
void PixelCoordinateRow(const SamplerType& sampler, Face face, double s0, double ds, double t, int n,
                        double period, double max_error, double* xs, double* ys,
                        std::vector<char>& known) {
  known.assign(static_cast<std::size_t>(n), 0);
  auto exact = [&](int i) {
    if (!known[i]) sampler.ImageToPixel(face, s0 + i * ds, t, &xs[i], &ys[i]);
    known[i] = 1;
  };
  auto unwrap = [&](double from, double x) {
    if (period > 0) {
      const double d = x - from;
      if (d > period / 2) return x - period;
      if (d < -period / 2) return x + period;
    }
    return x;
  };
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
  std::vector<int> breaks = {0, n - 1};
  for (double sb : {0.0, 1.0, 0.5, UToS(v), UToS(-v)}) {
    const double x = (sb - s0) / ds;  // fractional index of the break
    const int i = static_cast<int>(std::floor(x));
    for (int k : {i, i + 1}) {
      if (k > 0 && k < n - 1) breaks.push_back(k);
    }
  }
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  exact(0);
  for (std::size_t r = 0; r + 1 < breaks.size(); ++r) {
    for (int a = breaks[r]; a < breaks[r + 1]; a += kSpan) {
      const int b = std::min(breaks[r + 1], a + kSpan);
      exact(b);
      refine(refine, a, b);
    }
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
  const int nc = source.spec().channels;
  const bool alpha = source.spec().has_alpha();
  const int chunks = (grid.height + kChunkRows - 1) / kChunkRows;
  int threads = options.threads > 0 ? options.threads
                                    : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, std::max(1, chunks));
  const int cap = std::max(1, options.max_supersample);
  const float kNaN = std::numeric_limits<float>::quiet_NaN();

  std::atomic<int> next_chunk{0};
  std::mutex error_mutex;
  std::exception_ptr error;

  auto work = [&](auto channels) {
    constexpr int NC = decltype(channels)::value;
    try {
      Sampler<NC> sampler(source, body, mapping, options.filter);
      const double half_period = sampler.period() / 2.0;
      const int w = grid.width;
      // Pixel coordinates of pixel centres on a lattice one wider than the
      // chunk on every side (columns -1..w, rows j0-1..j1), for the
      // differences that give each pixel's footprint.
      const int lw = w + 2;
      std::vector<double> xs(static_cast<std::size_t>(kChunkRows + 2) * lw);
      std::vector<double> ys(xs.size());
      std::vector<char> known;
      float value[4], sub[4];
      // Which face region a lattice point lies in: the grid's face (0), past
      // one of its edges (1..4), or past a corner (-1, where only three faces
      // meet and UnfoldAdjusted clamps).
      std::vector<int> column_region(static_cast<std::size_t>(w) + 1);
      for (int i = 0; i <= w; ++i) {
        const double s = grid.s0 + (i + 0.5) * grid.step;
        column_region[i] = s < 0 ? 1 : s > 1 ? 2 : 0;
      }
      auto row_region = [&](int j) {
        const double t = grid.t0 + (j + 0.5) * grid.step;
        return t < 0 ? 3 : t > 1 ? 4 : 0;
      };
      auto region = [&](int i, int rt) {
        const int rs = column_region[i];
        return rs && rt ? -1 : rs + rt;
      };
      for (int chunk; (chunk = next_chunk.fetch_add(1)) < chunks;) {
        const int j0 = chunk * kChunkRows, j1 = std::min(grid.height, j0 + kChunkRows);
        for (int j = j0 - 1; j <= j1; ++j) {
          const std::size_t k = static_cast<std::size_t>(j - j0 + 1) * lw;
          PixelCoordinateRow(sampler, grid.face, grid.s0 - 0.5 * grid.step, grid.step,
                             grid.t0 + (j + 0.5) * grid.step, lw, 2 * half_period,
                             options.max_coordinate_error, &xs[k], &ys[k], known);
        }
        for (int j = j0; j < j1; ++j) {
          float* row = out + static_cast<std::size_t>(j) * w * nc;
          const int rt_here = row_region(j), rt_next = row_region(j + 1);
          for (int i = 0; i < w; ++i) {
            const std::size_t k = static_cast<std::size_t>(j - j0 + 1) * lw + (i + 1);
            // The pixel's extent in input pixels along its two axes, from
            // the difference to the next pixel centre, or to the previous one
            // where the next lies on another face (so that a border pixel
            // and the neighbouring face's own pixel get the same footprint).
            const int here = region(i, rt_here);
            const bool fwd_a = region(i + 1, rt_here) == here && here >= 0;
            const bool fwd_b = region(i, rt_next) == here && here >= 0;
            const std::size_t ka = fwd_a ? k + 1 : k - 1, kb = fwd_b ? k + lw : k - lw;
            const double sa = fwd_a ? 1 : -1, sb = fwd_b ? 1 : -1;
            double ax = sa * (xs[ka] - xs[k]), bx = sb * (xs[kb] - xs[k]);
            if (half_period > 0) {
              if (ax > half_period) ax -= 2 * half_period;
              if (ax < -half_period) ax += 2 * half_period;
              if (bx > half_period) bx -= 2 * half_period;
              if (bx < -half_period) bx += 2 * half_period;
            }
            const double ay0 = sa * (ys[ka] - ys[k]), by0 = sb * (ys[kb] - ys[k]);
            const double ea2 = ax * ax + ay0 * ay0, eb2 = bx * bx + by0 * by0;
            // Samples per axis: the extent rounded to the nearest integer.
            int na = 1, nb = 1;
            if (ea2 >= 2.25) na = std::min(cap, static_cast<int>(std::sqrt(ea2) + 0.5));
            if (eb2 >= 2.25) nb = std::min(cap, static_cast<int>(std::sqrt(eb2) + 0.5));
            float* px = row + static_cast<std::size_t>(i) * nc;
            bool valid = false;
            if (na == 1 && nb == 1) {
              valid = sampler.Sample(xs[k], ys[k], value);
            } else {
              // Box filter over the footprint: the mean of na x nb samples.
              double acc[4] = {0, 0, 0, 0};
              int count = 0;
              const double ay = ay0, by = by0;
              for (int b = 0; b < nb; ++b) {
                const double fb = (b + 0.5) / nb - 0.5;
                for (int a = 0; a < na; ++a) {
                  const double fa = (a + 0.5) / na - 0.5;
                  const double x = xs[k] + fa * ax + fb * bx, y = ys[k] + fa * ay + fb * by;
                  if (!sampler.Sample(x, y, sub)) continue;
                  for (int c = 0; c < nc; ++c) acc[c] += sub[c];
                  ++count;
                }
              }
              valid = count > 0;
              for (int c = 0; c < nc; ++c) value[c] = static_cast<float>(acc[c] / std::max(count, 1));
            }
            if (!valid) {
              std::fill(px, px + nc, kNaN);
              continue;
            }
            if (alpha) {  // un-premultiply colour
              const float a = value[nc - 1];
              for (int c = 0; c < nc - 1; ++c) px[c] = a > 0 ? value[c] / a : 0.0f;
              px[nc - 1] = a;
            } else {
              std::copy(value, value + nc, px);
            }
          }
        }
      }
    } catch (...) {
      std::lock_guard lock(error_mutex);
      if (!error) error = std::current_exception();
      next_chunk = chunks;  // stop the others
    }
  };

  auto run = [&] {
    switch (nc) {
      case 1: work(std::integral_constant<int, 1>{}); break;
      case 2: work(std::integral_constant<int, 2>{}); break;
      case 3: work(std::integral_constant<int, 3>{}); break;
      default: work(std::integral_constant<int, 4>{}); break;
    }
  };
  if (threads == 1) {
    run();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(run);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
}

std::vector<float> Resample(const RasterSource& source, const Body& body, const Mapping& mapping,
                            const FaceGrid& grid, const ResampleOptions& options) {
  std::vector<float> out(static_cast<std::size_t>(grid.width) * grid.height *
                         source.spec().channels);
  Resample(source, body, mapping, grid, options, out.data());
  return out;
}

}  // namespace planet
