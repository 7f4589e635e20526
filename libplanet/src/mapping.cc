#include "planet/mapping.h"

#include <cmath>
#include <limits>
#include <charconv>
#include <stdexcept>

#include "mapping_impl.h"

namespace planet {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The parameter ranges are where f is a monotonic bijection of [-1, 1] that
// double precision can evaluate and invert: Everitt needs c <= 2 (f' >= 0 at
// the edge), smoothstep c <= 1 (its turning point at cw = 1); the sigmoids
// saturate (tanh(c) rounds to 1) beyond the upper bounds.
constexpr MappingMethodInfo kMethods[] = {
    {MappingMethod::kGnomonic, "gnomonic", false, kNaN, kNaN, kNaN, true,
     "standard cube map (gnomonic projection), identity adjustment"},
    {MappingMethod::kQsc, "qsc", false, kNaN, kNaN, kNaN, false,
     "Quadrilateralized Spherical Cube, equal-area (O'Neill and Laubscher)"},
    {MappingMethod::kTangent, "tangent", true, 1.0, 0.0, 100.0, true,
     "tangent adjustment atan(c w)/atan(c); c = 1 is Eq. 2, c = 1.1823 Zucker-Higashi"},
    {MappingMethod::kNowell, "nowell", false, kNaN, kNaN, kNaN, false,
     "Nowell's cartesian cube-to-sphere mapping"},
    {MappingMethod::kContCube, "contcube", false, kNaN, kNaN, kNaN, false,
     "Continuous Cube (Grimm and Niebruegge)"},
    {MappingMethod::kUniCube, "unicube", false, kNaN, kNaN, kNaN, true,
     "Unicube (Ho et al.)"},
    {MappingMethod::kEveritt, "everitt", true, 1.4511, 0.0, 2.0, true,
     "Everitt's quadratic adjustment w (c + (1 - c)|w|)"},
    {MappingMethod::kAlgebraic, "algebraic", true, 0.87, 0.0, 100.0, true,
     "algebraic sigmoid w sqrt((1 + c^2)/(1 + c^2 w^2)), the survey's recommendation"},
    {MappingMethod::kLogistic, "logistic", true, 1.9443, 0.0, 40.0, true,
     "logistic sigmoid, equal to tanh with c/2"},
    {MappingMethod::kSmoothstep, "smoothstep", true, 0.7507, 0.0, 1.0, true,
     "smoothstep sigmoid w (3 - c^2 w^2)/(3 - c^2)"},
    {MappingMethod::kTanh, "tanh", true, 0.9721, 0.0, 20.0, true,
     "hyperbolic tangent sigmoid tanh(c w)/tanh(c)"},
};

// Shortest text that reads back as the same double ("1.1823", not
// "1.1822999999999999").
std::string FormatParam(double c) {
  if (std::isnan(c)) return "nan";
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, c);
  return std::string(buf, r.ptr);
}

Mapping::Constants MakeConstants(MappingMethod m, double c) {
  Mapping::Constants k;
  k.c = c;
  switch (m) {
    case MappingMethod::kTangent: k.k1 = std::atan(c); break;
    case MappingMethod::kAlgebraic: k.k1 = 1 + c * c; break;
    case MappingMethod::kLogistic: k.k1 = std::tanh(0.5 * c); break;
    case MappingMethod::kTanh: k.k1 = std::tanh(c); break;
    case MappingMethod::kSmoothstep: k.k1 = 3 - c * c; break;
    default: break;
  }
  if (k.k1 != 0) k.inverse_k1 = 1 / k.k1;
  return k;
}

template <typename T>
void Batch(bool forward, MappingMethod m, const Mapping::Constants& kd,
           const T* u, const T* v, T* ou, T* ov, std::size_t n) {
  const detail::Consts<T> k = detail::CastConstants<T>(kd);
  // The dispatch sits outside the loop: one per batch.
  auto run = [&](auto method_tag) {
    constexpr MappingMethod kM = decltype(method_tag)::value;
    for (std::size_t i = 0; i < n; ++i) {
      const UV<T> r = forward ? detail::Forward<T>(kM, k, u[i], v[i])
                              : detail::Inverse<T>(kM, k, u[i], v[i]);
      ou[i] = r.u;
      ov[i] = r.v;
    }
  };
  detail::WithMethod(m, run);
}

}  // namespace

std::span<const MappingMethodInfo> AllMappingMethods() { return kMethods; }

const MappingMethodInfo& GetMappingMethodInfo(MappingMethod method) {
  return kMethods[static_cast<int>(method)];
}

std::optional<MappingMethod> ParseMappingMethod(std::string_view name) {
  for (const auto& info : kMethods) {
    if (name == info.name) return info.method;
  }
  return std::nullopt;
}

Mapping::Mapping(MappingMethod method)
    : method_(method),
      param_(GetMappingMethodInfo(method).default_param),
      constants_(MakeConstants(method, param_)) {}

Mapping::Mapping(MappingMethod method, double param) : method_(method), param_(param) {
  const MappingMethodInfo& info = GetMappingMethodInfo(method);
  if (!info.has_param) {
    throw std::invalid_argument(std::string("mapping method '") + info.name +
                                "' takes no parameter");
  }
  if (!(param > info.min_param && param <= info.max_param)) {
    throw std::invalid_argument(std::string("parameter ") + FormatParam(param) +
                                " of mapping method '" + info.name +
                                "' is out of range: c must lie in (" +
                                FormatParam(info.min_param) + ", " +
                                FormatParam(info.max_param) + "]");
  }
  constants_ = MakeConstants(method, param);
}

Mapping Mapping::FromName(std::string_view name, std::optional<double> param) {
  const std::optional<MappingMethod> m = ParseMappingMethod(name);
  if (!m) {
    std::string known;
    for (const auto& info : kMethods) {
      if (!known.empty()) known += ", ";
      known += info.name;
    }
    throw std::invalid_argument("unknown mapping method '" + std::string(name) +
                                "' (known: " + known + ")");
  }
  return param ? Mapping(*m, *param) : Mapping(*m);
}

std::string Mapping::ToString() const {
  std::string s = info().name;
  if (info().has_param) {
    s += '(';
    s += FormatParam(param_);
    s += ')';
  }
  return s;
}

UV<double> Mapping::Forward(double u, double v) const {
  return detail::Forward<double>(method_, detail::CastConstants<double>(constants_), u, v);
}
UV<float> Mapping::Forward(float u, float v) const {
  return detail::Forward<float>(method_, detail::CastConstants<float>(constants_), u, v);
}
UV<double> Mapping::Inverse(double u, double v) const {
  return detail::Inverse<double>(method_, detail::CastConstants<double>(constants_), u, v);
}
UV<float> Mapping::Inverse(float u, float v) const {
  return detail::Inverse<float>(method_, detail::CastConstants<float>(constants_), u, v);
}

void Mapping::ForwardBatch(const double* u, const double* v, double* ou, double* ov,
                           std::size_t n) const {
  Batch(true, method_, constants_, u, v, ou, ov, n);
}
void Mapping::ForwardBatch(const float* u, const float* v, float* ou, float* ov,
                           std::size_t n) const {
  Batch(true, method_, constants_, u, v, ou, ov, n);
}
void Mapping::InverseBatch(const double* u, const double* v, double* ou, double* ov,
                           std::size_t n) const {
  Batch(false, method_, constants_, u, v, ou, ov, n);
}
void Mapping::InverseBatch(const float* u, const float* v, float* ou, float* ov,
                           std::size_t n) const {
  Batch(false, method_, constants_, u, v, ou, ov, n);
}

}  // namespace planet
