// A mosaic's pieces on one grid read as one raster: finding the runs,
// placing their pieces, and filling the run's blocks from them.
#include "mosaic_run.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

#include "raster_block.h"

namespace planet::detail {
namespace {

constexpr double kStepTolerance = 1e-9;   // relative
constexpr double kPixelTolerance = 1e-6;  // pixels
constexpr long long kMaxRunSide = 1LL << 30;
constexpr int kBlock = 256;               // RasterSource::FromReader's blocks

// Columns in 360 degrees of longitude at `lon_step` when that is a whole
// number (within 1e-6 of a column per column), else 0.
int PeriodOf(double lon_step) {
  const double columns = 360.0 / lon_step;
  const double rounded = std::round(columns);
  if (rounded < 1 || rounded > double(kMaxRunSide) || std::fabs(columns - rounded) > 1e-6 * rounded) {
    return 0;
  }
  return static_cast<int>(rounded);
}

bool NearlyEqual(double a, double b) {
  return std::fabs(a - b) <= kStepTolerance * std::max(std::fabs(a), std::fabs(b));
}

// Whether pixels of `a` and `b` decode alike (the same tables and nodata).
bool SameDecoding(const RasterSpec& a, const RasterSpec& b) {
  const bool same_nodata =
      a.nodata.has_value() == b.nodata.has_value() &&
      (!a.nodata || *a.nodata == *b.nodata || (std::isnan(*a.nodata) && std::isnan(*b.nodata)));
  return a.type == b.type && a.channels == b.channels && same_nodata && a.scale == b.scale &&
         a.offset == b.offset && a.imagery == b.imagery && a.srgb == b.srgb;
}

// The column and row of `b`'s pixel (0, 0) on `a`'s grid (columns modulo
// `period` when it is not 0, in [-period/2, period/2]), when b lies on it.
bool OnGrid(const GeoReference& a, const GeoReference& b, int period, long long* column,
            long long* row) {
  if (!NearlyEqual(a.lon_step, b.lon_step) || !NearlyEqual(a.lat_step, b.lat_step)) return false;
  double c = (b.west - a.west) / a.lon_step;
  if (period > 0) c = std::remainder(c, static_cast<double>(period));
  const double r = (a.north - b.north) / a.lat_step;
  const double rc = std::round(c), rr = std::round(r);
  if (std::fabs(c - rc) > kPixelTolerance || std::fabs(r - rr) > kPixelTolerance) return false;
  if (std::fabs(rc) > double(kMaxRunSide) || std::fabs(rr) > double(kMaxRunSide)) return false;
  *column = static_cast<long long>(rc);
  *row = static_cast<long long>(rr);
  return true;
}

long long Mod(long long a, long long p) {
  const long long m = a % p;
  return m < 0 ? m + p : m;
}

// A run of columns [start, end).
struct Span {
  long long start, end;
};

// Sorted, merged spans (touching ones joined).
std::vector<Span> Merge(std::vector<Span> spans) {
  std::sort(spans.begin(), spans.end(), [](const Span& a, const Span& b) { return a.start < b.start; });
  std::vector<Span> out;
  for (const Span& s : spans) {
    if (!out.empty() && s.start <= out.back().end) {
      out.back().end = std::max(out.back().end, s.end);
    } else {
      out.push_back(s);
    }
  }
  return out;
}

// The spans of raster columns input k of `run` covers (two where it wraps
// past the period).
void ColumnSpans(const MosaicRun& run, std::size_t k, std::vector<Span>* out) {
  const long long c = run.column[k], w = run.width[k];
  if (run.period > 0 && c + w > run.period) {
    out->push_back({c, run.period});
    out->push_back({0, c + w - run.period});
  } else {
    out->push_back({c, c + w});
  }
}

// Whether some pixel of the run's raster (width x height) is covered by
// none of its inputs: per band of rows between input edges, the union of
// the inputs' columns there.
bool HasGaps(const MosaicRun& run, long long width, long long height) {
  std::vector<long long> edges{0, height};
  for (std::size_t k = 0; k < run.inputs.size(); ++k) {
    edges.push_back(run.row[k]);
    edges.push_back(run.row[k] + run.height[k]);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<Span> spans;
  for (std::size_t e = 0; e + 1 < edges.size(); ++e) {
    const long long y = edges[e];
    if (y >= height) break;
    spans.clear();
    for (std::size_t k = 0; k < run.inputs.size(); ++k) {
      if (run.row[k] <= y && y < run.row[k] + run.height[k]) ColumnSpans(run, k, &spans);
    }
    const std::vector<Span> merged = Merge(spans);
    if (merged.size() != 1 || merged[0].start > 0 || merged[0].end < width) return true;
  }
  return false;
}

// The west edge of column 0 of a wrapping run, as a file of its grid
// would name it, so that a file cut into pieces and the pieces have one
// origin to the bit (pixel coordinates are longitude minus it): -180 for a
// grid of pixel edges on it, -180 - step / 2 for one of pixel centres on it
// (PixelIsPoint, as geotiff.cc converts it); 0 and -step / 2 for pieces in
// longitudes 0..360 (none west of 0, some east of 180). `*column`: the
// raster column of the run's first input. None when the grid is on neither.
std::optional<double> WrapOrigin(const MosaicRun& run, const std::vector<MosaicInputInfo>& infos,
                                 long long* column) {
  const GeoReference& g = infos[run.inputs.front()].spec.geo;
  const double step = g.lon_step;
  bool negative = false, past_180 = false;
  for (std::size_t k = 0; k < run.inputs.size(); ++k) {
    const GeoReference& gk = infos[run.inputs[k]].spec.geo;
    negative = negative || gk.west < -step;
    past_180 = past_180 || gk.west + run.width[k] * step > 180 + step;
  }
  const double base = !negative && past_180 ? 0.0 : -180.0;
  for (const double origin : {base, base - 0.5 * step}) {
    const double c = (g.west - origin) / step;
    const double rc = std::round(c);
    if (std::fabs(c - rc) <= kPixelTolerance) {
      *column = Mod(static_cast<long long>(rc), run.period);
      return origin;
    }
  }
  return std::nullopt;
}

// Places the inputs of `run` (at least two; columns and rows relative to
// its first input) on one raster and describes it.
void Place(MosaicRun& run, const std::vector<MosaicInputInfo>& infos) {
  const MosaicInputInfo& first = infos[run.inputs.front()];
  const GeoReference& g = first.spec.geo;
  const std::size_t n = run.inputs.size();
  const int period = PeriodOf(g.lon_step);
  for (std::size_t k = 0; k < n; ++k) {
    const RasterSpec& s = infos[run.inputs[k]].spec;
    run.width.push_back(period > 0 ? std::min(s.width, period) : s.width);
    run.height.push_back(s.height);
  }
  // Rows: the northernmost input's first row is row 0, its north edge the
  // raster's (as that file has it, so that a file cut into pieces and its
  // pieces have the same origin).
  const long long top = *std::min_element(run.row.begin(), run.row.end());
  long long height = 0;
  std::size_t north_input = n;
  for (std::size_t k = 0; k < n; ++k) {
    run.row[k] -= top;
    if (run.row[k] == 0 && north_input == n) north_input = k;
    height = std::max(height, run.row[k] + run.height[k]);
  }
  // Columns: with a period, on the circle. Pieces that cover every column
  // make a wrapping raster whose column 0 is the input with the westmost
  // west edge as its file has it; others make the smallest box around
  // them, from the input that starts after the widest gap.
  long long width = 0;
  std::size_t west_input = 0;
  double west = g.west;
  if (period > 0) {
    run.period = period;
    for (std::size_t k = 0; k < n; ++k) run.column[k] = Mod(run.column[k], period);
    std::vector<Span> spans;
    for (std::size_t k = 0; k < n; ++k) ColumnSpans(run, k, &spans);
    std::vector<Span> arcs = Merge(spans);
    if (arcs.size() == 1 && arcs[0].start == 0 && arcs[0].end >= period) {
      width = period;
      // Column 0 is where a file of this grid starts (WrapOrigin); else the
      // input with the westmost west edge starts it.
      long long first_column = 0;
      if (const auto origin = WrapOrigin(run, infos, &first_column)) {
        west = *origin;
        for (std::size_t k = 0; k < n; ++k) run.column[k] = Mod(run.column[k] + first_column, period);
      } else {
        for (std::size_t k = 1; k < n; ++k) {
          if (infos[run.inputs[k]].spec.geo.west < infos[run.inputs[west_input]].spec.geo.west) {
            west_input = k;
          }
        }
        west = infos[run.inputs[west_input]].spec.geo.west;
        const long long origin_column = run.column[west_input];
        for (std::size_t k = 0; k < n; ++k) run.column[k] = Mod(run.column[k] - origin_column, period);
      }
    } else {
      // Arcs on the circle: one that ends at the period continues at 0.
      if (arcs.size() > 1 && arcs.front().start == 0 && arcs.back().end == period) {
        arcs.front().start = arcs.back().start - period;
        arcs.pop_back();
      }
      long long widest = -1, start = 0;
      for (std::size_t a = 0; a < arcs.size(); ++a) {
        const Span& next = arcs[(a + 1) % arcs.size()];
        const long long gap = Mod(next.start - arcs[a].end, period);
        if (gap > widest) {
          widest = gap;
          start = Mod(next.start, period);
        }
      }
      width = period - widest;
      run.period = 0;
      west_input = n;
      for (std::size_t k = 0; k < n && west_input == n; ++k) {
        if (run.column[k] == start) west_input = k;
      }
      west = infos[run.inputs[west_input]].spec.geo.west;
      for (std::size_t k = 0; k < n; ++k) run.column[k] = Mod(run.column[k] - start, period);
    }
  } else {
    const long long left = *std::min_element(run.column.begin(), run.column.end());
    west_input = n;
    for (std::size_t k = 0; k < n; ++k) {
      run.column[k] -= left;
      if (run.column[k] == 0 && west_input == n) west_input = k;
      width = std::max(width, run.column[k] + run.width[k]);
    }
    west = infos[run.inputs[west_input]].spec.geo.west;
  }
  if (width > kMaxRunSide || height > kMaxRunSide) {
    throw InputError("the inputs on the grid of '" + first.input.path + "' span " +
                     std::to_string(width) + " x " + std::to_string(height) +
                     " pixels (at most 2^30 a side)");
  }

  // How blocks hold the pixels: the pieces' own samples where they decode
  // alike and a pixel no piece covers can be said (a nodata value, or NaN
  // for floating point); else float32 values.
  const RasterSpec& fs = first.spec;
  bool same = true;
  for (std::size_t k = 1; k < n; ++k) same = same && SameDecoding(fs, infos[run.inputs[k]].spec);
  const bool floating = fs.type == SampleType::kFloat32 || fs.type == SampleType::kFloat64;
  run.raw = same && (floating || fs.nodata.has_value() || !HasGaps(run, width, height));

  RasterSpec spec;
  spec.path = first.input.path;
  spec.format = "mosaic run";
  spec.width = static_cast<int>(width);
  spec.height = static_cast<int>(height);
  spec.channels = fs.channels;
  spec.imagery = fs.imagery;
  spec.srgb = fs.srgb;
  if (run.raw) {
    spec.type = fs.type == SampleType::kFloat64 ? SampleType::kFloat32 : fs.type;
    spec.nodata = fs.nodata;
    spec.scale = fs.scale;
    spec.offset = fs.offset;
  } else {
    spec.type = SampleType::kFloat32;
  }
  spec.geo = g;
  spec.geo.west = west;
  spec.geo.north = infos[run.inputs[north_input]].spec.geo.north;
  MosaicInputInfo& info = run.info;
  info.input = first.input;
  info.spec = spec;
  info.extent = Extent{spec.geo.west, spec.geo.north - spec.height * g.lat_step,
                       spec.geo.west + spec.width * g.lon_step, spec.geo.north};
  info.global = run.period > 0 && info.extent.north >= 90 - 1e-9 && info.extent.south <= -90 + 1e-9;
  info.pixel_angle = std::min(g.lat_step, g.lon_step);
}

// Fills regions of a run's raster (the RegionReader of MakeRunSource).
class RunReader {
 public:
  RunReader(std::shared_ptr<const MosaicRun> run,
            std::function<std::shared_ptr<const RasterSource>(std::size_t)> acquire)
      : run_(std::move(run)), acquire_(std::move(acquire)) {
    const RasterSpec& spec = run_->info.spec;
    channels_ = spec.channels;
    sample_ = spec.type == SampleType::kUInt8 ? 1 : spec.type == SampleType::kFloat32 ? 4 : 2;
    // The gap pixel: the nodata code in every channel, or NaN.
    gap_.resize(static_cast<std::size_t>(channels_) * sample_);
    for (int c = 0; c < channels_; ++c) {
      unsigned char* p = gap_.data() + static_cast<std::size_t>(c) * sample_;
      const double nodata = spec.nodata.value_or(0);
      switch (spec.type) {
        case SampleType::kUInt8: *p = static_cast<std::uint8_t>(nodata); break;
        case SampleType::kUInt16: {
          const auto v = static_cast<std::uint16_t>(nodata);
          std::memcpy(p, &v, 2);
          break;
        }
        case SampleType::kInt16: {
          const auto v = static_cast<std::int16_t>(nodata);
          std::memcpy(p, &v, 2);
          break;
        }
        default: {
          const float v = std::numeric_limits<float>::quiet_NaN();
          std::memcpy(p, &v, 4);
          break;
        }
      }
    }
    // Per band of kBlock rows, the inputs with rows in it, lowest priority
    // first (those above write over them).
    bands_.resize(static_cast<std::size_t>((spec.height + kBlock - 1) / kBlock));
    for (std::size_t k = run_->inputs.size(); k-- > 0;) {
      const long long r0 = run_->row[k], r1 = r0 + run_->height[k];
      for (long long b = r0 / kBlock; b * kBlock < r1; ++b) bands_[b].push_back(k);
    }
  }

  void operator()(int x0, int y0, int w, int h, unsigned char* out, std::size_t row_bytes) const {
    const std::size_t pixel = gap_.size();
    for (int j = 0; j < h; ++j) {
      unsigned char* row = out + static_cast<std::size_t>(j) * row_bytes;
      for (int i = 0; i < w; ++i) std::memcpy(row + i * pixel, gap_.data(), pixel);
    }
    std::vector<Span> spans;
    for (std::size_t k : bands_[static_cast<std::size_t>(y0 / kBlock)]) {
      const long long r0 = run_->row[k];
      const long long ya = std::max<long long>(y0, r0);
      const long long yb = std::min<long long>(y0 + h, r0 + run_->height[k]);
      if (ya >= yb) continue;
      spans.clear();
      ColumnSpans(*run_, k, &spans);
      std::shared_ptr<const RasterSource> source;
      for (const Span& s : spans) {
        const long long xa = std::max<long long>(x0, s.start), xb = std::min<long long>(x0 + w, s.end);
        if (xa >= xb) continue;
        // The input's column of raster column xa.
        const long long mx = s.start == run_->column[k] ? xa - s.start
                                                         : xa + run_->period - run_->column[k];
        if (!source) source = acquire_(run_->inputs[k]);
        Copy(*source, static_cast<int>(mx), static_cast<int>(mx + (xb - xa)),
             static_cast<int>(ya - r0), static_cast<int>(yb - r0),
             out + static_cast<std::size_t>(ya - y0) * row_bytes +
                 static_cast<std::size_t>(xa - x0) * pixel,
             row_bytes);
      }
    }
  }

 private:
  // Input pixels [mx0, mx1) x [my0, my1) of `source` into `out` (rows
  // `row_bytes` apart), its valid pixels only.
  void Copy(const RasterSource& source, int mx0, int mx1, int my0, int my1, unsigned char* out,
            std::size_t row_bytes) const {
    const PixelDecoder& d = source.decoder();
    const std::size_t pixel = gap_.size();
    float values[4];
    for (int my = my0; my < my1;) {
      int row_end = my1;
      for (int mx = mx0; mx < mx1;) {
        const std::shared_ptr<const RasterBlock> block = source.Block(mx, my);
        const int xe = std::min(mx1, block->x0 + block->width);
        row_end = std::min(my1, block->y0 + block->height);
        for (int y = my; y < row_end; ++y) {
          unsigned char* o = out + static_cast<std::size_t>(y - my0) * row_bytes +
                             static_cast<std::size_t>(mx - mx0) * pixel;
          if (run_->raw && d.lut_always_valid) {
            std::memcpy(o, block->PixelBytes(mx, y), static_cast<std::size_t>(xe - mx) * pixel);
            continue;
          }
          for (int x = mx; x < xe; ++x, o += pixel) {
            if (!d.Values(*block, x, y, values)) continue;
            if (run_->raw) {
              std::memcpy(o, block->PixelBytes(x, y), pixel);
            } else {
              std::memcpy(o, values, pixel);
            }
          }
        }
        mx = xe;
      }
      my = row_end;
    }
  }

  std::shared_ptr<const MosaicRun> run_;
  std::function<std::shared_ptr<const RasterSource>(std::size_t)> acquire_;
  int channels_ = 1;
  std::size_t sample_ = 1;
  std::vector<unsigned char> gap_;
  std::vector<std::vector<std::size_t>> bands_;
};

}  // namespace

std::vector<MosaicRun> FindRuns(const std::vector<MosaicInputInfo>& infos,
                                const std::vector<std::size_t>& by_priority) {
  std::vector<MosaicRun> runs;
  for (const std::size_t i : by_priority) {
    const MosaicInputInfo& in = infos[i];
    if (!runs.empty()) {
      MosaicRun& run = runs.back();
      const MosaicInputInfo& first = infos[run.inputs.front()];
      long long column = 0, row = 0;
      if (in.spec.channels == first.spec.channels && in.spec.imagery == first.spec.imagery &&
          in.spec.srgb == first.spec.srgb && in.input.vertical == first.input.vertical &&
          OnGrid(first.spec.geo, in.spec.geo, PeriodOf(first.spec.geo.lon_step), &column, &row)) {
        run.inputs.push_back(i);
        run.column.push_back(column);
        run.row.push_back(row);
        continue;
      }
    }
    MosaicRun run;
    run.inputs = {i};
    run.column = {0};
    run.row = {0};
    run.info = in;
    runs.push_back(std::move(run));
  }
  for (MosaicRun& run : runs) {
    if (run.inputs.size() > 1) Place(run, infos);
  }
  return runs;
}

std::shared_ptr<const RasterSource> MakeRunSource(
    std::shared_ptr<const MosaicRun> run,
    std::function<std::shared_ptr<const RasterSource>(std::size_t)> acquire,
    std::size_t cache_bytes) {
  RasterSpec spec = run->info.spec;
  return RasterSource::FromReader(std::move(spec), RunReader(std::move(run), std::move(acquire)),
                                  cache_bytes);
}

}  // namespace planet::detail
