#include "planet/distortion.h"

#include <gtest/gtest.h>

#include <cmath>

namespace planet {
namespace {

double Round3(double x) { return std::round(x * 1000) / 1000; }

struct SurveyRow {
  MappingMethod method;
  double c;
  double area[3];   // avg, max err, RMSE as printed in Table 2
  double angle[3];
};

// Table 2 rows that a correct implementation reproduces to the printed digits
// (the smoothstep row is not among them: see errata.md).
const SurveyRow kTable2[] = {
    {MappingMethod::kTangent, 1.1823, {1.002, 0.143, 0.041}, {1.290, 0.728, 0.345}},
    {MappingMethod::kTangent, 1.1968, {1.002, 0.138, 0.041}, {1.295, 0.728, 0.351}},
    {MappingMethod::kAlgebraic, 0.87, {1.002, 0.117, 0.044}, {1.271, 0.728, 0.327}},
    {MappingMethod::kLogistic, 1.9443, {1.003, 0.119, 0.055}, {1.257, 0.728, 0.314}},
    {MappingMethod::kTanh, 0.9721, {1.003, 0.119, 0.055}, {1.257, 0.728, 0.314}},
};

TEST(Distortion, ReproducesTable2ToThePrintedDigits) {
  for (const SurveyRow& row : kTable2) {
    const DistortionReport r = AnalyzeDistortion(Mapping(row.method, row.c));
    SCOPED_TRACE(r.mapping.ToString());
    EXPECT_EQ(Round3(r.area.avg), row.area[0]);
    EXPECT_EQ(Round3(r.area.max_err), row.area[1]);
    EXPECT_EQ(Round3(r.area.rmse), row.area[2]);
    EXPECT_EQ(Round3(r.angle.avg), row.angle[0]);
    EXPECT_EQ(Round3(r.angle.max_err), row.angle[1]);
    EXPECT_EQ(Round3(r.angle.rmse), row.angle[2]);
  }
}

TEST(Distortion, QscIsEqualArea) {
  const DistortionReport r = AnalyzeDistortion(Mapping(MappingMethod::kQsc), 128);
  EXPECT_NEAR(r.area.avg, 1, 1e-12);
  EXPECT_LT(r.area.max_err, 1e-12);
  EXPECT_NEAR(r.solid_angle_ratio, 1, 1e-12);
  EXPECT_GT(r.angle.max_err, 0.1);            // equal-area is not conformal
}

// For the gnomonic map, pixel solid angles have a closed form: F(x1,y1) - F(x0,y1) - F(x1,y0) + F(x0,y0),
// F(x, y) = atan(x y / sqrt(1 + x^2 + y^2)).
TEST(Distortion, GnomonicSolidAngleRatioMatchesClosedForm) {
  const int grid = 64;
  auto F = [](double x, double y) { return std::atan(x * y / std::sqrt(1 + x * x + y * y)); };
  auto omega = [&](int i, int j) {
    const double x0 = -1 + 2.0 * i / grid, x1 = -1 + 2.0 * (i + 1) / grid;
    const double y0 = -1 + 2.0 * j / grid, y1 = -1 + 2.0 * (j + 1) / grid;
    return F(x1, y1) - F(x0, y1) - F(x1, y0) + F(x0, y0);
  };
  const double expected = omega(grid / 2, grid / 2) / omega(0, 0);
  const DistortionReport r = AnalyzeDistortion(Mapping(MappingMethod::kGnomonic), grid);
  EXPECT_NEAR(r.solid_angle_ratio, expected, 1e-6);
  // The whole face is a sixth of the sphere: D_A = 1 on average over area.
  EXPECT_GT(r.area.avg, 1);
  EXPECT_NEAR(r.angle.avg, 1.2, 0.2);
}

TEST(Distortion, GnomonicPointValuesAreAnalytic) {
  // On a 2 x 2 lattice the pixel centres are (+-0.5, +-0.5). For the gnomonic
  // map the sphere's area element is (1 + u^2 + v^2)^(-3/2) and the indicatrix
  // axes ratio is sqrt(1 + u^2 + v^2) there (radial vs. tangential scale).
  const DistortionReport r = AnalyzeDistortion(Mapping(MappingMethod::kGnomonic), 2);
  const double q = 1 + 0.25 + 0.25;
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(r.area.avg, std::pow(q, 1.5) * pi / 6, 1e-13);
  EXPECT_NEAR(r.angle.avg, std::sqrt(q), 1e-13);
}

TEST(Distortion, OptimizerFindsTheSurveysParameters) {
  // The survey tuned c by hand to three or four digits; a 1-D optimiser on the
  // same objective lands within its last printed digit.
  const OptimizeResult alg = OptimizeParameter(MappingMethod::kAlgebraic, 256);
  EXPECT_NEAR(alg.param, 0.87, 0.002);
  const OptimizeResult tan = OptimizeParameter(MappingMethod::kTangent, 256);
  EXPECT_NEAR(tan.param, 1.1968, 0.002);
  // The optimum is a minimum: both neighbours are worse.
  EXPECT_LT(alg.max_area_error, MaxAreaError(Mapping(MappingMethod::kAlgebraic, alg.param + 1e-3), 256));
  EXPECT_LT(alg.max_area_error, MaxAreaError(Mapping(MappingMethod::kAlgebraic, alg.param - 1e-3), 256));
}

TEST(Distortion, RejectsBadArguments) {
  EXPECT_THROW(AnalyzeDistortion(Mapping(), 1), std::invalid_argument);
  EXPECT_THROW(OptimizeParameter(MappingMethod::kQsc), std::invalid_argument);
}

}  // namespace
}  // namespace planet
