#include "planet/resample.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>

namespace planet {
namespace {

// Reads pixels of one raster for one thread: a few recently used blocks are
// kept without locking; wrapping in longitude and across the poles happens
// here.
class PixelReader {
 public:
  explicit PixelReader(const RasterSource& source)
      : source_(source),
        spec_(source.spec()),
        block_(source.block_size()),
        columns_((spec_.width + block_ - 1) / block_),
        period_(spec_.geo.PeriodColumns(spec_.width)) {
    // A global raster whose first (last) row ends exactly at a pole: the row
    // beyond it is the same row half way round the planet.
    north_pole_ = period_ > 0 && std::fabs(spec_.geo.north - 90) < 1e-9 * 90;
    const double south = spec_.geo.north - spec_.height * spec_.geo.lat_step;
    south_pole_ = period_ > 0 && std::fabs(south + 90) < 1e-9 * 90;
  }

  int period() const { return period_; }

  // Channels of pixel (i, j), or nullptr where there is no valid pixel.
  const float* Get(int i, int j) {
    const int h = spec_.height;
    if (j < 0) {
      if (!north_pole_ || j < -h) return nullptr;
      j = -1 - j;
      i += period_ / 2;
    } else if (j >= h) {
      if (!south_pole_ || j >= 2 * h) return nullptr;
      j = 2 * h - 1 - j;
      i += period_ / 2;
    }
    if (period_ > 0) {
      i %= period_;
      if (i < 0) i += period_;
    } else if (i < 0 || i >= spec_.width) {
      return nullptr;
    }
    const long long key = static_cast<long long>(j / block_) * columns_ + i / block_;
    const RasterBlock* block = nullptr;
    for (const Slot& s : slots_) {
      if (s.key == key) {
        block = s.block.get();
        break;
      }
    }
    if (!block) {
      Slot& s = slots_[next_];
      next_ = (next_ + 1) % kSlots;
      s.block = source_.Block(i, j);
      s.key = key;
      block = s.block.get();
    }
    const float* p = block->Pixel(i, j);
    return std::isnan(p[0]) ? nullptr : p;
  }

 private:
  static constexpr int kSlots = 8;
  struct Slot {
    long long key = -1;
    std::shared_ptr<const RasterBlock> block;
  };
  const RasterSource& source_;
  const RasterSpec& spec_;
  int block_, columns_, period_;
  bool north_pole_ = false, south_pole_ = false;
  Slot slots_[kSlots];
  int next_ = 0;
};

// Keys' cubic convolution kernel with a = -0.5 (Catmull-Rom).
double CubicWeight(double x) {
  x = std::fabs(x);
  if (x < 1) return (1.5 * x - 2.5) * x * x + 1;
  if (x < 2) return ((-0.5 * x + 2.5) * x - 4) * x + 2;
  return 0;
}

// One worker's state: the reader and the chain from image to pixel coords.
class Sampler {
 public:
  Sampler(const RasterSource& source, const Body& body, const Mapping& mapping,
          ResampleFilter filter)
      : reader_(source), body_(body), mapping_(mapping), filter_(filter),
        spec_(source.spec()), nc_(spec_.channels) {}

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
    const int cx = static_cast<int>(std::floor(x));
    int cy = static_cast<int>(std::floor(y));
    if (cy == spec_.height && y <= spec_.height * (1 + 1e-12)) cy = spec_.height - 1;  // lat -90
    const float* centre = reader_.Get(cx, cy);
    if (!centre) return false;
    if (filter_ == ResampleFilter::kNearest) {
      std::copy(centre, centre + nc_, out);
      return true;
    }
    const double fx = x - 0.5, fy = y - 0.5;
    const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
    const double wx = fx - ix, wy = fy - iy;
    if (filter_ == ResampleFilter::kBicubic && Bicubic(ix, iy, wx, wy, out)) return true;
    double acc[4] = {0, 0, 0, 0}, wsum = 0;
    const double w[4] = {(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy};
    for (int k = 0; k < 4; ++k) {
      if (w[k] == 0) continue;
      const float* p = reader_.Get(ix + (k & 1), iy + (k >> 1));
      if (!p) continue;
      for (int c = 0; c < nc_; ++c) acc[c] += w[k] * p[c];
      wsum += w[k];
    }
    for (int c = 0; c < nc_; ++c) out[c] = static_cast<float>(acc[c] / wsum);
    return true;
  }

 private:
  bool Bicubic(int ix, int iy, double wx, double wy, float* out) {
    double kx[4], ky[4];
    for (int k = 0; k < 4; ++k) {
      kx[k] = CubicWeight(wx - (k - 1));
      ky[k] = CubicWeight(wy - (k - 1));
    }
    double acc[4] = {0, 0, 0, 0};
    for (int b = 0; b < 4; ++b) {
      for (int a = 0; a < 4; ++a) {
        const float* p = reader_.Get(ix - 1 + a, iy - 1 + b);
        if (!p) return false;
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
  int nc_;
};

constexpr int kChunkRows = 8;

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

  auto work = [&] {
    try {
      Sampler sampler(source, body, mapping, options.filter);
      const double half_period = sampler.period() / 2.0;
      const int w = grid.width;
      std::vector<double> xs(static_cast<std::size_t>(kChunkRows + 1) * (w + 1));
      std::vector<double> ys(xs.size());
      float value[4], sub[4];
      for (int chunk; (chunk = next_chunk.fetch_add(1)) < chunks;) {
        const int j0 = chunk * kChunkRows, j1 = std::min(grid.height, j0 + kChunkRows);
        // Pixel coordinates of the centres of rows j0..j1 and columns 0..w
        // (one past the end, for the forward differences below).
        for (int j = j0; j <= j1; ++j) {
          const double t = grid.t0 + (j + 0.5) * grid.step;
          for (int i = 0; i <= w; ++i) {
            const std::size_t k = static_cast<std::size_t>(j - j0) * (w + 1) + i;
            sampler.ImageToPixel(grid.face, grid.s0 + (i + 0.5) * grid.step, t, &xs[k], &ys[k]);
          }
        }
        for (int j = j0; j < j1; ++j) {
          float* row = out + static_cast<std::size_t>(j) * w * nc;
          for (int i = 0; i < w; ++i) {
            const std::size_t k = static_cast<std::size_t>(j - j0) * (w + 1) + i;
            // The pixel's extent in input pixels along its two axes.
            double ax = xs[k + 1] - xs[k], bx = xs[k + w + 1] - xs[k];
            if (half_period > 0) {
              if (ax > half_period) ax -= 2 * half_period;
              if (ax < -half_period) ax += 2 * half_period;
              if (bx > half_period) bx -= 2 * half_period;
              if (bx < -half_period) bx += 2 * half_period;
            }
            const double ea = std::hypot(ax, ys[k + 1] - ys[k]);
            const double eb = std::hypot(bx, ys[k + w + 1] - ys[k]);
            const int na = std::clamp(static_cast<int>(std::lround(ea)), 1, cap);
            const int nb = std::clamp(static_cast<int>(std::lround(eb)), 1, cap);
            float* px = row + static_cast<std::size_t>(i) * nc;
            bool valid = false;
            if (na == 1 && nb == 1) {
              valid = sampler.Sample(xs[k], ys[k], value);
            } else {
              // Box filter over the footprint: the mean of na x nb samples.
              double acc[4] = {0, 0, 0, 0};
              int count = 0;
              for (int b = 0; b < nb; ++b) {
                const double t = grid.t0 + (j + (b + 0.5) / nb) * grid.step;
                for (int a = 0; a < na; ++a) {
                  const double s = grid.s0 + (i + (a + 0.5) / na) * grid.step;
                  double x, y;
                  sampler.ImageToPixel(grid.face, s, t, &x, &y);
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

  if (threads == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(work);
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
