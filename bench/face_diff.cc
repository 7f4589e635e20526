// Compares two cube-face images pixel by pixel (libplanet's and another
// tool's), after turning the second into the first's orientation: prints the
// best of the 8 rotations/reflections, the share of pixels within 1 level,
// the largest difference, and the RMS difference. Pixels that either image
// leaves empty (alpha 0, or NaN) are skipped.
//   face_diff A.tif B.tif [--channels N]
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Image {
  int w = 0, h = 0, nc = 0;
  std::vector<float> v;
  bool alpha = false;
};

Image Read(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) {
    std::fprintf(stderr, "face_diff: cannot read %s: %s\n", path.c_str(), OIIO::geterror().c_str());
    std::exit(1);
  }
  Image im;
  im.w = in->spec().width;
  im.h = in->spec().height;
  im.nc = in->spec().nchannels;
  im.alpha = in->spec().alpha_channel >= 0 || im.nc == 4;
  const bool integer = in->spec().format.basetype == OIIO::TypeDesc::UINT8;
  im.v.resize(static_cast<std::size_t>(im.w) * im.h * im.nc);
  in->read_image(0, 0, 0, im.nc, OIIO::TypeDesc::FLOAT, im.v.data());
  if (integer) {
    for (float& x : im.v) x = std::round(x * 255);  // back to 8-bit levels
  }
  return im;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: face_diff A B [--channels N]\n");
    return 2;
  }
  const Image a = Read(argv[1]), b = Read(argv[2]);
  int channels = std::min(a.nc, b.nc);
  if (argc >= 5 && std::strcmp(argv[3], "--channels") == 0) channels = std::atoi(argv[4]);
  if (a.w != b.w || a.h != b.h) {
    std::fprintf(stderr, "face_diff: sizes differ\n");
    return 1;
  }
  const int n = a.w;
  const char* names[8] = {"identity", "rot90", "rot180", "rot270", "flipx", "flipx+rot90",
                          "flipx+rot180", "flipx+rot270"};
  struct Stats {
    long count = 0, within = 0;
    double max = 0, sq = 0;
    int max_x = 0, max_y = 0;
  };
  auto compare = [&](int o, int step) {
    Stats st;
    for (int y = 0; y < n; y += step) {
      for (int x = 0; x < n; x += step) {
        int bx = x, by = y;
        if (o >= 4) bx = n - 1 - bx;
        for (int r = 0; r < (o & 3); ++r) {
          const int t = bx;
          bx = n - 1 - by;
          by = t;
        }
        const float* pa = &a.v[(static_cast<std::size_t>(y) * n + x) * a.nc];
        const float* pb = &b.v[(static_cast<std::size_t>(by) * n + bx) * b.nc];
        if (std::isnan(pa[0]) || std::isnan(pb[0])) continue;
        if (a.alpha && a.nc >= 2 && pa[a.nc - 1] == 0) continue;
        if (b.alpha && b.nc >= 2 && pb[b.nc - 1] == 0) continue;
        double d = 0;
        for (int c = 0; c < channels; ++c) d = std::max(d, double(std::fabs(pa[c] - pb[c])));
        ++st.count;
        if (d <= 1) ++st.within;
        if (d > st.max) {
          st.max = d;
          st.max_x = x;
          st.max_y = y;
        }
        st.sq += d * d;
      }
    }
    return st;
  };
  // The orientation that matches best on a subsample, then all pixels.
  int best = 0;
  double best_share = -1;
  for (int o = 0; o < 8; ++o) {
    const Stats st = compare(o, 7);
    const double share = st.count ? double(st.within) / st.count : 0;
    if (share > best_share) {
      best_share = share;
      best = o;
    }
  }
  const Stats st = compare(best, 1);
  const long best_count = st.count;
  const double best_within = st.count ? double(st.within) / st.count : 0;
  const double best_max = st.max, best_rms = st.count ? std::sqrt(st.sq / st.count) : 0;
  std::printf("orientation %s: %ld pixels compared, %.4f%% within 1, max %.3f (at %d,%d), rms %.4f\n",
              names[best], best_count, 100 * best_within, best_max, st.max_x, st.max_y, best_rms);
  return 0;
}
