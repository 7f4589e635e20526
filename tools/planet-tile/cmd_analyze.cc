// planet-tile analyze: the survey's distortion tables, computed by the library.
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_util.h"
#include "planet/distortion.h"

namespace planet::cli {
namespace {

struct AnalyzeOptions {
  bool json = false;
  std::string optimize;
  int grid = 512;
};

struct Row {
  int table;
  Mapping mapping;
};

// Table 1: the methods from the literature; Table 2: the sigmoid family with
// the parameters the survey tuned.
std::vector<Row> SurveyRows() {
  using M = MappingMethod;
  return {
      {1, Mapping(M::kGnomonic)},       {1, Mapping(M::kQsc)},
      {1, Mapping(M::kTangent, 1.0)},   {1, Mapping(M::kNowell)},
      {1, Mapping(M::kContCube)},       {1, Mapping(M::kUniCube)},
      {1, Mapping(M::kEveritt, 1.4511)},
      {2, Mapping(M::kTangent, 1.1823)}, {2, Mapping(M::kTangent, 1.1968)},
      {2, Mapping(M::kAlgebraic, 0.87)}, {2, Mapping(M::kLogistic, 1.9443)},
      {2, Mapping(M::kSmoothstep, 0.7507)}, {2, Mapping(M::kTanh, 0.9721)},
  };
}

const char* kSmoothstepNote =
    "Note: the survey's smoothstep row (D_A 0.992 0.206 0.101, D_I 1.207 0.755 0.280)\n"
    "was computed with an 'inverse' that is not the inverse of its f, so its samples\n"
    "were not where f puts them. The row above uses the exact inverse\n"
    "w = 2 sin(asin(c (3 - c^2) w' / 2) / 3) / c and does not reproduce it.\n";

nlohmann::json StatsJson(const DistortionStats& s) {
  return {{"avg", s.avg}, {"max_err", s.max_err}, {"rmse", s.rmse}};
}

int RunAnalyze(const AnalyzeOptions& o) {
  if (o.grid < 2 || o.grid > 8192) {
    throw UsageError("--grid must lie in [2, 8192], got " + std::to_string(o.grid));
  }
  if (!o.optimize.empty()) {
    const std::optional<MappingMethod> m = ParseMappingMethod(o.optimize);
    if (!m || !GetMappingMethodInfo(*m).has_param) {
      throw UsageError("--optimize takes a method with a parameter (tangent, everitt, "
                       "algebraic, logistic, smoothstep, tanh), got '" + o.optimize + "'");
    }
    const OptimizeResult r = OptimizeParameter(*m, o.grid);
    if (o.json) {
      nlohmann::json j = {{"method", o.optimize}, {"param", std::round(r.param * 1e5) / 1e5},
                          {"max_area_error", r.max_area_error},
                          {"evaluations", r.evaluations}, {"grid", o.grid}};
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("%s: c = %.5f minimizes the maximum area distortion error "
                  "max|D_A - 1| = %.6f (%d evaluations, %d x %d grid)\n",
                  o.optimize.c_str(), r.param, r.max_area_error, r.evaluations, o.grid, o.grid);
    }
    return 0;
  }

  const std::vector<Row> rows = SurveyRows();
  std::vector<DistortionReport> reports;
  for (const Row& row : rows) reports.push_back(AnalyzeDistortion(row.mapping, o.grid));

  if (o.json) {
    nlohmann::json out = nlohmann::json::array();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const DistortionReport& r = reports[i];
      const MappingMethodInfo& info = r.mapping.info();
      out.push_back({{"method", info.name},
                     {"param", info.has_param ? nlohmann::json(r.mapping.param()) : nlohmann::json()},
                     {"table", rows[i].table},
                     {"area", StatsJson(r.area)},
                     {"angle", StatsJson(r.angle)},
                     {"solid_angle_ratio", r.solid_angle_ratio}});
    }
    std::cout << out.dump(2) << "\n";
    return 0;
  }

  const char* titles[] = {
      "", "Table 1. Cube map variants proposed in the literature",
      "Table 2. Parameterized sigmoid adjustment functions (c minimizing max area error)"};
  for (int table = 1; table <= 2; ++table) {
    std::printf("%s\n(%d x %d pixel centres of one adjusted face; D_A = ab/R, R = 6/pi; "
                "D_I = a/b)\n\n", titles[table], o.grid, o.grid);
    std::printf("%-11s %7s | %-23s | %-23s | %s\n", "method", "c", "D_A avg  max err  RMSE",
                "D_I avg  max err  RMSE", "solid angle max/min");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].table != table) continue;
      const DistortionReport& r = reports[i];
      const MappingMethodInfo& info = r.mapping.info();
      char param[16] = "-";
      if (info.has_param) std::snprintf(param, sizeof param, "%.4f", r.mapping.param());
      std::printf("%-11s %7s | %7.3f  %7.3f  %5.3f | %7.3f  %7.3f  %5.3f | %8.4f\n", info.name,
                  param, r.area.avg, r.area.max_err, r.area.rmse, r.angle.avg, r.angle.max_err,
                  r.angle.rmse, r.solid_angle_ratio);
    }
    std::printf("\n");
  }
  std::printf("%s", kSmoothstepNote);
  return 0;
}

}  // namespace

void AddAnalyzeCommand(CLI::App& app, Runner& run) {
  auto opts = std::make_shared<AnalyzeOptions>();
  CLI::App* cmd = app.add_subcommand(
      "analyze", "Print the survey's distortion tables (Tissot's indicatrix) for every method");
  cmd->add_flag("--json", opts->json, "Print a JSON array, one object per row");
  cmd->add_option("--optimize", opts->optimize,
                  "Find the parameter of FAMILY minimizing the max area distortion error");
  cmd->add_option("--grid", opts->grid, "Lattice size per face side")->capture_default_str();
  cmd->callback([&run, opts] { run = [opts] { return RunAnalyze(*opts); }; });
}

}  // namespace planet::cli
