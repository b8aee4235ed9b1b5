#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/scene.hpp"
#include "youbot/core/types.hpp"

namespace youbot::hw {

/// Pinhole intrinsics for a width × height image with the given full fields of view [rad];
/// principal point at the image centre ((width − 1)/2, (height − 1)/2), pixel centres at integer
/// coordinates (OpenCV convention).
core::CameraIntrinsics MakeCameraIntrinsics(int width, int height, double hfov, double vfov);

/// The simulated Xtion's default intrinsics: 320 × 240, 58° × 45°.
core::CameraIntrinsics MakeDefaultCameraIntrinsics();

/// Where the camera sits on the base (youbot-reference.md, "Gripper, base, sensors").
struct CameraMount {
  double height = 0.50;    ///< optical centre above the floor [m]
  double forward = 0.20;   ///< ahead of the base centre, on its centre line [m]
  double lateral = 0.0;    ///< to the left of the centre line [m]
  double pitch = 0.6108652381980153;  ///< downwards tilt of the optical axis [rad] (35°)
  double yaw = 0.0;        ///< optical axis turned to the left of the base x axis [rad]
};

/// Pose X_BC of the optical frame C (x right, y down, z forward) in base_footprint B.
Eigen::Isometry3d CalcCameraPose(const CameraMount& mount = {});

/// Pose X_WC of the optical frame in W for base pose X_WB.
Eigen::Isometry3d CalcCameraPose(const core::Pose2d& X_WB, const CameraMount& mount = {});

/// Xtion-like depth and colour errors. Depth is the z coordinate in C (not the ray length).
struct DepthNoiseModel {
  bool enabled = true;            ///< false: ideal depth and colour (no noise, no dropout)
  double sigma_coefficient = 1.6e-3;   ///< random depth error σ = k·z² [m⁻¹]
  double disparity_step_coefficient = 2.9e-3;  ///< depth quantisation step = c·z² [m⁻¹]
                                               ///< (1/8 px disparity, 7.5 cm baseline)
  double output_resolution = 1e-3;  ///< depth is reported in whole millimetres [m]
  double min_range = 0.5;           ///< nearer surfaces give no reading [m]
  double max_range = 3.5;           ///< farther surfaces give no reading [m]
  double edge_jump = 0.02;          ///< neighbour depth jump that marks an edge pixel [m]
                                    ///< (relative: jump > edge_jump·z)
  double edge_dropout_probability = 0.6;  ///< edge pixel without a reading
  double flying_pixel_probability = 0.15; ///< edge pixel with a depth between fore- and background
  double grazing_cos = 0.1;         ///< |cos(incidence)| below this gives no reading
  double random_dropout_probability = 0.002;  ///< any pixel without a reading
  double rgb_sigma = 1.5;           ///< colour noise, 0..255 scale
};

struct RaycastCameraConfig {
  core::CameraIntrinsics intrinsics = MakeDefaultCameraIntrinsics();
  DepthNoiseModel noise;
  std::uint64_t seed = 1;  ///< every random number derives from it (frame counter + pixel)
  bool draw_floor = true;  ///< the plane z = 0, in scene.floor_colour
};

/// A box drawn on top of the scene for one call only (robot links, the chassis). Not part of
/// the scene, so it never becomes a grasp target.
struct ExtraBox {
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();  ///< centre and axes in W
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          ///< full extents [m]
  Eigen::Vector3d colour = {0.9, 0.55, 0.1};               ///< linear RGB 0..1
};

/// What a ray hit. `object` indexes scene.objects; kFloor or kExtraBox otherwise.
struct RayHit {
  static constexpr int kFloor = -1;
  static constexpr int kExtraBox = -2;
  double distance = 0;                              ///< along the unit ray [m]
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();    ///< hit point [m]
  Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();   ///< outward unit surface normal
  int object = kFloor;
  int part = 0;     ///< index in the object's parts, or in the extra boxes
};

/// Pixel labels of a rendered frame (row-major, width × height): the object index of the
/// surface seen by each pixel, RayHit::kFloor, RayHit::kExtraBox, or kNothing (sky).
struct LabelImage {
  static constexpr int kNothing = -3;
  int width = 0;
  int height = 0;
  std::vector<int> labels;
};

/// Ray-cast RGB-D camera over a core::Scene: boxes, spheres, cylinders, prisms and compounds,
/// plus the floor. Lambert shading with the scene's ambient + sun (no shadows). Culling: each
/// part has a bounding sphere, projected to a screen rectangle and binned into 16 × 16 pixel
/// tiles, so a pixel only tests the parts whose bounds cover its tile.
///
/// Not thread-safe (the frame counter and the cached bounds change); one instance per thread.
class RaycastCamera {
 public:
  explicit RaycastCamera(core::Scene scene, RaycastCameraConfig config = {});

  const core::Scene& scene() const { return scene_; }
  const RaycastCameraConfig& config() const { return config_; }
  void set_config(const RaycastCameraConfig& config) { config_ = config; }

  /// Replaces the whole scene (the object indices change with it).
  void SetScene(core::Scene scene);

  /// Moves object `index` of the scene to pose X_WO (the sim calls this every frame).
  /// @pre index < scene().objects.size()
  void SetObjectPose(std::size_t index, const Eigen::Isometry3d& X_WO);

  /// Moves the object with this id. @returns kNotFound for an unknown id.
  core::Expected<void> SetObjectPose(const std::string& id, const Eigen::Isometry3d& X_WO);

  /// Renders what the camera at X_WC (optical frame in W) sees. With noise enabled every call
  /// draws fresh noise (frame counter), reproducible from config().seed.
  /// @param extra boxes drawn for this call only (robot links)
  /// @param labels if not null, receives the ground-truth label of every pixel (before dropout)
  core::RgbdFrame Render(const Eigen::Isometry3d& X_WC, double time = 0,
                         const std::vector<ExtraBox>& extra = {}, LabelImage* labels = nullptr);

  /// The first surface along the ray p_W + t·u_W, 0 < t ≤ max_range (no noise).
  /// @param u_W direction, normalised internally; @pre non-zero
  std::optional<RayHit> CastRay(const Eigen::Vector3d& p_W, const Eigen::Vector3d& u_W,
                                double max_range, const std::vector<ExtraBox>& extra = {},
                                bool hit_floor = true) const;

  /// Number of frames rendered so far (the noise stream's position).
  std::uint64_t frame_count() const { return frame_count_; }
  void set_frame_count(std::uint64_t n) { frame_count_ = n; }

  /// One shape part posed in W with its bounding sphere (internal, exposed for tests).
  struct Primitive {
    core::ShapeKind kind = core::ShapeKind::kBox;  ///< never kCompound
    Eigen::Matrix3d R_SW = Eigen::Matrix3d::Identity();  ///< W → shape frame
    Eigen::Vector3d p_WS = Eigen::Vector3d::Zero();      ///< shape centre in W [m]
    Eigen::Vector3d half = Eigen::Vector3d::Zero();      ///< box/prism half extents [m]
    double radius = 0;                                    ///< sphere/cylinder [m]
    double half_length = 0;                               ///< cylinder [m]
    double bound_radius = 0;                              ///< bounding sphere about p_WS [m]
    Eigen::Vector3d colour = Eigen::Vector3d::Constant(0.5);
    int object = 0;
    int part = 0;
  };

  /// Ray–primitive intersection in (0, t_max]: distance and outward normal in W.
  static bool Intersect(const Primitive& primitive, const Eigen::Vector3d& p_W,
                        const Eigen::Vector3d& u_W, double t_max, double* t,
                        Eigen::Vector3d* n_W);

 private:
  void RebuildPrimitives();
  void UpdateObject(std::size_t index);

  core::Scene scene_;
  RaycastCameraConfig config_;
  std::vector<Primitive> primitives_;           // all parts of all objects, in W
  std::vector<std::size_t> object_first_;       // first primitive of each object
  std::uint64_t frame_count_ = 0;
  struct Scratch {  // per-frame buffers, kept to avoid re-allocating them every frame
    std::vector<std::vector<int>> tile_prims;
    std::vector<double> z, cos_incidence;
    std::vector<int> label;
    std::vector<Eigen::Vector3d> colour;
  } scratch_;
};

/// One-shot helper: renders `scene` from X_WC with a fresh camera.
core::RgbdFrame RenderScene(const core::Scene& scene, const Eigen::Isometry3d& X_WC,
                            const RaycastCameraConfig& config = {}, LabelImage* labels = nullptr);

}  // namespace youbot::hw
