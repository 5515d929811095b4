// Scene validation: every violation reported at once with its JSON pointer; shipped scenes are valid;
// defaults are filled in; the parameter docs are generated from the same table.
#include <gtest/gtest.h>

#include <filesystem>

#include <fstream>
#include <sstream>

#include "snowsph/params.hpp"
#include "snowsph/scene_json.hpp"

using namespace snowsph;
using nlohmann::json;

namespace {
json minimal() {
  return json::parse(R"({"name": "t", "dimension": 2, "end_time": 0.1, "resolution": {"dx": 0.01},
    "domain": {"min": [0, 0], "max": [1, 1]}, "fluid_blocks": [{"min": [0.1, 0.1], "max": [0.3, 0.3]}]})");
}
bool has(const SceneLoad& l, const std::string& ptr, const std::string& words = "") {
  for (const auto& v : l.violations)
    if (v.pointer == ptr && v.message.find(words) != std::string::npos) return true;
  return false;
}
}  // namespace

TEST(SceneJson, MinimalSceneIsValidWithDefaults) {
  const auto l = parse_scene(minimal());
  ASSERT_TRUE(l.ok()) << format_violations(l.violations);
  EXPECT_DOUBLE_EQ(l.scene->solver.h_factor, 1.3);
  EXPECT_DOUBLE_EQ(l.scene->solver.cfl, 0.2);
  EXPECT_DOUBLE_EQ(l.scene->solver.gravity.y, -9.81);
  EXPECT_DOUBLE_EQ(l.scene->solver.reference_depth, 0.2);  // tallest block
  EXPECT_EQ(l.normalised["resolution"]["h_factor"], 1.3);
  EXPECT_EQ(l.normalised["artificial_viscosity"]["alpha"], 0.01);
  EXPECT_TRUE(l.scene->geometry.walls.empty());
}

TEST(SceneJson, AllViolationsAtOnceWithPointers) {
  json s = minimal();
  s["resolution"]["h_factor"] = 7.0;            // out of range
  s["resolution"]["dxx"] = 1;                   // unknown key
  s.erase("end_time");                          // missing required
  s["fluid"]["rho0"] = "heavy";                 // wrong type
  s["walls"] = json::array({{{"type", "tank"}, {"min", {0, 0}}, {"max", {1, 1}}, {"u", {1, 0}}},
                            {{"type", "sphere"}}});
  s["domain"]["max"] = {1, 1, 1};               // wrong length for 2-D
  const auto l = parse_scene(s);
  EXPECT_FALSE(l.ok());
  EXPECT_TRUE(has(l, "/resolution/h_factor", "[1, 2.5]"));
  EXPECT_TRUE(has(l, "/resolution/dxx", "unknown key"));
  EXPECT_TRUE(has(l, "/end_time", "missing"));
  EXPECT_TRUE(has(l, "/fluid/rho0", "number"));
  EXPECT_TRUE(has(l, "/walls/0/u", "not used by walls of type 'tank'"));
  EXPECT_TRUE(has(l, "/walls/1/type", "one of: tank, solid_box, rectangle"));
  EXPECT_TRUE(has(l, "/domain/max", "2 numbers"));
  EXPECT_GE(l.violations.size(), 7u);
  for (const auto& v : l.violations) EXPECT_FALSE(v.message.empty());
}

TEST(SceneJson, CrossFieldChecks) {
  json s = minimal();
  s["fluid_blocks"][0]["max"] = {0.05, 0.3};   // max < min
  s["domain"]["periodic"] = {true, false};
  s["domain"]["max"] = {0.05, 1};               // too short to be periodic, and block outside
  auto l = parse_scene(s);
  EXPECT_TRUE(has(l, "/fluid_blocks/0/max/0", "must exceed"));
  // A corner that was refused is not compared: 3-D corners in a 2-D scene are reported as such, and no
  // "must exceed min[0] = 0" follows for a max of 1 (session 29).
  s = minimal();
  s["domain"] = {{"min", {0, 0, 0}}, {"max", {1, 1, 1}}};
  l = parse_scene(s);
  EXPECT_TRUE(has(l, "/domain/min", "array of 2"));
  EXPECT_TRUE(has(l, "/domain/max", "array of 2"));
  EXPECT_FALSE(has(l, "/domain/max/0")) << format_violations(l.violations);
  EXPECT_FALSE(has(l, "/domain/max/1")) << format_violations(l.violations);
  s = minimal();
  s["domain"]["periodic"] = {true, false};
  s["domain"]["max"] = {0.05, 1};
  s["fluid_blocks"][0] = {{"min", {0.0, 0.1}}, {"max", {0.04, 0.3}}};
  l = parse_scene(s);
  EXPECT_TRUE(has(l, "/domain/periodic/0", "6.6h"));
  // The list-free scan serves inviscid runs only; the field is named with what it needs.
  s = minimal();
  s["resolution"]["neighbors"] = "cell_scan";
  l = parse_scene(s);
  ASSERT_TRUE(l.ok()) << format_violations(l.violations);
  EXPECT_EQ(l.scene->solver.neighbors, NeighborStorage::CellScan);
  s["material"]["viscosity"] = 0.1;
  l = parse_scene(s);
  EXPECT_TRUE(has(l, "/resolution/neighbors", "inviscid"));
}

TEST(SceneJson, MalformedJson) {
  const auto l = parse_scene_text("{\"name\": ");
  ASSERT_EQ(l.violations.size(), 1u);
  EXPECT_NE(l.violations[0].message.find("malformed JSON"), std::string::npos);
}

// A wrong type on a boolean or string field is a violation naming the field, like any other, not an
// exception from the JSON library (which used to end `snowsph check` with exit 1 and the service with 500).
TEST(SceneJson, WrongTypesOnBooleanAndStringFieldsAreViolations) {
  json s = minimal();
  s["name"] = 5;
  s["description"] = 5;
  s["fluid_blocks"][0]["hydrostatic"] = "yes";
  s["boundary"]["skip_unreached"] = 1;
  s["output"]["boundary_every_frame"] = "no";
  s["error_estimate"] = 0;
  s["walls"] = json::array({{{"type", "tank"}, {"min", {0, 0}}, {"max", {1, 1}}, {"open_top", "true"}, {"kind", 3}},
                            {{"type", "rectangle"}, {"origin", {0, 0}}, {"u", {1, 0}}, {"flip", 1}, {"tile", nullptr}}});
  SceneLoad l;
  ASSERT_NO_THROW(l = parse_scene(s));
  EXPECT_FALSE(l.ok());
  for (const char* p : {"/name", "/description", "/fluid_blocks/0/hydrostatic", "/boundary/skip_unreached",
                        "/output/boundary_every_frame", "/error_estimate", "/walls/0/open_top", "/walls/0/kind",
                        "/walls/1/flip"})
    EXPECT_TRUE(has(l, p)) << p << "\n" << format_violations(l.violations);
}

// Text that parses into something no scene reader could take: too deep, or a number beyond double.
TEST(SceneJson, DeeplyNestedTextAndHugeNumbersAreRefusedAsText) {
  const std::string deep = "{\"a\":" + std::string(100000, '[') + std::string(100000, ']') + "}";
  EXPECT_THROW(parse_json_text(deep), JsonTextError);
  SceneLoad l = parse_scene_text(deep);
  ASSERT_EQ(l.violations.size(), 1u);
  EXPECT_NE(l.violations[0].message.find("nested deeper than 64"), std::string::npos) << l.violations[0].message;
  const std::string ok = std::string(64, '[') + std::string(64, ']');
  EXPECT_NO_THROW(parse_json_text(ok));
  EXPECT_THROW(parse_json_text("[" + ok + "]"), JsonTextError);
  EXPECT_NO_THROW(parse_json_text(R"({"a": "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[\"["})"));
  l = parse_scene_text(R"({"end_time": 1e400})");
  ASSERT_EQ(l.violations.size(), 1u);
  EXPECT_NE(l.violations[0].message.find("1e400"), std::string::npos) << l.violations[0].message;
}

// A key the chosen treatment, obstacle or metric does not use, or cannot use, is reported, not ignored.
TEST(SceneJson, KeysThatWouldDoNothingAreReported) {
  json s = minimal();
  s["material"] = {{"viscosity", 0.1}, {"solver_tolerance", 1e-6}, {"solver_picard_iterations", 4}};
  auto l = parse_scene(s);
  EXPECT_TRUE(has(l, "/material/solver_tolerance", "viscosity_treatment implicit"));
  EXPECT_TRUE(has(l, "/material/solver_picard_iterations", "viscosity_treatment implicit"));
  s["material"]["viscosity_treatment"] = "implicit";
  l = parse_scene(s);
  EXPECT_TRUE(l.ok()) << format_violations(l.violations);
  s["material"] = {{"model", "bingham_mohr_coulomb"}, {"viscosity_treatment", "implicit"}, {"viscosity_cap", 100}};
  l = parse_scene(s);
  EXPECT_TRUE(has(l, "/material/viscosity_cap", "explicit"));
  s["material"]["viscosity_treatment"] = "explicit";
  l = parse_scene(s);
  EXPECT_TRUE(l.ok()) << format_violations(l.violations);
  // The front's axis must exist; the column height's must be horizontal (here in 2-D: 0).
  s = minimal();
  s["metrics"] = {{"front", {{"axis", 2}}}, {"column_height", {{"axis", 1}, {"band", 0.01}}}};
  l = parse_scene(s);
  EXPECT_TRUE(has(l, "/metrics/front/axis", "below the dimension"));
  EXPECT_TRUE(has(l, "/metrics/column_height/axis", "horizontal"));
  s["metrics"] = {{"front", {{"axis", 1}}}, {"column_height", {{"axis", 0}, {"band", 0.01}}}};
  EXPECT_TRUE(parse_scene(s).ok());
  // A flume without an obstacle takes no obstacle position; its plan-view grid is bounded.
  std::ifstream f(std::string(SNOWSPH_SCENES) + "/kato-a-preview.json");
  const json kato = json::parse(f);
  ASSERT_TRUE(parse_scene(kato).ok());
  json k = kato;
  k["flume"]["obstacle"] = {{"type", "none"}, {"position", 0.3}};
  EXPECT_TRUE(has(parse_scene(k), "/flume/obstacle/position", "type none"));
  k = kato;
  k["flume"]["metrics"]["deposit_cell"] = 0.001;  // 4.3 m x 1.8 m: 7.8e6 cells
  EXPECT_TRUE(parse_scene(k).ok()) << format_violations(parse_scene(k).violations);
  k["flume"]["runout_length"] = 10.0;
  EXPECT_TRUE(has(parse_scene(k), "/flume/metrics/deposit_cell", "more than 1e7"));
}

// Every shipped scene is valid, and so is its normalised form (every default filled in), which reads back
// to itself: the service stores and re-runs normalised scenes.
TEST(SceneJson, ShippedScenesAndTheirNormalisedFormsAreValid) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(SNOWSPH_SCENES)) {
    if (e.path().extension() != ".json") continue;
    ++n;
    const std::string f = e.path().filename().string();
    const auto l = load_scene_file(e.path());
    EXPECT_TRUE(l.ok()) << f << ":\n" << format_violations(l.violations);
    if (!l.ok()) continue;
    EXPECT_NE(describe_scene(*l.scene).find("fluid and"), std::string::npos);
    const auto again = parse_scene(l.normalised);
    EXPECT_TRUE(again.ok()) << f << " normalised:\n" << format_violations(again.violations);
    EXPECT_EQ(again.normalised, l.normalised) << f;
  }
  EXPECT_GE(n, 17);
}

// The description states the snow's mass, and how far it is from what the blocks' volume holds: the node
// lattice of the Kato release carries 31^3 / 30^3 - 1 = +10.3 % at the paper's dx, and +21.4 % in the preview
// (16^3 particles of (0.02 m)^3 for a 0.3 m cube); a cell-centred block carries its volume.
TEST(SceneJson, DescriptionStatesTheSnowsMassAgainstItsVolume) {
  const auto paper = load_scene_file(std::string(SNOWSPH_SCENES) + "/kato-a.json");
  ASSERT_TRUE(paper.ok());
  const std::string d = describe_scene(*paper.scene);
  EXPECT_NE(d.find("Fluid mass 9.533 kg (29791 particles"), std::string::npos) << d;
  EXPECT_NE(d.find("holds 8.64 kg (+10.3 %: a node lattice"), std::string::npos) << d;
  const auto preview = load_scene_file(std::string(SNOWSPH_SCENES) + "/kato-a-preview.json");
  ASSERT_TRUE(preview.ok());
  EXPECT_NE(describe_scene(*preview.scene).find("(+21.4 %"), std::string::npos) << describe_scene(*preview.scene);
  const auto cube = load_scene_file(std::string(SNOWSPH_SCENES) + "/snow-cube-rest-3d.json");
  ASSERT_TRUE(cube.ok());
  EXPECT_NE(describe_scene(*cube.scene).find("Fluid mass 8.64 kg (3375 particles of rho0 dx^3)."), std::string::npos)
      << describe_scene(*cube.scene);
}

TEST(SceneJson, DocsAreGeneratedFromTheParameterTable) {
  std::ifstream f(std::string(SNOWSPH_SCENES) + "/../docs/scene-format.md");
  ASSERT_TRUE(f) << "docs/scene-format.md missing";
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find(params_markdown()), std::string::npos)
      << "docs/scene-format.md is out of date: regenerate the table with `snowsph params --markdown`";
}

TEST(SceneJson, EveryParameterHasUnitOrTypeAndDescription) {
  for (const auto& p : scene_params()) {
    EXPECT_NE(std::string(p.description), "") << p.pointer;
    EXPECT_EQ(std::string(p.pointer).front(), '/');
    if (p.default_json) {
      EXPECT_TRUE(json::accept(p.default_json)) << p.pointer;
    }
  }
}
