// planet-tile map and planet-tile analyze, run as a user would.
#include <gtest/gtest.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_test_util.h"
#include "planet/mapping.h"
#include "planet/version.h"

namespace planet {
namespace {

using testing::RunPlanetTile;

std::string Format17(double a, double b) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g %.17g\n", a, b);
  return buf;
}

TEST(CliVersion, PrintsTheProjectVersion) {
  const auto r = RunPlanetTile({"--version"});
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out, std::string("planet-tile ") + PLANET_VERSION_STRING + "\n");
  EXPECT_STREQ(LibraryVersion(), kVersion);
  EXPECT_EQ(std::to_string(kVersionMajor) + "." + std::to_string(kVersionMinor) + "." +
                std::to_string(kVersionPatch),
            kVersion);
}

TEST(CliMap, ForwardAndInverseMatchTheLibrary) {
  const std::string input = "0.5 -0.25\n\n  -1\t1  \n0 0\n";
  const Mapping m(MappingMethod::kAlgebraic, 0.9);
  const auto fwd = RunPlanetTile({"map", "--method", "algebraic", "--param", "0.9"}, input);
  EXPECT_EQ(fwd.status, 0);
  EXPECT_EQ(fwd.err, "");
  const UV<double> a = m.Forward(0.5, -0.25);
  EXPECT_EQ(fwd.out, Format17(a.u, a.v) + Format17(-1, 1) + Format17(0, 0));

  const auto inv = RunPlanetTile({"map", "--method", "algebraic", "--param", "0.9", "--inverse"},
                                 Format17(a.u, a.v));
  EXPECT_EQ(inv.status, 0);
  std::istringstream back(inv.out);
  double u = 0, v = 0;
  back >> u >> v;
  EXPECT_NEAR(u, 0.5, 1e-15);
  EXPECT_NEAR(v, -0.25, 1e-15);
}

TEST(CliMap, DefaultsToQsc) {
  const auto r = RunPlanetTile({"map"}, "0.25 0.5\n");
  EXPECT_EQ(r.status, 0);
  const UV<double> a = Mapping(MappingMethod::kQsc).Forward(0.25, 0.5);
  EXPECT_EQ(r.out, Format17(a.u, a.v));
  EXPECT_EQ(RunPlanetTile({"map", "--method", "gnomonic"}, "0.25 0.5\n").out, "0.25 0.5\n");
}

TEST(CliMap, StopsAtABadLineWithoutAPartialLine) {
  const auto r = RunPlanetTile({"map", "--method", "qsc"}, "0.5 0.5\n1.5 0\n0.1 0.1\n");
  EXPECT_EQ(r.status, 2);
  const UV<double> a = Mapping(MappingMethod::kQsc).Forward(0.5, 0.5);
  EXPECT_EQ(r.out, Format17(a.u, a.v));
  EXPECT_EQ(r.err, "planet-tile: error: standard input, line 2: coordinate 1.5 is outside [-1, 1]\n");
}

struct BadInput {
  std::vector<std::string> args;
  std::string input;
  std::string error;
};

TEST(CliMap, RejectsBadInputWithOneClearMessage) {
  const std::string usage = "Run 'planet-tile --help' for usage.\n";
  const BadInput cases[] = {
      {{"map", "--method", "mercator"}, "0 0\n",
       "planet-tile: error: unknown mapping method 'mercator' (known: gnomonic, qsc, tangent, "
       "nowell, contcube, unicube, everitt, algebraic, logistic, smoothstep, tanh)\n"},
      {{"map", "--method", "smoothstep", "--param", "1.5"}, "0 0\n",
       "planet-tile: error: parameter 1.5 of mapping method 'smoothstep' is out of range: c must "
       "lie in (0, 1]\n"},
      {{"map", "--method", "qsc", "--param", "2"}, "0 0\n",
       "planet-tile: error: mapping method 'qsc' takes no parameter\n"},
      {{"map"}, "0.1 abc\n",
       "planet-tile: error: standard input, line 1: 'abc' is not a finite number\n"},
      {{"map"}, "0.1 nan\n",
       "planet-tile: error: standard input, line 1: 'nan' is not a finite number\n"},
      {{"map"}, "0.1\n",
       "planet-tile: error: standard input, line 1: expected two numbers 'u v', got '0.1'\n"},
      {{"map"}, "0.1 0.2 0.3\n",
       "planet-tile: error: standard input, line 1: expected two numbers 'u v', got '0.1 0.2 "
       "0.3'\n"},
      {{"map", "--foo"}, "", "planet-tile: error: The following argument was not expected: --foo\n" + usage},
      {{"map", "--param"}, "", "planet-tile: error: --param: 1 required FLOAT missing\n" + usage},
      {{"map", "--method", "tanh", "--param", "abc"}, "",
       "planet-tile: error: Could not convert: --param = abc\n" + usage},
      {{}, "", "planet-tile: error: A subcommand is required\n" + usage},
      {{"mapp"}, "",
       "planet-tile: error: unknown command 'mapp' (commands: analyze, map, faces, query, build, merge, add, info, verify, sample, serve)\n"},
  };
  for (const BadInput& c : cases) {
    const auto r = RunPlanetTile(c.args, c.input);
    SCOPED_TRACE(c.error);
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(r.err, c.error);
  }
}

TEST(CliAnalyze, JsonHasOneObjectPerRow) {
  const auto r = RunPlanetTile({"analyze", "--json", "--grid", "64"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json rows = nlohmann::json::parse(r.out);
  ASSERT_TRUE(rows.is_array());
  ASSERT_EQ(rows.size(), 13u);
  for (const auto& row : rows) {
    for (const char* key : {"method", "param", "area", "angle", "solid_angle_ratio"}) {
      EXPECT_TRUE(row.contains(key)) << key;
    }
    for (const char* key : {"avg", "max_err", "rmse"}) {
      EXPECT_TRUE(row["area"][key].is_number());
      EXPECT_TRUE(row["angle"][key].is_number());
    }
  }
  EXPECT_EQ(rows[1]["method"], "qsc");
  EXPECT_TRUE(rows[1]["param"].is_null());
  EXPECT_LT(rows[1]["area"]["max_err"].get<double>(), 1e-12);
  EXPECT_EQ(rows[9]["method"], "algebraic");
  EXPECT_EQ(rows[9]["param"].get<double>(), 0.87);
}

TEST(CliAnalyze, TablesMatchTheSurvey) {
  const auto r = RunPlanetTile({"analyze"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Table 1."), std::string::npos);
  EXPECT_NE(r.out.find("Table 2."), std::string::npos);
  EXPECT_NE(r.out.find("algebraic    0.8700 |   1.002    0.117  0.044 |   1.271    0.728  0.327"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("Note: the survey's smoothstep row"), std::string::npos);
}

TEST(CliAnalyze, OptimizeFindsTheParameter) {
  const auto r = RunPlanetTile({"analyze", "--optimize", "tanh", "--grid", "128", "--json"});
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_NEAR(j["param"].get<double>(), 0.9721, 0.01);  // coarser grid, nearby optimum
  EXPECT_EQ(j["method"], "tanh");
}

TEST(CliAnalyze, RejectsBadOptions) {
  auto r = RunPlanetTile({"analyze", "--optimize", "qsc"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "planet-tile: error: --optimize takes a method with a parameter (tangent, everitt, "
            "algebraic, logistic, smoothstep, tanh), got 'qsc'\n");
  r = RunPlanetTile({"analyze", "--grid", "1"});
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "planet-tile: error: --grid must lie in [2, 8192], got 1\n");
}

}  // namespace
}  // namespace planet
