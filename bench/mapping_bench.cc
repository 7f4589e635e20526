// Cost of the cube mappings: ns per call, forward and inverse, float and
// double, scalar and batched. Run: build/bench/mapping_bench
#include <benchmark/benchmark.h>

#include <vector>

#include "planet/mapping.h"

namespace {

using planet::Mapping;

constexpr int kPoints = 4096;

template <typename T>
std::vector<T> Points(int seed) {
  std::vector<T> p(kPoints);
  unsigned s = 12345u + seed;
  for (T& x : p) {
    s = s * 1664525u + 1013904223u;
    x = static_cast<T>(-1.0 + 2.0 * (s >> 8) / double(1u << 24));
  }
  return p;
}

template <typename T>
void BM_Scalar(benchmark::State& state, planet::MappingMethod method, bool inverse) {
  const Mapping m(method);
  const std::vector<T> u = Points<T>(1), v = Points<T>(2);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto r = inverse ? m.Inverse(u[i], v[i]) : m.Forward(u[i], v[i]);
    benchmark::DoNotOptimize(r);
    i = (i + 1) & (kPoints - 1);
  }
  state.SetItemsProcessed(state.iterations());
}

template <typename T>
void BM_Batch(benchmark::State& state, planet::MappingMethod method, bool inverse) {
  const Mapping m(method);
  const std::vector<T> u = Points<T>(1), v = Points<T>(2);
  std::vector<T> ou(kPoints), ov(kPoints);
  for (auto _ : state) {
    if (inverse) {
      m.InverseBatch(u.data(), v.data(), ou.data(), ov.data(), kPoints);
    } else {
      m.ForwardBatch(u.data(), v.data(), ou.data(), ov.data(), kPoints);
    }
    benchmark::DoNotOptimize(ou.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}

void RegisterAll() {
  for (const auto& info : planet::AllMappingMethods()) {
    const std::string n = info.name;
    for (bool inverse : {false, true}) {
      const std::string dir = inverse ? "inverse" : "forward";
      benchmark::RegisterBenchmark(("scalar/" + n + "/" + dir + "/double").c_str(),
                                   BM_Scalar<double>, info.method, inverse);
      benchmark::RegisterBenchmark(("scalar/" + n + "/" + dir + "/float").c_str(),
                                   BM_Scalar<float>, info.method, inverse);
      benchmark::RegisterBenchmark(("batch/" + n + "/" + dir + "/double").c_str(),
                                   BM_Batch<double>, info.method, inverse);
      benchmark::RegisterBenchmark(("batch/" + n + "/" + dir + "/float").c_str(),
                                   BM_Batch<float>, info.method, inverse);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  RegisterAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
