#include "planet/mapping.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "planet/coords.h"

namespace planet {
namespace {

// Every method with its default parameter, plus the survey's other tunings.
std::vector<Mapping> AllMappings() {
  std::vector<Mapping> all;
  for (const auto& info : AllMappingMethods()) all.emplace_back(info.method);
  all.emplace_back(MappingMethod::kTangent, 1.1823);
  all.emplace_back(MappingMethod::kTangent, 1.1968);
  all.emplace_back(MappingMethod::kEveritt, 1.0);
  all.emplace_back(MappingMethod::kEveritt, 1.9);
  all.emplace_back(MappingMethod::kSmoothstep, 0.5);
  return all;
}

class EveryMapping : public ::testing::TestWithParam<Mapping> {};

std::string Name(const ::testing::TestParamInfo<Mapping>& p) {
  std::string s = p.param.ToString();
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return s;
}

INSTANTIATE_TEST_SUITE_P(Survey, EveryMapping, ::testing::ValuesIn(AllMappings()), Name);

constexpr int kGrid = 512;  // grid points -1 + 2 i / 511: edges and corners included

template <typename T>
T GridPoint(int i) {
  return static_cast<T>(-1.0 + 2.0 * i / (kGrid - 1));
}

template <typename T>
double MaxRoundTripError(const Mapping& m, bool inverse_first) {
  double worst = 0;
  for (int j = 0; j < kGrid; ++j) {
    for (int i = 0; i < kGrid; ++i) {
      const T u = GridPoint<T>(i), v = GridPoint<T>(j);
      const UV<T> a = inverse_first ? m.Inverse(u, v) : m.Forward(u, v);
      const UV<T> b = inverse_first ? m.Forward(a.u, a.v) : m.Inverse(a.u, a.v);
      worst = std::max({worst, std::fabs(double(b.u) - double(u)),
                        std::fabs(double(b.v) - double(v))});
    }
  }
  return worst;
}

TEST_P(EveryMapping, RoundTripDouble) {
  EXPECT_LE(MaxRoundTripError<double>(GetParam(), false), 1e-12);
  EXPECT_LE(MaxRoundTripError<double>(GetParam(), true), 1e-12);
}

TEST_P(EveryMapping, RoundTripFloat) {
  EXPECT_LE(MaxRoundTripError<float>(GetParam(), false), 1e-6);
  EXPECT_LE(MaxRoundTripError<float>(GetParam(), true), 1e-6);
}

TEST_P(EveryMapping, KeepsEdgesAndCornersFixed) {
  const Mapping& m = GetParam();
  for (int i = 0; i < kGrid; ++i) {
    const double w = GridPoint<double>(i);
    for (double e : {-1.0, 1.0}) {
      for (bool inverse : {false, true}) {
        const UV<double> a = inverse ? m.Inverse(e, w) : m.Forward(e, w);
        const UV<double> b = inverse ? m.Inverse(w, e) : m.Forward(w, e);
        EXPECT_NEAR(a.u, e, 1e-14) << "w=" << w;
        EXPECT_NEAR(b.v, e, 1e-14) << "w=" << w;
      }
    }
  }
  const UV<double> centre = m.Forward(0.0, 0.0);
  EXPECT_EQ(centre.u, 0.0);
  EXPECT_EQ(centre.v, 0.0);
}

TEST_P(EveryMapping, IsMonotonicAlongGridLines) {
  const Mapping& m = GetParam();
  for (int j = 0; j < kGrid; j += 37) {
    double prev_u = -2, prev_v = -2;
    for (int i = 0; i < kGrid; ++i) {
      const UV<double> a = m.Forward(GridPoint<double>(i), GridPoint<double>(j));
      const UV<double> b = m.Forward(GridPoint<double>(j), GridPoint<double>(i));
      EXPECT_GT(a.u, prev_u);
      EXPECT_GT(b.v, prev_v);
      prev_u = a.u;
      prev_v = b.v;
    }
  }
}

TEST_P(EveryMapping, BatchEqualsScalar) {
  const Mapping& m = GetParam();
  std::vector<double> u, v, ou(kGrid), ov(kGrid);
  std::vector<float> uf, vf, ouf(kGrid), ovf(kGrid);
  for (int i = 0; i < kGrid; ++i) {
    u.push_back(GridPoint<double>(i));
    v.push_back(GridPoint<double>(kGrid - 1 - i) * 0.7);
    uf.push_back(float(u.back()));
    vf.push_back(float(v.back()));
  }
  for (bool inverse : {false, true}) {
    if (inverse) {
      m.InverseBatch(u.data(), v.data(), ou.data(), ov.data(), u.size());
      m.InverseBatch(uf.data(), vf.data(), ouf.data(), ovf.data(), uf.size());
    } else {
      m.ForwardBatch(u.data(), v.data(), ou.data(), ov.data(), u.size());
      m.ForwardBatch(uf.data(), vf.data(), ouf.data(), ovf.data(), uf.size());
    }
    for (int i = 0; i < kGrid; ++i) {
      const UV<double> s = inverse ? m.Inverse(u[i], v[i]) : m.Forward(u[i], v[i]);
      const UV<float> sf = inverse ? m.Inverse(uf[i], vf[i]) : m.Forward(uf[i], vf[i]);
      EXPECT_EQ(ou[i], s.u);
      EXPECT_EQ(ov[i], s.v);
      EXPECT_EQ(ouf[i], sf.u);
      EXPECT_EQ(ovf[i], sf.v);
    }
  }
}

// The position on the cube surface of an adjusted face point: continuity of a
// mapping across a cube edge means this position is continuous.
Vec3 CubePoint(Face face, UV<double> a) {
  const FaceFrame f = GetFaceFrame(face);
  return {f.normal.x + a.u * f.u_axis.x + a.v * f.v_axis.x,
          f.normal.y + a.u * f.u_axis.y + a.v * f.v_axis.y,
          f.normal.z + a.u * f.u_axis.z + a.v * f.v_axis.z};
}

double Distance(const Vec3& a, const Vec3& b) {
  return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y) +
                   (a.z - b.z) * (a.z - b.z));
}

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Through the whole chain direction -> (face, u, v) -> (face, u', v'): at each
// of the 12 cube edges, both faces put an edge direction at the same cube
// point, and directions just either side of the edge land close together.
TEST_P(EveryMapping, IsContinuousAcrossAllTwelveCubeEdges) {
  const Mapping& m = GetParam();
  int edges = 0;
  for (Face a = 0; a < kFaceCount; ++a) {
    for (Face b = a + 1; b < kFaceCount; ++b) {
      const Vec3 na = GetFaceFrame(a).normal, nb = GetFaceFrame(b).normal;
      if (na.x + nb.x == 0 && na.y + nb.y == 0 && na.z + nb.z == 0) continue;  // opposite
      ++edges;
      const Vec3 along = Cross(na, nb);
      for (int i = 0; i <= 64; ++i) {
        const double s = -1 + 2.0 * i / 64;
        const Vec3 d = {na.x + nb.x + s * along.x, na.y + nb.y + s * along.y,
                        na.z + nb.z + s * along.z};
        const FaceUV<double> pa = DirectionToFaceUV(a, d), pb = DirectionToFaceUV(b, d);
        const Vec3 ca = CubePoint(a, m.Forward(pa.u, pa.v));
        const Vec3 cb = CubePoint(b, m.Forward(pb.u, pb.v));
        EXPECT_LT(Distance(ca, cb), 1e-13) << "faces " << a << "," << b << " s=" << s;
        // Just across the edge, on each side.
        constexpr double kEps = 1e-7;
        const Vec3 da = {d.x + kEps * na.x, d.y + kEps * na.y, d.z + kEps * na.z};
        const Vec3 db = {d.x + kEps * nb.x, d.y + kEps * nb.y, d.z + kEps * nb.z};
        const FaceUV<double> qa = DirectionToFaceUV(da), qb = DirectionToFaceUV(db);
        EXPECT_EQ(qa.face, a);
        EXPECT_EQ(qb.face, b);
        const Vec3 xa = CubePoint(a, m.Forward(qa.u, qa.v));
        const Vec3 xb = CubePoint(b, m.Forward(qb.u, qb.v));
        EXPECT_LT(Distance(xa, xb), 1e-5) << "faces " << a << "," << b << " s=" << s;
      }
    }
  }
  EXPECT_EQ(edges, 12);
}

TEST(Mapping, LogisticIsTanhWithHalfTheParameter) {
  const Mapping logistic(MappingMethod::kLogistic, 1.9443);
  const Mapping tanh_half(MappingMethod::kTanh, 1.9443 / 2);
  for (int i = 0; i < kGrid; i += 7) {
    const double w = GridPoint<double>(i);
    EXPECT_NEAR(logistic.Forward(w, -w).u, tanh_half.Forward(w, -w).u, 1e-15);
    EXPECT_NEAR(logistic.Inverse(w, -w).v, tanh_half.Inverse(w, -w).v, 1e-15);
  }
}

TEST(Mapping, PrintedFormulasAgreeWhereTheyAreStable) {
  // Spot checks of the rewritten formulas against the survey's printed forms
  // (errata applied), at points where the printed forms lose no precision.
  const double pi = 3.14159265358979323846;
  const double u = 0.6, v = -0.3;
  {
    const Mapping m(MappingMethod::kTangent, 1.0);
    EXPECT_NEAR(m.Forward(u, v).u, 4 / pi * std::atan(u), 1e-15);
  }
  {
    const Mapping m(MappingMethod::kEveritt, 1.4511);
    const double c = 1.4511, wp = 0.4;
    const double printed = (c - std::sqrt(c * c - 4 * (c - 1) * wp)) / (2 * (c - 1));
    EXPECT_NEAR(m.Inverse(wp, wp).u, printed, 1e-14);
  }
  {
    const Mapping m(MappingMethod::kLogistic, 1.9443);
    const double c = 1.9443;
    const double printed =
        (2 * std::exp(c) + 2) / (std::exp(c) - 1) * (1 / (1 + std::exp(-c * u)) - 0.5);
    EXPECT_NEAR(m.Forward(u, v).u, printed, 1e-14);
  }
  {
    const Mapping m(MappingMethod::kSmoothstep, 0.7507);
    const double c = 0.7507;
    auto h = [](double x) { return 0.5 * (3 * (x + 1) * (x + 1) - std::pow(x + 1, 3)) - 1; };
    EXPECT_NEAR(m.Forward(u, v).u, h(c * u) / h(c), 1e-14);
  }
  {
    const Mapping m(MappingMethod::kUniCube);
    EXPECT_NEAR(m.Forward(u, v).u, 6 / pi * std::asin(u / std::sqrt(2 * u * u + 2)), 1e-15);
    const double x = std::sin(pi / 6 * u);
    EXPECT_NEAR(m.Inverse(u, v).u, x / std::sqrt(0.5 - x * x), 1e-14);
  }
  {
    const Mapping m(MappingMethod::kContCube);
    EXPECT_NEAR(m.Forward(u, v).v,
                std::atan(v * std::cos(std::atan(u))) / std::asin(1 / std::sqrt(2 + u * u)),
                1e-15);
  }
  {
    // Nowell, printed forward in terms of the unit direction (x, y, z).
    const Mapping m(MappingMethod::kNowell);
    const double r = std::sqrt(1 + u * u + v * v), y = u / r, z = v / r;
    const double t = -std::sqrt(std::pow(2 * z * z - 2 * y * y - 3, 2) - 24 * y * y);
    const double pu = std::sqrt(t + 2 * y * y - 2 * z * z + 3) / std::sqrt(2.0);
    const double pv = -std::sqrt(t - 2 * y * y + 2 * z * z + 3) / std::sqrt(2.0);
    EXPECT_NEAR(m.Forward(u, v).u, pu, 1e-12);
    EXPECT_NEAR(m.Forward(u, v).v, pv, 1e-12);
  }
  {
    // QSC in the quarter around +u, printed form with the quarter mapped onto
    // itself: theta is the azimuth from +u, mu the adjusted azimuth.
    const Mapping m(MappingMethod::kQsc);
    const double a = 0.7, b = 0.2;
    const double phi = std::acos(1 / std::sqrt(a * a + b * b + 1));
    const double theta = std::atan2(b, a);
    const double mu = std::atan(12 / pi * (theta + std::acos(std::sin(theta) * std::cos(pi / 4)) -
                                           pi / 2));
    const double t = 1 - std::cos(std::atan(1 / std::cos(theta)));
    const double tan_nu = std::sqrt((1 - std::cos(phi)) / (std::cos(mu) * std::cos(mu) * t));
    EXPECT_NEAR(m.Forward(a, b).u, tan_nu * std::cos(mu), 1e-13);
    EXPECT_NEAR(m.Forward(a, b).v, tan_nu * std::sin(mu), 1e-13);
  }
}

TEST(Mapping, QscMapsEachQuarterOntoItself) {
  const Mapping m(MappingMethod::kQsc);
  for (double a : {0.1, 0.5, 0.9, 1.0}) {
    for (double f : {-0.99, -0.5, 0.0, 0.5, 0.99}) {
      const double b = a * f;
      const UV<double> right = m.Forward(a, b), top = m.Forward(b, a);
      EXPECT_GE(right.u, std::fabs(right.v));
      EXPECT_GE(top.v, std::fabs(top.u));
      EXPECT_EQ(right.u, top.v);  // symmetric under u <-> v
      EXPECT_EQ(right.v, top.u);
      EXPECT_EQ(m.Forward(-a, -b).u, -right.u);
    }
  }
}

TEST(Mapping, ParsesNamesAndRejectsUnknownOnes) {
  for (const auto& info : AllMappingMethods()) {
    EXPECT_EQ(ParseMappingMethod(info.name), info.method);
    EXPECT_EQ(Mapping::FromName(info.name).method(), info.method);
  }
  EXPECT_EQ(ParseMappingMethod("QSC"), std::nullopt);
  try {
    Mapping::FromName("mercator");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown mapping method 'mercator' (known: gnomonic, qsc, tangent, nowell, "
                 "contcube, unicube, everitt, algebraic, logistic, smoothstep, tanh)");
  }
}

TEST(Mapping, ValidatesTheParameter) {
  EXPECT_EQ(Mapping(MappingMethod::kAlgebraic).param(), 0.87);
  EXPECT_TRUE(std::isnan(Mapping(MappingMethod::kQsc).param()));
  EXPECT_EQ(Mapping(MappingMethod::kTangent, 1.1823).ToString(), "tangent(1.1823)");
  auto message = [](MappingMethod m, double c) -> std::string {
    try {
      Mapping x(m, c);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no exception";
  };
  EXPECT_EQ(message(MappingMethod::kSmoothstep, 1.5),
            "parameter 1.5 of mapping method 'smoothstep' is out of range: c must lie in (0, 1]");
  EXPECT_EQ(message(MappingMethod::kEveritt, 0),
            "parameter 0 of mapping method 'everitt' is out of range: c must lie in (0, 2]");
  EXPECT_EQ(message(MappingMethod::kTanh, std::nan("")),
            "parameter nan of mapping method 'tanh' is out of range: c must lie in (0, 20]");
  EXPECT_EQ(message(MappingMethod::kQsc, 1), "mapping method 'qsc' takes no parameter");
}

}  // namespace
}  // namespace planet
