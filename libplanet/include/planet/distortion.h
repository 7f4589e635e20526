// libplanet: distortion analysis of the cube mappings (the survey's Sec. 5).
//
// The procedure is the survey's: one cube face, a grid x grid lattice of pixel
// centres of the *adjusted* face, (u', v') in (-1, 1), equal weight per
// pixel. At each point the exact Jacobian of adjusted face -> unit sphere
// (forward-mode automatic differentiation through Mapping::Inverse) gives
// Tissot's indicatrix of the map sphere -> face with semi-axes a >= b, and
//   D_A = a b / R, R = 6 / pi (area of a face over a sixth of the sphere),
//   D_I = a / b.
// Statistics: avg = mean D, max err = max |D - 1|, RMSE = sqrt(mean (D - 1)^2).
#pragma once

#include "planet/mapping.h"

namespace planet {

/// Statistics of one distortion measure over the face lattice.
struct DistortionStats {
  double avg = 0;      ///< mean of D
  double max_err = 0;  ///< max |D - 1|
  double rmse = 0;     ///< sqrt(mean (D - 1)^2)
};

/// The survey's measures for one mapping.
struct DistortionReport {
  Mapping mapping;
  int grid = 0;             ///< lattice size per face side
  DistortionStats area;     ///< D_A = a b / R (ideal 1)
  DistortionStats angle;    ///< D_I = a / b (ideal 1, always >= 1)
  /// Largest over smallest solid angle (steradians) of the grid x grid pixels
  /// of the adjusted face, each the integral of the area element over the
  /// pixel (2 x 2 Gauss-Legendre points); ideal 1, reached by QSC.
  double solid_angle_ratio = 0;
};

/// Measures `mapping` on a grid x grid lattice (the survey uses 512).
/// Throws std::invalid_argument if grid < 2.
DistortionReport AnalyzeDistortion(const Mapping& mapping, int grid = 512);

/// Only the maximum area distortion error max |D_A - 1|, cheaper than
/// AnalyzeDistortion; the objective of OptimizeParameter.
double MaxAreaError(const Mapping& mapping, int grid = 512);

/// Result of a parameter optimisation.
struct OptimizeResult {
  double param = 0;           ///< the c found
  double max_area_error = 0;  ///< max |D_A - 1| at that c
  int evaluations = 0;        ///< objective evaluations used
};

/// Finds the parameter c of `family` (a method with a parameter) that
/// minimises MaxAreaError, to within `tolerance` in c: a coarse scan of the
/// valid range brackets the minimum, then Brent's method (golden section with
/// parabolic steps) refines it. Throws std::invalid_argument for a method
/// without a parameter.
OptimizeResult OptimizeParameter(MappingMethod family, int grid = 512,
                                 double tolerance = 1e-7);

}  // namespace planet
