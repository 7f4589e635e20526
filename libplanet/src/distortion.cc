#include "planet/distortion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "dual.h"
#include "mapping_impl.h"
#include "planet/coords.h"

namespace planet {
namespace {

using D2 = detail::Dual<2>;

// Area (D_A) and angular (D_I) distortion at adjusted point (up, vp).
struct PointDistortion {
  double area, angle;
};

PointDistortion DistortionAt(const Mapping& m, double up, double vp) {
  const detail::Consts<D2> k = detail::CastConstants<D2>(m.constants());
  const D2 a = D2::Variable(up, 0), b = D2::Variable(vp, 1);
  const UV<D2> s = detail::Inverse<D2>(m.method(), k, a, b);
  // Unit direction (1, u, v) / sqrt(1 + u^2 + v^2) on the face at +X.
  const D2 inv = D2(1) / sqrt(D2(1) + s.u * s.u + s.v * s.v);
  const D2 p[3] = {inv, s.u * inv, s.v * inv};
  // First fundamental form of adjusted face -> sphere.
  double e = 0, f = 0, g = 0;
  for (const D2& c : p) {
    e += c.d[0] * c.d[0];
    f += c.d[0] * c.d[1];
    g += c.d[1] * c.d[1];
  }
  // Singular values sigma1 >= sigma2 of that map; the map sphere -> face has
  // semi-axes a = 1/sigma2 >= b = 1/sigma1.
  const double mean = 0.5 * (e + g);
  const double disc = std::sqrt(0.25 * (e - g) * (e - g) + f * f);
  const double l1 = mean + disc;
  const double det = std::max(e * g - f * f, std::numeric_limits<double>::min());
  const double l2 = det / l1;  // cancellation-free smaller eigenvalue
  constexpr double kR = 6 / std::numbers::pi;
  return {1.0 / (std::sqrt(det) * kR), std::sqrt(l1 / l2)};
}

void CheckGrid(int grid) {
  if (grid < 2) {
    throw std::invalid_argument("distortion grid must be at least 2, got " +
                                std::to_string(grid));
  }
}

// Solid angle of each pixel of the adjusted face, as the integral of the
// sphere's area element sqrt(EG - F^2) over the pixel by 2 x 2 Gauss-Legendre
// quadrature. (Spherical quads through the pixel corners would be wrong for
// QSC, which is not differentiable at the face centre: pixels touching it
// keep curved edges at every resolution.)
double SolidAngleRatio(const Mapping& m, int grid) {
  const double h = 2.0 / grid;                       // pixel side in u', v'
  const double g = 0.5 * h / std::sqrt(3.0);         // Gauss nodes: centre +- g
  constexpr double kR = 6 / std::numbers::pi;
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (int j = 0; j < grid; ++j) {
    for (int i = 0; i < grid; ++i) {
      const double cu = -1 + h * (i + 0.5), cv = -1 + h * (j + 0.5);
      double omega = 0;
      for (double du : {-g, g}) {
        for (double dv : {-g, g}) {
          // D_A = 1 / (sqrt(EG - F^2) R): the area element is 1 / (D_A R).
          omega += 1.0 / (DistortionAt(m, cu + du, cv + dv).area * kR);
        }
      }
      lo = std::min(lo, omega);
      hi = std::max(hi, omega);
    }
  }
  return hi / lo;
}

double PixelCentre(int i, int grid) { return -1 + (2.0 * i + 1) / grid; }

// Where the scan for the optimum looks: the valid range, capped where the
// sigmoids are already far past any useful c.
double ScanUpperBound(const MappingMethodInfo& info) {
  return std::min(info.max_param, 6.0);
}

}  // namespace

DistortionReport AnalyzeDistortion(const Mapping& mapping, int grid) {
  CheckGrid(grid);
  double sa = 0, sa2 = 0, ma = 0, si = 0, si2 = 0, mi = 0;
  for (int j = 0; j < grid; ++j) {
    for (int i = 0; i < grid; ++i) {
      const PointDistortion d = DistortionAt(mapping, PixelCentre(i, grid), PixelCentre(j, grid));
      sa += d.area;
      sa2 += (d.area - 1) * (d.area - 1);
      ma = std::max(ma, std::fabs(d.area - 1));
      si += d.angle;
      si2 += (d.angle - 1) * (d.angle - 1);
      mi = std::max(mi, std::fabs(d.angle - 1));
    }
  }
  const double n = static_cast<double>(grid) * grid;
  DistortionReport r{mapping, grid, {sa / n, ma, std::sqrt(sa2 / n)},
                     {si / n, mi, std::sqrt(si2 / n)}, SolidAngleRatio(mapping, grid)};
  return r;
}

double MaxAreaError(const Mapping& mapping, int grid) {
  CheckGrid(grid);
  double ma = 0;
  for (int j = 0; j < grid; ++j) {
    for (int i = 0; i < grid; ++i) {
      const PointDistortion d = DistortionAt(mapping, PixelCentre(i, grid), PixelCentre(j, grid));
      ma = std::max(ma, std::fabs(d.area - 1));
    }
  }
  return ma;
}

OptimizeResult OptimizeParameter(MappingMethod family, int grid, double tolerance) {
  const MappingMethodInfo& info = GetMappingMethodInfo(family);
  if (!info.has_param) {
    throw std::invalid_argument(std::string("mapping method '") + info.name +
                                "' has no parameter to optimise");
  }
  CheckGrid(grid);
  int evaluations = 0;
  auto objective = [&](double c) {
    ++evaluations;
    return MaxAreaError(Mapping(family, c), grid);
  };

  // Coarse scan: the objective is a maximum of smooth functions, unimodal
  // around its minimum but with kinks, so bracket it before refining.
  const double lo = info.min_param, hi = ScanUpperBound(info);
  constexpr int kScan = 48;
  double best_c = 0, best_f = std::numeric_limits<double>::infinity();
  int best_i = 0;
  for (int i = 1; i <= kScan; ++i) {
    const double c = lo + (hi - lo) * i / kScan;
    const double f = objective(c);
    if (f < best_f) {
      best_f = f;
      best_c = c;
      best_i = i;
    }
  }
  double a = lo + (hi - lo) * std::max(best_i - 1, 0) / kScan;
  double b = std::min(hi, lo + (hi - lo) * (best_i + 1) / kScan);
  if (a <= lo) a = lo + 1e-9 * (hi - lo);

  // Brent's method for minimisation (golden section with parabolic
  // interpolation), in the bracket [a, b] around the scan's best point.
  constexpr double kGolden = 0.3819660112501051;  // (3 - sqrt 5) / 2
  double x = best_c, w = best_c, v = best_c;
  double fx = best_f, fw = best_f, fv = best_f;
  double step = 0, prev_step = 0;
  for (int iter = 0; iter < 200; ++iter) {
    const double mid = 0.5 * (a + b);
    const double tol1 = tolerance * 0.5 + 1e-12 * std::fabs(x);
    const double tol2 = 2 * tol1;
    if (std::fabs(x - mid) <= tol2 - 0.5 * (b - a)) break;
    bool golden = true;
    if (std::fabs(prev_step) > tol1) {
      // Parabola through (v, fv), (w, fw), (x, fx).
      double r = (x - w) * (fx - fv);
      double q = (x - v) * (fx - fw);
      double p = (x - v) * q - (x - w) * r;
      q = 2 * (q - r);
      if (q > 0) p = -p;
      q = std::fabs(q);
      const double older = prev_step;
      prev_step = step;
      if (std::fabs(p) < std::fabs(0.5 * q * older) && p > q * (a - x) && p < q * (b - x)) {
        step = p / q;
        const double u = x + step;
        if (u - a < tol2 || b - u < tol2) step = mid > x ? tol1 : -tol1;
        golden = false;
      }
    }
    if (golden) {
      prev_step = (x >= mid ? a : b) - x;
      step = kGolden * prev_step;
    }
    const double u = std::fabs(step) >= tol1 ? x + step : x + (step > 0 ? tol1 : -tol1);
    const double fu = objective(u);
    if (fu <= fx) {
      (u >= x ? a : b) = x;
      v = w; fv = fw;
      w = x; fw = fx;
      x = u; fx = fu;
    } else {
      (u < x ? a : b) = u;
      if (fu <= fw || w == x) {
        v = w; fv = fw;
        w = u; fw = fu;
      } else if (fu <= fv || v == x || v == w) {
        v = u; fv = fu;
      }
    }
  }
  return {x, fx, evaluations};
}

}  // namespace planet
