// Links against an installed libplanet and maps one point through it.
#include <planet/mapping.h>

#include <cmath>
#include <cstdio>

int main() {
  const planet::Mapping m = planet::Mapping::FromName("algebraic");
  const planet::UV<double> a = m.Forward(0.5, -0.25);
  const planet::UV<double> b = m.Inverse(a.u, a.v);
  if (std::fabs(b.u - 0.5) > 1e-12 || std::fabs(b.v + 0.25) > 1e-12) return 1;
  std::printf("%s %.17g %.17g\n", m.ToString().c_str(), a.u, a.v);
  return 0;
}
