#pragma once
#include <Eigen/Geometry>

namespace youbot::perception {

/// The youBot parallel gripper as the seed's L1..L4 (fig. 5.5), in the grasp frame G: origin at
/// the grasp centre p_G (the TCP, between the finger pads), z_G = approach a_G (from the gripper
/// towards the object), y_G = sliding direction s_G, x_G = s_G × a_G (6.2).
/// Each finger is a cuboid L4 (along y) × L3 (along x) × L2 (along z) whose inner face is at
/// y = ±l1/2 and whose tip is `tip_ahead` ahead of p_G; the palm is a plate of thickness
/// `palm_thickness` behind the finger roots spanning both fingers.
struct GripperParams {
  double finger_offset = 0.02;   ///< finger mounting: smallest opening L_min [m]
  double stroke = 0.023;         ///< L1 − L_min [m] (two fingers × 11.5 mm)
  double opening_step = 0.002;   ///< L_step of the opening loop [m]
  double finger_length = 0.045;  ///< L2 [m]
  double finger_width = 0.019;   ///< L3 [m]
  double finger_thickness = 0.014;  ///< L4 [m]
  double tip_ahead = 0.0305;     ///< fingertips ahead of the TCP (0.2175 − 0.187) [m]
  double palm_thickness = 0.014; ///< [m]
  double palm_width = 0.06;      ///< palm extent along x_G [m]

  double min_opening() const { return finger_offset; }               ///< L_min [m]
  double max_opening() const { return finger_offset + stroke; }      ///< L1 [m]
  /// z_G of the finger pads' centre line (L2/2 behind the tips) [m].
  double pad_centre() const { return tip_ahead - 0.5 * finger_length; }
  /// z_G of the finger roots = the palm's front face [m].
  double finger_root() const { return tip_ahead - finger_length; }
};

/// An oriented box: centre and axes X_WK in W, half extents along its own x, y, z [m] (the
/// seed's cuboid ⟨p_C, n1, d1, n2, d2, n3, d3⟩ with n_k = columns of R_WK).
struct Cuboid {
  Eigen::Isometry3d X_WK = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  /// True when p_W lies inside (strictly, by margin ≥ 0 inside every face).
  bool Contains(const Eigen::Vector3d& p_W, double margin = 0) const;
  /// Radius of the bounding sphere about the centre [m].
  double BoundingRadius() const { return half.norm(); }
};

/// Grasp frame X_WG of (6.2) from p_G, a_G and s_G (s is re-orthogonalised against a).
/// @pre a and s non-zero and not parallel
Eigen::Isometry3d MakeGraspFrame(const Eigen::Vector3d& p_G, const Eigen::Vector3d& a_G,
                                 const Eigen::Vector3d& s_G);

/// The three cuboids of the exact algorithm (fig. 5.8) for a grasp frame and opening l1:
/// [0] finger on +y (touching at y = +l1/2), [1] finger on −y, [2] palm.
/// `inner_clearance` shrinks the fingers' inner faces away from the contact plane [m].
struct GripperCuboids {
  Cuboid finger_pos, finger_neg, palm;
};
GripperCuboids MakeGripperCuboids(const GripperParams& gripper, const Eigen::Isometry3d& X_WG,
                                  double opening, double inner_clearance = 0);

/// A finger's cuboid swept back along −a_G by `length` [m] (its path from the pre-grasp pose).
Cuboid SweepBack(const Cuboid& finger, const Eigen::Vector3d& a_G, double length);

}  // namespace youbot::perception
