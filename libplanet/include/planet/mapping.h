// libplanet: the cube mapping methods of Lambers' survey.
//
// A mapping moves points within one cube face: it takes the standard cube map
// coordinates (u, v) (the gnomonic projection of a direction onto the face,
// see coords.h, step 4) to adjusted coordinates (u', v') (step 5), both in
// [-1, 1]^2, and back. Every method keeps the face's edges and corners fixed
// (f(+-1) = +-1) and is continuous across all twelve cube edges, so tiles laid
// out as a regular grid in (u', v') meet without gaps.
//
// Formulations are the survey's (M. Lambers, "Survey of Cube Mapping Methods
// in Interactive Computer Graphics", The Visual Computer, 2019), corrected
// where its published text is damaged or wrong (docs/mappings.md lists each
// correction) and rewritten without cancellation so that
// Inverse(Forward(p)) returns p to ~1e-7 in float and ~1e-15 in double for
// every method. docs/mappings.md gives each formula as implemented.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace planet {

/// The mapping methods of the survey (section numbers refer to it).
enum class MappingMethod : std::uint8_t {
  kGnomonic,    ///< 4.1 standard cube map: the identity adjustment.
  kQsc,         ///< 4.2 Quadrilateralized Spherical Cube (equal-area).
  kTangent,     ///< 4.3 tangent adjustment, parameter c (1 = Eq. 2).
  kNowell,      ///< 4.4 Nowell's cartesian mapping.
  kContCube,    ///< 4.5 Continuous Cube (Grimm and Niebruegge).
  kUniCube,     ///< 4.6 Unicube (Ho et al.).
  kEveritt,     ///< 4.7 Everitt's quadratic adjustment, parameter c.
  kAlgebraic,   ///< 4.8 algebraic sigmoid, parameter c (recommended 0.87).
  kLogistic,    ///< 4.8 logistic sigmoid, parameter c.
  kSmoothstep,  ///< 4.8 smoothstep sigmoid, parameter c in (0, 1].
  kTanh,        ///< 4.8 hyperbolic tangent sigmoid, parameter c.
};

/// The mapping every pyramid, command and default-constructed Mapping uses
/// unless told otherwise: qsc, equal-area (each tile of a level covers the
/// same area of the sphere), and PROJ's `qsc` projection.
inline constexpr MappingMethod kDefaultMappingMethod = MappingMethod::kQsc;
/// Its name, as MappingMethodInfo gives it and a manifest records it.
inline constexpr const char kDefaultMappingName[] = "qsc";

/// Static facts about one method.
struct MappingMethodInfo {
  MappingMethod method;
  const char* name;        ///< Lower-case name used by the CLI and manifests.
  bool has_param;          ///< Whether the method takes a parameter c.
  double default_param;    ///< Default c (NaN when the method has none).
  double min_param;        ///< Valid c lies in (min_param, max_param].
  double max_param;
  bool separable;          ///< f applies the same 1-D function to u and v.
  const char* description;
};

/// All methods, in the order of the enum.
std::span<const MappingMethodInfo> AllMappingMethods();

/// The facts about `method`.
const MappingMethodInfo& GetMappingMethodInfo(MappingMethod method);

/// The method called `name` (as in MappingMethodInfo::name), if any.
std::optional<MappingMethod> ParseMappingMethod(std::string_view name);

/// A point of a face in standard (u, v) or adjusted (u', v') coordinates.
template <typename T>
struct UV {
  T u;
  T v;
};

/// A mapping method with its parameter, ready to evaluate.
///
/// Cheap to copy; thread-safe (immutable after construction). Forward and
/// Inverse take points in [-1, 1]^2; outside it the result is unspecified
/// (but finite where the formula is).
class Mapping {
 public:
  /// The default mapping, qsc (kDefaultMappingMethod).
  Mapping() : Mapping(kDefaultMappingMethod) {}

  /// `method` with its default parameter.
  explicit Mapping(MappingMethod method);

  /// `method` with parameter `param`. Throws std::invalid_argument, with a
  /// message naming the method and its valid range, when the method takes no
  /// parameter or `param` lies outside (min_param, max_param].
  Mapping(MappingMethod method, double param);

  /// The method called `name` with `param` (or its default). Throws
  /// std::invalid_argument for an unknown name (the message lists the known
  /// ones) or an invalid parameter.
  static Mapping FromName(std::string_view name,
                          std::optional<double> param = std::nullopt);

  MappingMethod method() const { return method_; }
  const MappingMethodInfo& info() const { return GetMappingMethodInfo(method_); }
  /// The parameter c; NaN for methods without one.
  double param() const { return param_; }
  /// "name" or "name(c)", e.g. "algebraic(0.87)".
  std::string ToString() const;

  /// Standard (u, v) -> adjusted (u', v'), computed in the precision of T.
  UV<double> Forward(double u, double v) const;
  UV<float> Forward(float u, float v) const;
  /// Adjusted (u', v') -> standard (u, v), computed in the precision of T.
  UV<double> Inverse(double u, double v) const;
  UV<float> Inverse(float u, float v) const;

  /// Batched forms over arrays of equal length n (u[i], v[i] -> out_u[i],
  /// out_v[i]); the output may alias the input. One dispatch per call.
  void ForwardBatch(const double* u, const double* v, double* out_u,
                    double* out_v, std::size_t n) const;
  void ForwardBatch(const float* u, const float* v, float* out_u, float* out_v,
                    std::size_t n) const;
  void InverseBatch(const double* u, const double* v, double* out_u,
                    double* out_v, std::size_t n) const;
  void InverseBatch(const float* u, const float* v, float* out_u, float* out_v,
                    std::size_t n) const;

  /// Precomputed functions of the parameter, used by the implementations.
  struct Constants {
    double c = 0;           ///< the parameter
    double k1 = 0;          ///< method-specific, see mapping.cc
    double inverse_k1 = 0;  ///< 1 / k1 (0 where k1 is 0), for LocateTile's fast paths
  };
  const Constants& constants() const { return constants_; }

  friend bool operator==(const Mapping& a, const Mapping& b) {
    return a.method_ == b.method_ &&
           (a.param_ == b.param_ || (a.param_ != a.param_ && b.param_ != b.param_));
  }

 private:
  MappingMethod method_;
  double param_;
  Constants constants_;
};

}  // namespace planet
