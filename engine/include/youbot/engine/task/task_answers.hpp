#pragma once
// The answers to the task machine's perception and planning requests (PerceptionRequest): one
// camera frame → a sighting; the views merged, grasps synthesised and selected (seed ch. 5); the
// model tracked by ICP (seed 6.3); the placing pose (seed 6.4) and the whole-body place motion;
// the placement seen. Pure: the caller supplies the camera frames and decides where and when an
// answer is computed (the server: on a worker thread, delivered on a later cycle).
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "youbot/core/error.hpp"
#include "youbot/core/types.hpp"
#include "youbot/engine/task/task_machine.hpp"
#include "youbot/perception/cloud/colour_filter.hpp"
#include "youbot/perception/cloud/point_cloud.hpp"
#include "youbot/perception/grasp/grasp_generation.hpp"
#include "youbot/perception/grasp/grasp_selection.hpp"
#include "youbot/perception/place/place_planner.hpp"

namespace youbot::engine {

/// Tuning of the answers (the machine's own constants are TaskConfig).
struct AnswerConfig {
  int camera_stride = 1;            ///< pixels used per look (every stride-th in u and v)
  double obstacle_radius = 1.0;     ///< obstacle points farther than this from the object are
                                    ///< ignored by grasp selection [m]
  double roof_radius = 0.45;         ///< structure this near the object (xy) and higher than
  double roof_min_height = 0.17;     ///< this (and 2 cm above the object) may hold a roof [m]
  double obstacle_noise_radius = 0.03;  ///< … and those with fewer than obstacle_noise_neighbours
  int obstacle_noise_neighbours = 3;    ///< others this close (depth noise) [m]
  double own_body_radius = 0.5;     ///< obstacle points this close to the capturing base centre
                                    ///< are the robot itself [m]
  int min_target_points = 20;       ///< a look sees its colour with at least this many pixels
  int other_min_points = 8;         ///< … the other colour (obstacle points, coarser) with this many
  double obstacle_min_height = 0.03;  ///< a look's obstacle points for the navigator: above the
  double obstacle_max_height = 0.6;   ///< floor's noise, below what the base passes under [m]
  bool align_rho4 = true;           ///< ρ4 aligned with the grasp and the place (seed 3.15); false
                                    ///< keeps the base's heading (seed 7.3's baseline)
  double place_band = 0.12;         ///< placing uses the surface points within this (or the
                                    ///< object's diagonal + 4 cm when longer) of the nearest one
                                    ///< (what the arm reaches from the near side) [m]
  double chassis_clearance = 0.025; ///< place base pose: chassis this far off the support [m]
  double merge_search = 0.05;       ///< step 3: odometry drift searched for between views [m]
  int grasp_candidates = 12;        ///< best-ranked grasps listed in the findings
};

/// What grasp synthesis gives: the admissible candidates and the feasible ones, best first (or
/// why none is).
struct GraspSynthesis {
  std::vector<perception::GraspCandidate> admissible;
  core::Expected<std::vector<perception::ScoredGrasp>> ranked =
      core::MakeError(core::ErrorCode::kNoGraspFound, "not synthesised");
  std::string note;  ///< how they were found, when not the usual way (for the task's events)
};

/// Whether the arm can let go of an object grasped with the TCP at X_WE (W), the object's lowest
/// point `bottom` high, on a surface whose top is `top` high [m], from some stand of the base
/// near X_WB: the tool at the same angle to the object as at the grasp (what stood stays
/// standing), the object's bottom just above the top, and the retreat after the release
/// (straight up, or back along a side grasp's approach, as step 12 makes it) reached in full
/// by the arm alone. A grasp from above reaches a high table's top only with a short object.
bool CanReleaseAt(const TaskConfig& task, const core::Pose2d& X_WB, const Eigen::Isometry3d& X_WE,
                  double bottom, double top);

/// What is above a grasp (a bench's board, a shelf's upper board), from the obstacle points.
struct GraspClearance {
  /// How far the gripper rises from the grasp before it meets an obstacle point above it [m].
  double headroom = std::numeric_limits<double>::infinity();
  /// How far the TCP backs out along `out` before nothing is above the gripper's way out; 0:
  /// nothing is overhead [m].
  double withdraw = 0;
  Eigen::Vector2d out = Eigen::Vector2d::Zero();  ///< unit, horizontal, from the object towards
                                                  ///< the base (back along the approach)
};

/// The clearance of a grasp with the TCP at X_WE and the base at X_WB (W), among `obstacles`
/// (3×N, W): the points over a corridor `corridor_half_width` wide running from the gripper
/// back along the approach's horizontal (towards the base for a vertical one) for `reach` [m],
/// higher than the gripper's own band (up to `band` above the TCP) and than `min_height` (what
/// stands about on the floor, a ball's top seen over its hidden underside) and with nothing in
/// that band under them (a board, not a wall) are overhead. withdraw takes the TCP `margin` past
/// the last of them.
GraspClearance CalcGraspClearance(const Eigen::Matrix3Xd& obstacles, const Eigen::Isometry3d& X_WE,
                                  const core::Pose2d& X_WB, double corridor_half_width = 0.07,
                                  double reach = 0.6, double band = 0.035, double margin = 0.07,
                                  double min_height = 0.17);

/// A roof hypothesised over an object from structure the views cut off (3×N points, W): when
/// obstacle points beside the object at p_WO that were seen up to the limit of a view
/// (TaskAnswers: AnswerConfig::roof_radius, roof_min_height) stand round it — on sides more
/// than 120° apart as seen from the object — a board may span them above what any view saw (a
/// bench's board, a shelf's upper board: the camera, 0.5 m high and pitched down, sees nothing
/// higher than 0.5 m − 0.22 m per metre ahead, and nothing nearer than 0.5 m). The roof fills
/// their extent (along their principal axes, grown by 2 cm) on a `spacing` grid at the height
/// of the highest of them (the lowest a board over them can be), and no lower than
/// `object_top` + 4 cm. Empty when they do not stand round it.
Eigen::Matrix3Xd HypothesiseRoof(const std::vector<Eigen::Vector3d>& cut_off,
                                 const Eigen::Vector3d& p_WO, double object_top,
                                 double spacing = 0.02);

/// A grasp synthesis algorithm: the object's oriented model and the obstacles around it → grasps.
/// The default is the seed's (SeedGraspSynthesiser); another algorithm is one class.
class GraspSynthesiser {
 public:
  virtual ~GraspSynthesiser() = default;
  /// @param model     the merged, pre-processed object model (W)
  /// @param obstacles obstacle points around the object (W)
  /// @param state     the robot when asked (its base pose and arm joints)
  virtual GraspSynthesis Synthesise(const perception::OrientedCloud& model,
                                    const Eigen::Matrix3Xd& obstacles,
                                    const TaskState& state) const = 0;
};

/// Seed ch. 5: both generation algorithms (5.2, 5.3), then selection by reachability and score
/// (5.4), for the task's gripper (TaskConfig: its range; the empty margin is what step 6 calls held).
class SeedGraspSynthesiser : public GraspSynthesiser {
 public:
  SeedGraspSynthesiser(const TaskConfig& task, bool align_rho4);
  GraspSynthesis Synthesise(const perception::OrientedCloud& model, const Eigen::Matrix3Xd& obstacles,
                            const TaskState& state) const override;

 private:
  ArmModel arm_;
  perception::GenerationParams generation_;
  bool align_rho4_;
};

/// One camera frame with its pose X_WC (as the robot knows it: through odometry).
using FrameSource = std::function<core::Expected<core::RgbdFrame>()>;

/// A grasp listed in the findings; `score` only for a feasible one.
struct ListedGrasp {
  perception::GraspCandidate grasp;
  std::optional<double> score;
};

/// The grasp chosen in step 3.
struct ChosenGrasp {
  perception::GraspCandidate grasp;
  double score = 0;
  core::Pose2d base;  ///< the base pose it is executed from
  double rho2 = 0;
};

/// The placing pose of step 10 (seed 6.4).
struct PlacingFound {
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();  ///< the object at release
  Eigen::Isometry3d X_WE = Eigen::Isometry3d::Identity();  ///< the TCP at release
  double surface_height = 0, clearance = 0;
  bool concave = false;
};

/// What the look after the release saw of the object.
struct PlacementSeen {
  int points = 0;
  double highest = 0;  ///< its highest point [m]
  double offset = 0;   ///< its centroid's distance (x, y) from the placing pose [m]
  bool on_surface = false;
};

enum class PlaceApproach { kVertical, kHorizontal, kTilted };
std::string_view to_string(PlaceApproach approach);

/// What the answers found over a task (the task object's result fields); each set once its
/// request was answered.
struct TaskFindings {
  std::optional<int> admissible_grasps, feasible_grasps;
  std::optional<std::vector<ListedGrasp>> grasp_candidates;  ///< best feasible, else admissible
  std::optional<ChosenGrasp> chosen_grasp;
  std::optional<PlacingFound> placing_pose;
  bool placement_looked = false;               ///< the placement check ran
  std::optional<PlacementSeen> placement_seen;  ///< what it saw (none: too few points)
  std::optional<PlaceApproach> place_approach;
  std::optional<double> place_tilt;       ///< [rad]
  std::optional<core::Pose2d> place_base;
};

/// The answers over one task: keeps the views, the merged model, the obstacles and the placing
/// between requests. Not thread-safe: one request at a time.
class TaskAnswers {
 public:
  /// @param synthesiser the grasp algorithm (null: SeedGraspSynthesiser)
  TaskAnswers(const TaskConfig& task, AnswerConfig config, perception::ColourFilter object_filter,
              perception::ColourFilter release_filter,
              std::shared_ptr<const GraspSynthesiser> synthesiser = nullptr);

  /// Answers `request` for the robot in `state` (the machine's state when it asked), reading
  /// frames from `camera`: the event to hand to Transition, nullopt for kNone.
  std::optional<TaskEvent> Answer(const TaskState& state, PerceptionRequest request,
                                  const FrameSource& camera);

  const TaskFindings& findings() const { return findings_; }
  /// The obstacle cloud of grasp selection (W).
  const Eigen::Matrix3Xd& obstacles() const { return obstacles_; }
  /// Step 3's obstacle points beside the object seen up to the limit of a view (W).
  const std::vector<Eigen::Vector3d>& cut_off() const { return cut_off_; }
  /// The merged object model (W), as tracked.
  const perception::PointCloud& object_model() const { return object_model_; }

 private:
  struct Look;
  Look LookAt(const perception::ColourFilter& filter, const FrameSource& camera) const;
  TargetSighted Sighting(const TaskState& s, const Look& look,
                         const perception::ColourFilter* other = nullptr) const;
  Eigen::Matrix3Xd Around(const TaskState& s, const perception::PointCloud& cloud,
                          const Eigen::Vector3d& p_WO, double radius, double z_min) const;
  TaskEvent AddObjectView(const TaskState& s, const FrameSource& camera);
  TaskEvent SynthesiseGrasps(const TaskState& s);
  std::optional<std::pair<double, bool>> RememberedSurfaceTop(const TaskState& s) const;
  std::string PreferReleasable(const TaskState& s, GraspSynthesis* synthesis) const;
  TaskEvent TrackObject(const FrameSource& camera);
  TaskEvent SolvePlacing(const TaskState& s);
  TaskEvent SolveSetDown(const TaskState& s, const Eigen::Matrix3Xd& object, PlacingSolved e);
  PlacingSolved Placed(PlacingSolved e, const perception::PlacingPose& placing, const Eigen::Matrix3Xd& object);
  TaskEvent PlanPlace(const TaskState& s);
  TaskEvent VerifyPlacement(const TaskState& s, const FrameSource& camera);

  TaskConfig task_;
  AnswerConfig config_;
  perception::ColourFilter object_filter_, release_filter_;
  std::shared_ptr<const GraspSynthesiser> synthesiser_;
  std::vector<perception::PointCloud> object_views_, surface_views_;
  perception::PointCloud object_model_;
  Eigen::Matrix3Xd obstacles_ = Eigen::Matrix3Xd(3, 0);
  // Step 3's obstacle points beside the object seen up to the limit of a view (structure that
  // may go on above what was seen), and the object's top in those views [m].
  std::vector<Eigen::Vector3d> cut_off_;
  Eigen::Matrix3Xd denoised_ = Eigen::Matrix3Xd(3, 0);  // obstacles_ without lone points
  double object_top_ = 0;
  Eigen::Matrix3Xd support_ = Eigen::Matrix3Xd(3, 0);
  // Step 9's other points round the release surface (W), and, while the object is set down on
  // the floor, what the chassis keeps out of besides that spot of floor: the surface and those.
  Eigen::Matrix2Xd surface_obstacles_ = Eigen::Matrix2Xd(2, 0);
  Eigen::Matrix2Xd setdown_keepout_ = Eigen::Matrix2Xd(2, 0);
  std::optional<perception::PlacingPose> placing_;  // step 10's, with the object it placed
  Eigen::Matrix3Xd placed_object_ = Eigen::Matrix3Xd(3, 0);
  double object_height_ = 0;     ///< the merged model's height as it stood [m] …
  bool object_upright_ = false;  ///< … taller than 1.15 × its width: kept upright
  bool stood_upright_ = false;   ///< some model of this task's object was upright …
  double stood_height_ = 0;      ///< … the first such model's height: how it stood [m] …
  double stood_width_ = 0;       ///< … and its widest horizontal extent [m]
  TaskFindings findings_;
};

}  // namespace youbot::engine
