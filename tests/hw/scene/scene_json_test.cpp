#include "youbot/hw/scene_json.hpp"

#include <gtest/gtest.h>

#include <string>

#include "youbot/core/frames.hpp"

namespace youbot::hw {
namespace {

using core::ErrorCode;

// The example of the contracts' "Scene JSON" section, verbatim.
constexpr const char* kContractExample = R"json({
  "name": "demo",
  "robot": {"x": 0, "y": 0, "yaw": 0, "gripper_offset": 0.02},
  "objects": [
    {"id": "cube", "shape": "box", "size": [0.03, 0.03, 0.03], "position": [1.2, 0.3, 0.015],
     "rpy": [0, 0, 0.4], "colour": "#22aa44", "mass": 0.1},
    {"id": "table", "shape": "box", "size": [0.4, 0.3, 0.12], "position": [-1.0, 1.0, 0.06],
     "colour": "#2244cc", "fixed": true},
    {"id": "ball", "shape": "sphere", "radius": 0.03, "position": [0.8, -0.9, 0.03], "colour": "#dd3322"},
    {"id": "can", "shape": "cylinder", "radius": 0.02, "length": 0.08, "position": [1.5, -0.2, 0.04]},
    {"id": "wedge", "shape": "prism", "size": [0.06, 0.04, 0.05], "position": [2.0, 1.0, 0.025]},
    {"id": "bench", "shape": "compound", "fixed": true, "position": [0, 2, 0], "parts": [
      {"shape": "box", "size": [0.5, 0.3, 0.02], "position": [0, 0, 0.25]},
      {"shape": "box", "size": [0.02, 0.3, 0.24], "position": [-0.24, 0, 0.12]},
      {"shape": "box", "size": [0.02, 0.3, 0.24], "position": [0.24, 0, 0.12]}]}
  ]
})json";

/// A scene with one object given as JSON text.
std::string WithObject(const std::string& object) { return R"({"objects": [)" + object + "]}"; }

void ExpectInvalid(const std::string& json, const std::string& field) {
  const core::Expected<core::Scene> scene = ParseScene(json);
  ASSERT_FALSE(scene.has_value()) << json;
  EXPECT_EQ(scene.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(scene.error().message.find(field), std::string::npos)
      << "message \"" << scene.error().message << "\" does not name " << field;
}

TEST(ParseScene, ReadsTheContractExample) {
  const core::Expected<core::Scene> scene = ParseScene(kContractExample);
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  ASSERT_EQ(scene->objects.size(), 6u);
  const core::SceneObject& cube = scene->objects[0];
  EXPECT_EQ(cube.id, "cube");
  EXPECT_EQ(cube.kind, core::ShapeKind::kBox);
  EXPECT_NEAR(cube.X_WO.translation().x(), 1.2, 1e-12);
  EXPECT_NEAR(core::CalcRpy(cube.X_WO.linear()).z(), 0.4, 1e-12);
  EXPECT_NEAR(cube.colour.y(), 0xaa / 255.0, 1e-12);
  EXPECT_DOUBLE_EQ(cube.mass, 0.1);
  EXPECT_TRUE(scene->objects[1].fixed);
  EXPECT_EQ(scene->objects[1].mass, 0);
  // Default mass: 500 kg/m³ × volume of the sphere.
  EXPECT_NEAR(scene->objects[2].mass, 500 * 4.0 / 3.0 * core::kPi * 0.03 * 0.03 * 0.03, 1e-12);
  EXPECT_EQ(scene->objects[5].kind, core::ShapeKind::kCompound);
  EXPECT_EQ(scene->objects[5].parts.size(), 3u);
}

TEST(ParseScene, RoundTripsThroughSceneToJson) {
  const core::Scene a = *ParseScene(kContractExample);
  const core::Expected<core::Scene> b = ParseScene(SceneToJson(a));
  ASSERT_TRUE(b.has_value()) << b.error().message;
  ASSERT_EQ(a.objects.size(), b->objects.size());
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    EXPECT_EQ(a.objects[i].id, b->objects[i].id);
    EXPECT_TRUE(a.objects[i].X_WO.isApprox(b->objects[i].X_WO, 1e-12));
    EXPECT_EQ(a.objects[i].mass, b->objects[i].mass);
    EXPECT_TRUE(a.objects[i].colour.isApprox(b->objects[i].colour, 1.0 / 255));  // 8-bit
  }
}

TEST(ParseScene, GivesMissingIdsUniqueNames) {
  const core::Expected<core::Scene> scene = ParseScene(
      R"({"objects": [{"shape": "sphere", "radius": 0.02, "position": [1, 0, 0.02]},
                      {"id": "sphere_0", "shape": "sphere", "radius": 0.02, "position": [2, 0, 0.02]}]})");
  ASSERT_TRUE(scene.has_value()) << scene.error().message;
  EXPECT_NE(scene->objects[0].id, scene->objects[1].id);
}

TEST(ParseScene, AcceptsObjectsRestingOnEachOther) {
  const core::Expected<core::Scene> scene = ParseScene(R"({"objects": [
      {"id": "table", "shape": "box", "size": [0.4, 0.3, 0.12], "position": [1, 0, 0.06], "fixed": true},
      {"id": "cube", "shape": "box", "size": [0.03, 0.03, 0.03], "position": [1, 0, 0.135]},
      {"id": "ball", "shape": "sphere", "radius": 0.02, "position": [1.1, 0, 0.14]}]})");
  EXPECT_TRUE(scene.has_value()) << scene.error().message;
}

TEST(ParseScene, RefusesMalformedJson) { ExpectInvalid("{\"objects\": [", "malformed"); }

TEST(ParseScene, RefusesUnknownShape) {
  ExpectInvalid(WithObject(R"({"shape": "torus", "position": [1, 0, 0]})"), "objects[0].shape");
}

TEST(ParseScene, RefusesNonPositiveSizes) {
  ExpectInvalid(
      WithObject(R"({"shape": "box", "size": [0.1, -0.1, 0.1], "position": [1, 0, 0.05]})"),
      "objects[0].size[1]");
  ExpectInvalid(WithObject(R"({"shape": "sphere", "radius": 0, "position": [1, 0, 0.05]})"),
                "objects[0].radius");
  ExpectInvalid(
      WithObject(
          R"({"shape": "cylinder", "radius": 0.02, "length": -1, "position": [1, 0, 0.05]})"),
      "objects[0].length");
  ExpectInvalid(
      WithObject(
          R"({"shape": "box", "size": [0.1, 0.1, 0.1], "position": [1, 0, 0.05], "mass": 0})"),
      "objects[0].mass");
}

TEST(ParseScene, RefusesNonFiniteAndNonNumericValues) {
  // JSON has no NaN/Inf; an overflowing literal is refused by the parser, naming the literal.
  ExpectInvalid(WithObject(R"({"shape": "sphere", "radius": 1e999, "position": [1, 0, 0.05]})"),
                "1e999");
  ExpectInvalid(WithObject(R"({"shape": "sphere", "radius": 0.02, "position": [1, "a", 0.05]})"),
                "objects[0].position[1]");
  ExpectInvalid(WithObject(R"({"shape": "sphere", "radius": 0.02, "position": [1, 0]})"),
                "objects[0].position");
}

TEST(ParseScene, RefusesBadColour) {
  ExpectInvalid(
      WithObject(
          R"({"shape": "sphere", "radius": 0.02, "position": [1, 0, 0.02], "colour": "green"})"),
      "objects[0].colour");
  ExpectInvalid(
      WithObject(
          R"({"shape": "sphere", "radius": 0.02, "position": [1, 0, 0.02], "colour": "#12345g"})"),
      "objects[0].colour");
  ExpectInvalid(R"({"floor": {"colour": "#fff"}})", "floor.colour");
}

TEST(ParseScene, RefusesUnknownKeys) {
  ExpectInvalid(
      WithObject(
          R"({"shape": "sphere", "radius": 0.02, "position": [1, 0, 0.02], "colour_": "#ffffff"})"),
      "objects[0].colour_");
  ExpectInvalid(
      WithObject(
          R"({"shape": "sphere", "radius": 0.02, "size": [1, 1, 1], "position": [1, 0, 0.02]})"),
      "objects[0].size");
  ExpectInvalid(R"({"robot": {"theta": 1}})", "robot.theta");
  ExpectInvalid(R"({"gravity": -9.81})", "scene.gravity");
}

TEST(ParseScene, RefusesOverlappingStartPoses) {
  ExpectInvalid(R"({"objects": [
      {"id": "a", "shape": "box", "size": [0.1, 0.1, 0.1], "position": [1, 0, 0.05]},
      {"id": "b", "shape": "sphere", "radius": 0.05, "position": [1.05, 0, 0.05]}]})",
                "\"b\"");
  ExpectInvalid(R"({"objects": [
      {"id": "a", "shape": "box", "size": [0.1, 0.1, 0.1], "position": [1, 0, 0.05], "rpy": [0, 0, 0.7]},
      {"id": "b", "shape": "box", "size": [0.1, 0.1, 0.1], "position": [1.09, 0, 0.05]}]})",
                "overlap");
}

// Walls that meet: a U of three fixed boxes whose ends overlap loads; a free box started inside
// one of them does not.
TEST(ParseScene, LetsFixedObjectsOverlapButNoFreeBodyStartInsideAnother) {
  const std::string u = R"({"id": "back", "shape": "box", "size": [0.1, 0.8, 0.3], "position": [1.5, 0, 0.15], "fixed": true},
      {"id": "left", "shape": "box", "size": [0.6, 0.1, 0.3], "position": [1.25, 0.4, 0.15], "fixed": true},
      {"id": "right", "shape": "box", "size": [0.6, 0.1, 0.3], "position": [1.25, -0.4, 0.15], "fixed": true})";
  const auto scene = ParseScene(R"({"objects": [)" + u + "]}");
  ASSERT_TRUE(scene) << scene.error().message;
  EXPECT_EQ(scene->objects.size(), 3u);
  ExpectInvalid(R"({"objects": [)" + u + R"(,
      {"id": "crate", "shape": "box", "size": [0.1, 0.1, 0.1], "position": [1.5, 0.3, 0.05]}]})",
                "\"crate\"");
}

TEST(ParseScene, RefusesRobotInsideAnObject) {
  ExpectInvalid(
      WithObject(
          R"({"id": "crate", "shape": "box", "size": [0.2, 0.2, 0.2], "position": [0.2, 0, 0.1]})"),
      "robot");
  ExpectInvalid(R"({"robot": {"x": 1, "y": 0, "yaw": 0}, "objects": [
      {"id": "ball", "shape": "sphere", "radius": 0.03, "position": [1.25, 0.1, 0.06]}]})",
                "robot");
}

TEST(ParseScene, RefusesObjectBelowTheFloor) {
  ExpectInvalid(WithObject(R"({"shape": "box", "size": [0.1, 0.1, 0.1], "position": [1, 0, 0.0]})"),
                "floor");
}

TEST(ParseScene, RefusesDuplicateIdsAndNestedCompounds) {
  ExpectInvalid(R"({"objects": [
      {"id": "a", "shape": "sphere", "radius": 0.02, "position": [1, 0, 0.02]},
      {"id": "a", "shape": "sphere", "radius": 0.02, "position": [2, 0, 0.02]}]})",
                "objects[1].id");
  ExpectInvalid(WithObject(R"({"shape": "compound", "position": [1, 0, 0], "parts": [
      {"shape": "compound", "position": [0, 0, 0]}]})"),
                "objects[0].parts[0].shape");
  ExpectInvalid(WithObject(R"({"shape": "compound", "position": [1, 0, 0], "parts": []})"),
                "objects[0].parts");
}

TEST(ParseScene, RefusesOutOfRangeLightingAndGripper) {
  ExpectInvalid(R"({"lighting": {"ambient": 1.5}})", "lighting.ambient");
  ExpectInvalid(R"({"lighting": {"sun": {"direction": [0, 0, 0]}}})", "lighting.sun.direction");
  ExpectInvalid(R"({"robot": {"gripper_offset": -0.01}})", "robot.gripper_offset");
}

TEST(LoadSceneFile, ReturnsNotFoundForAMissingFile) {
  const core::Expected<core::Scene> scene = LoadSceneFile("/nonexistent/scene.json");
  ASSERT_FALSE(scene.has_value());
  EXPECT_EQ(scene.error().code, ErrorCode::kNotFound);
}

TEST(MakeDemoScene, MatchesTheShippedFileAndHasTheTaskObjects) {
  const core::Expected<core::Scene> file = LoadSceneFile(DemoScenePath());
  ASSERT_TRUE(file.has_value()) << file.error().message;
  const core::Scene demo = MakeDemoScene();
  EXPECT_EQ(SceneToJson(*file), SceneToJson(demo));
  bool green_cube = false, blue_fixed = false;
  for (const core::SceneObject& o : demo.objects) {
    if (o.kind == core::ShapeKind::kBox && !o.fixed && o.colour.y() > 0.5 && o.colour.x() < 0.3 &&
        std::abs(o.parts[0].size.x() - 0.03) < 1e-9) {
      green_cube = true;
      EXPECT_NEAR(o.X_WO.translation().head<2>().norm(), 1.0, 0.2);  // about 1 m ahead
    }
    if (o.fixed && o.colour.z() > 0.6 && o.colour.x() < 0.3) blue_fixed = true;
  }
  EXPECT_TRUE(green_cube);
  EXPECT_TRUE(blue_fixed);
}

}  // namespace
}  // namespace youbot::hw
