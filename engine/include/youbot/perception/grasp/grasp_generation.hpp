#pragma once
#include <vector>

#include <Eigen/Core>

#include "youbot/perception/cloud/point_cloud.hpp"
#include "youbot/perception/cloud/point_index.hpp"
#include "youbot/perception/grasp/gripper.hpp"

namespace youbot::perception {

enum class GraspAlgorithm {
  kApproximated,  ///< seed 5.4.1: CheckLocalPlane (5.10) around contacts and palm
  kExact,         ///< seed 5.4.2: CheckCuboid (5.11) on the three gripper cuboids
};

/// One admissible grasp G = ⟨p_G, s_G, a_G, l1⟩ (5.8), in W.
struct GraspCandidate {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< p_G, the TCP between the pads [m]
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();  ///< a_G, unit, gripper → object
  Eigen::Vector3d closing = Eigen::Vector3d::UnitY();    ///< s_G, unit, finger sliding axis
  double opening = 0;    ///< l1 [m]
  int phase = 1;         ///< 1: fingers on the normal, 2: palm on the normal
  int point = 0;         ///< index of the generating point p_i
  bool vertical = false; ///< a_G = (0, 0, −1) exactly (snapped), see GenerationParams
};

/// Tuning of grasp generation (seed 5.4).
struct GenerationParams {
  GraspAlgorithm algorithm = GraspAlgorithm::kApproximated;
  GripperParams gripper;
  int approach_samples = 16;   ///< phase I: approach directions a ⊥ s_g over 360°
  int sliding_samples = 8;     ///< phase II: sliding directions s ⊥ a_g over 180°
  /// Phase II: depths of the surface point under the palm, as z_G of p_i (from the palm's
  /// front face, finger_root(), to near the tips) — fractions of the finger length.
  std::vector<double> palm_depths = {0.1, 0.5, 0.8};
  double plane_tolerance = 0.003;   ///< CheckLocalPlane accepts points this far in front [m]
                                    ///< (sensor noise on a face)
  double contact_clearance = 0.004; ///< phase I: the pad stands this far off p_i, so the
                                    ///< opening exceeds the object by about twice this [m]
  double approach_clearance = 0.05; ///< fingers swept back this far must be free [m]
  /// Contact test (both algorithms): each pad must face object points within contact_depth of
  /// its face whose mean normal is within friction_angle of the pad's normal, i.e. the fingers
  /// close on two roughly antipodal faces (no pinching across an edge) [m], [rad].
  double contact_depth = 0.008;
  /// Squeeze test (both algorithms): the two faces under the pads (each the mean y_G of the
  /// contact test's points facing that pad) must be at least L_min + min_squeeze apart: a part
  /// thinner than the fully closed gripper, or hardly thicker, is not held (the task calls a
  /// grasp that closes to within its empty margin of L_min empty; the runner passes that) [m].
  double min_squeeze = 0.004;
  /// A finger is blocked by this many object points in its regions (the pad's CheckLocalPlane
  /// sphere, its cuboid swept back); 1: any point, as the seed. More tolerates stray points
  /// (depth noise, mixed pixels at a silhouette) a few mm outside a face.
  int finger_min_points = 1;
  double friction_angle = 0.44;     ///< ≈ 25°, friction coefficient ≈ 0.47
  double vertical_snap = 0.1745;    ///< approaches within this of straight down are snapped
                                    ///< to exactly vertical (W of 5.20 needs a_G ∥ z) [rad]
  bool use_spatial_index = true;    ///< false: linear scans (exhaustive reference)
};

/// CheckLocalPlane (5.10) with a tolerance: true when every point within d of p lies behind
/// the plane through p with normal n, i.e. (p_i − p)·n < tolerance.
bool CheckLocalPlane(const PointIndex& index, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                     double d, double tolerance);

/// CheckCuboid (5.11): true when no point lies inside the cuboid.
bool CheckCuboid(const PointIndex& index, const Cuboid& cuboid);

/// Every admissible grasp of both phases of the chosen algorithm. Besides the seed's tests,
/// both algorithms demand that the fingers' paths back along −a_G (approach_clearance) are free
/// of points (without it an object wider than the gripper seen from one side passes the local
/// tests with one finger inside the object) and the contact test of GenerationParams.
std::vector<GraspCandidate> GenerateGrasps(const OrientedCloud& cloud,
                                           const GenerationParams& params = {});

}  // namespace youbot::perception
