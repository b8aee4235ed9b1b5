// youbot-grasp end to end: a PCD written from rendered views, the program run as a user would.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>


#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "support/perception_scenes.hpp"

namespace youbot::perception {
namespace {

std::string Program() { return std::string(YOUBOT_BINARY_DIR) + "/bin/youbot-grasp"; }

// Every view's points as one XYZRGB cloud in W (ASCII PCD, no VIEWPOINT line).
std::string WriteScenePcd(const std::string& scene_name) {
  const core::Scene scene = test::LoadTestScene(scene_name);
  const Eigen::Vector3d p_WO = test::FindObject(scene, "target").X_WO.translation();
  hw::RaycastCamera camera(scene);
  std::vector<std::string> lines;
  for (const core::Pose2d& pose : test::ViewPoses(scene, p_WO, 4)) {
    const core::RgbdFrame f = camera.Render(hw::CalcCameraPose(pose));
    const auto& K = f.intrinsics;
    for (int v = 0; v < K.height; ++v) {
      for (int u = 0; u < K.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * K.width + u;
        const double z = f.depth[i];
        if (z <= 0) continue;
        const Eigen::Vector3d p = f.X_WC * Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
        const std::uint32_t rgb = (std::uint32_t{f.rgb[3 * i]} << 16) |
                                  (std::uint32_t{f.rgb[3 * i + 1]} << 8) | f.rgb[3 * i + 2];
        float packed;
        std::memcpy(&packed, &rgb, sizeof packed);
        char buf[128];
        std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f %.9g", p.x(), p.y(), p.z(), packed);
        lines.emplace_back(buf);
      }
    }
  }
  // Per process: ctest runs this file's tests in parallel, each as its own process.
  const std::string path =
      testing::TempDir() + scene_name + "-" + std::to_string(::getpid()) + ".pcd";
  std::ofstream out(path);
  out << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
      << "WIDTH " << lines.size() << "\nHEIGHT 1\nPOINTS " << lines.size() << "\nDATA ascii\n";
  for (const auto& l : lines) out << l << "\n";
  return path;
}

int RunProgram(const std::string& args, std::string* stdout_text) {
  const std::string out_path =
      testing::TempDir() + "youbot_grasp_out-" + std::to_string(::getpid()) + ".txt";
  const int status = std::system((Program() + " " + args + " > " + out_path + " 2>/dev/null").c_str());
  std::ifstream in(out_path);
  std::stringstream ss;
  ss << in.rdbuf();
  *stdout_text = ss.str();
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class YoubotGraspTest : public testing::Test {
 protected:
  void SetUp() override {
    if (!std::ifstream(Program()).good()) GTEST_SKIP() << "youbot-grasp not built";
  }
};

TEST_F(YoubotGraspTest, PrintsAdmissibleCountBestGraspAndStageTimesAsJson) {
  const std::string pcd = WriteScenePcd("grasp_small_cube");
  std::string out;
  ASSERT_EQ(RunProgram(pcd + " --colour green --json", &out), 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_GT(j.at("admissible").get<int>(), 0);
  EXPECT_EQ(j.at("grasps").size(), j.at("admissible").get<std::size_t>());
  const auto& best = j.at("best");
  ASSERT_TRUE(best.is_object());
  EXPECT_EQ(best.at("position").size(), 3u);
  EXPECT_NEAR(best.at("approach")[2].get<double>(), -1.0, 1e-9);  // vertical on the floor
  EXPECT_GT(best.at("opening").get<double>(), 0.03);               // wider than the cube
  for (const char* stage : {"acquisition", "preprocessing", "generation", "selection"}) {
    EXPECT_GE(j.at("timings_ms").at(stage).get<double>(), 0.0) << stage;
  }
  // Text mode names the same things.
  ASSERT_EQ(RunProgram(pcd + " --colour green --algorithm exact", &out), 0);
  EXPECT_NE(out.find("admissible: "), std::string::npos);
  EXPECT_NE(out.find("best: position"), std::string::npos);
  EXPECT_NE(out.find("timings_ms"), std::string::npos);
}

TEST_F(YoubotGraspTest, ExitsThreeWithoutGraspAndTwoOnBadInput) {
  const std::string pcd = WriteScenePcd("grasp_too_wide");
  std::string out;
  EXPECT_EQ(RunProgram(pcd + " --colour green --json", &out), 3);
  EXPECT_EQ(nlohmann::json::parse(out).at("admissible").get<int>(), 0);
  EXPECT_EQ(RunProgram(pcd + " --colour green --gripper-offset 0.05 --json", &out), 0);  // wide mount
  EXPECT_EQ(RunProgram("/nonexistent.pcd", &out), 2);
  EXPECT_EQ(RunProgram(pcd + " --algorithm fancy", &out), 2);
  EXPECT_EQ(RunProgram(pcd + " --colour mauve", &out), 2);
}

}  // namespace
}  // namespace youbot::perception
