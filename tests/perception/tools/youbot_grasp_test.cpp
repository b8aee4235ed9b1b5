// youbot-grasp end to end: a PCD written from rendered views, the program run as a user would.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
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

// `bytes` as a file of its own (per process, as above).
std::string WriteBytes(const std::string& name, const std::string& bytes) {
  const std::string path = testing::TempDir() + name + "-" + std::to_string(::getpid()) + ".pcd";
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// A binary XYZRGB PCD of the faces of a 3 cm cube 1 m ahead (colour 0xRRGGBB), as the server's
// GET /api/v1/camera/cloud.pcd writes it (TYPE F F F U).
std::string CubePcd(std::uint32_t colour) {
  std::string data;
  int n = 0;
  for (int face = 0; face < 6; ++face) {
    for (int a = 0; a <= 15; ++a) {
      for (int b = 0; b <= 15; ++b) {
        float p[3];
        const int axis = face / 2;
        p[axis] = face % 2 ? 0.015f : -0.015f;
        p[(axis + 1) % 3] = -0.015f + 0.002f * a;
        p[(axis + 2) % 3] = -0.015f + 0.002f * b;
        p[0] += 1.0f;
        p[2] += 0.015f;
        data.append(reinterpret_cast<const char*>(p), sizeof p);
        data.append(reinterpret_cast<const char*>(&colour), 4);
        ++n;
      }
    }
  }
  return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\n"
         "COUNT 1 1 1 1\nWIDTH " + std::to_string(n) + "\nHEIGHT 1\nPOINTS " +
         std::to_string(n) + "\nDATA binary\n" + data;
}

// Bad input with --json: exit 2 and one {"error":{"code","message","details"}} object on stdout.
void ExpectJsonError(const std::string& pcd, const std::string& what,
                     const std::string& condition = "") {
  std::string out;
  EXPECT_EQ(RunProgram(pcd + " --json", &out), 2) << what << "\n" << out;
  nlohmann::json j;
  ASSERT_NO_THROW(j = nlohmann::json::parse(out)) << what << ": stdout is not JSON: " << out;
  ASSERT_TRUE(j.contains("error")) << what << ": " << out;
  const nlohmann::json& e = j.at("error");
  EXPECT_TRUE(e.at("code").is_string()) << what;
  EXPECT_FALSE(e.at("message").get<std::string>().empty()) << what;
  EXPECT_TRUE(e.at("details").is_object()) << what;
  if (!condition.empty()) EXPECT_EQ(e.at("details").value("condition", ""), condition) << what;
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

// PCL 1.13's reader, which the tool used, crashed (SIGSEGV) on these two.
TEST_F(YoubotGraspTest, RefusesAnEmptyFileWithExitTwoAndAJsonError) {
  const std::string pcd = WriteBytes("empty", "");
  ExpectJsonError(pcd, "empty file", "pcd_header");
  std::string out;
  EXPECT_EQ(RunProgram(pcd, &out), 2);  // without --json too
}

TEST_F(YoubotGraspTest, RefusesRandomBytesWithExitTwo) {
  for (unsigned seed = 42; seed < 50; ++seed) {
    std::mt19937 rng(seed);
    std::string bytes(std::uniform_int_distribution<int>(1, 4096)(rng), '\0');
    for (char& c : bytes) c = static_cast<char>(rng());
    // Odd seeds: the random bytes follow a plausible start of a header.
    if (seed % 2) bytes = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n" + bytes;
    ExpectJsonError(WriteBytes("random-" + std::to_string(seed), bytes),
                    "random bytes, seed " + std::to_string(seed));
  }
}

// PCL said "cannot read" with the usage text, but no JSON on stdout.
TEST_F(YoubotGraspTest, RefusesATruncatedBinaryPcd) {
  const std::string whole = CubePcd(0x22aa44);
  std::string out;
  const int whole_exit = RunProgram(WriteBytes("cube-whole", whole) + " --json", &out);
  EXPECT_TRUE(whole_exit == 0 || whole_exit == 3) << whole_exit << " " << out;  // it is valid
  const std::size_t header = whole.find("DATA binary\n") + 12;
  for (const std::size_t size : {header, header + 5, header + (whole.size() - header) / 2,
                                 whole.size() - 1}) {
    ExpectJsonError(WriteBytes("cube-truncated", whole.substr(0, size)),
                    "truncated to " + std::to_string(size) + " bytes", "pcd_data");
  }
}

// PCL tried to allocate for 4e9 points (std::bad_alloc → abort).
TEST_F(YoubotGraspTest, RefusesAnAbsurdPointCount) {
  const std::string head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  ExpectJsonError(WriteBytes("absurd", head + "WIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\n"
                                              "DATA ascii\n0 0 0\n"),
                  "POINTS 4e9", "pcd_limits");
  ExpectJsonError(WriteBytes("absurd", head + "WIDTH 4294967296\nHEIGHT 4294967296\nPOINTS 0\n"
                                              "DATA binary\n"),
                  "WIDTH × HEIGHT = 2^64", "pcd_limits");
  ExpectJsonError(WriteBytes("absurd", head + "WIDTH 3\nHEIGHT 1\nPOINTS 3000000\nDATA binary\n"),
                  "POINTS != WIDTH × HEIGHT", "pcd_header");
}

// It exited 2 with the usage text ("target cloud: only 0 object points left").
TEST_F(YoubotGraspTest, ExitsThreeWithItsJsonWhenNoPointHasTheColour) {
  const std::string grey = WriteBytes("grey-cube", CubePcd(0x808080));
  std::string out;
  ASSERT_EQ(RunProgram(grey + " --colour green --json", &out), 3) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("admissible").get<int>(), 0);
  EXPECT_TRUE(j.at("best").is_null());
  EXPECT_TRUE(j.at("grasps").is_array());
  EXPECT_TRUE(j.at("grasps").empty());
  for (const char* stage : {"acquisition", "preprocessing", "generation", "selection"}) {
    EXPECT_GE(j.at("timings_ms").at(stage).get<double>(), 0.0) << stage;
  }
  EXPECT_EQ(RunProgram(grey + " --colour green", &out), 3) << out;  // text mode too
  EXPECT_NE(out.find("admissible: 0"), std::string::npos) << out;
}

}  // namespace
}  // namespace youbot::perception
