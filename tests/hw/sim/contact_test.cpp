// Objects dropped on the floor and on tables come to rest on them, not through them.
#include <gtest/gtest.h>

#include <string>

#include "support/sim_helpers.hpp"
#include "youbot/hw/sim_backend.hpp"

namespace youbot::hw {
namespace {

struct DropCase {
  std::string name;
  std::string object_json;  // dropped from 5 cm above its resting height
  double rest_z;            // expected resting height of its centre on the table [m]
};
void PrintTo(const DropCase& c, std::ostream* os) { *os << c.name; }

class DropOnTableTest : public ::testing::TestWithParam<DropCase> {};

// Table top at z = 0.12; the object starts 5 cm above its resting pose.
TEST_P(DropOnTableTest, ComesToRestOnTheTable) {
  const DropCase& c = GetParam();
  const core::Scene scene = test::SceneFromJson(
      R"({"robot": {"x": -1}, "objects": [
          {"id": "table", "shape": "box", "size": [0.4, 0.4, 0.12], "position": [1, 0, 0.06],
           "fixed": true},
          )" +
      c.object_json + "]}");
  SimBackend sim(test::FastSimConfig(scene));
  test::SpinFor(&sim, 2.0);
  const Eigen::Isometry3d X_WO = test::ObjectPose(sim, "obj");
  EXPECT_NEAR(X_WO.translation().z(), c.rest_z, 0.003) << c.name << " fell through or bounced";
  EXPECT_NEAR(X_WO.translation().x(), 1.0, 0.02) << c.name;
  EXPECT_NEAR(X_WO.translation().y(), 0.0, 0.02) << c.name;
  // At rest: still after another second.
  test::SpinFor(&sim, 1.0);
  EXPECT_LT((test::ObjectPose(sim, "obj").translation() - X_WO.translation()).norm(), 1e-3)
      << c.name;
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, DropOnTableTest,
    ::testing::Values(DropCase{"box", R"({"id": "obj", "shape": "box", "size": [0.05, 0.05, 0.05],
                           "position": [1, 0, 0.195], "rpy": [0, 0, 0.3]})",
                               0.145},
                      DropCase{"sphere", R"({"id": "obj", "shape": "sphere", "radius": 0.03,
                              "position": [1, 0, 0.2]})",
                               0.15},
                      DropCase{"cylinder", R"({"id": "obj", "shape": "cylinder", "radius": 0.025,
                                "length": 0.08, "position": [1, 0, 0.21]})",
                               0.16},
                      DropCase{"prism",
                               R"({"id": "obj", "shape": "prism", "size": [0.06, 0.04, 0.05],
                             "position": [1, 0, 0.195]})",
                               0.145}),
    [](const ::testing::TestParamInfo<DropCase>& info) { return info.param.name; });

TEST(SimBackendContact, DemoSceneObjectsStayWhereTheyAre) {
  SimBackend sim(test::FastSimConfig(MakeDemoScene()));
  const core::Scene before = sim.CurrentScene();
  test::SpinFor(&sim, 2.0);
  const core::Scene after = sim.CurrentScene();
  for (std::size_t i = 0; i < before.objects.size(); ++i) {
    EXPECT_LT((after.objects[i].X_WO.translation() - before.objects[i].X_WO.translation()).norm(),
              1e-3)
        << before.objects[i].id;
  }
  EXPECT_GT(sim.stats().locked_objects, 0) << "resting bodies should be locked";
}

// A ball dropped on a table's edge rolls off onto the floor and comes to rest there, as a real
// ball does: the contact resists rolling (a point contact alone would let it roll on for ever).
TEST(SimBackendContact, ABallKnockedOffATableEdgeRollsToRest) {
  const core::Scene scene = test::SceneFromJson(
      R"({"robot": {"x": -1}, "objects": [
          {"id": "table", "shape": "box", "size": [0.4, 0.4, 0.12], "position": [1, 0, 0.06],
           "fixed": true},
          {"id": "ball", "shape": "sphere", "radius": 0.02, "mass": 0.05,
           "position": [1.21, 0, 0.2]}]})");
  SimBackend sim(test::FastSimConfig(scene));
  test::SpinFor(&sim, 0.5);
  const Eigen::Vector3d early = test::ObjectPose(sim, "ball").translation();
  test::SpinFor(&sim, 14.5);  // it leaves the edge at 0.5 m/s and stops some 1.9 m on
  const Eigen::Vector3d p = test::ObjectPose(sim, "ball").translation();
  EXPECT_NEAR(p.z(), 0.02, 0.002) << "on the floor";
  EXPECT_GT(p.x(), 1.21) << "off the table's edge";
  EXPECT_GT((p - early).norm(), 0.05) << "it rolled";
  test::SpinFor(&sim, 1.0);
  EXPECT_LT((test::ObjectPose(sim, "ball").translation() - p).norm(), 1e-3) << "still rolling";
}

}  // namespace
}  // namespace youbot::hw
