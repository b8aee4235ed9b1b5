// The youBot drawn from its joint states and base pose: the URDF joint chain of
// ../shared/docs/youbot-reference.md (driver convention q_u, radians), simple shapes for the links.
import * as THREE from 'three';

const DEG = Math.PI / 180;

// Joint origins in the parent link [m], origin rotation (rpy) and axis sign; from the URDF.
const ARM_JOINTS = [
  { xyz: [0.024, 0, 0.096], rpy: [0, 0, 170 * DEG], axis: [0, 0, -1] },
  { xyz: [0.033, 0, 0.019], rpy: [0, -65 * DEG, 0], axis: [0, 1, 0] },
  { xyz: [0, 0, 0.155], rpy: [0, 146 * DEG, 0], axis: [0, 1, 0] },
  { xyz: [0, 0, 0.135], rpy: [0, -102.5 * DEG, 0], axis: [0, 1, 0] },
  { xyz: [-0.002, 0, 0.130], rpy: [0, 0, 167.5 * DEG], axis: [0, 0, -1] },
];
const TCP_FROM_JOINT5 = 0.057;  // tcp is 0.187 m from the joint-4 axis

function mat(color) {
  return new THREE.MeshLambertMaterial({ color });
}

function box(sx, sy, sz, material, x = 0, y = 0, z = 0) {
  const m = new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz), material);
  m.position.set(x, y, z);
  return m;
}

function cylinderZ(radius, length, material, z0 = 0) {
  const g = new THREE.CylinderGeometry(radius, radius, length, 16);
  g.rotateX(Math.PI / 2);
  g.translate(0, 0, z0 + length / 2);
  return new THREE.Mesh(g, material);
}

export class YouBotModel {
  constructor() {
    this.root = new THREE.Group();  // base_footprint
    this.root.name = 'youbot';
    // Mid greys, not near-black: the view's background is dark (#1b1f24).
    const orange = mat(0xf08a24), dark = mat(0x6b7480), grey = mat(0xb4bac2);
    // Chassis 0.570 × 0.357 × 0.122, 0.015–0.137 m above the floor; mecanum wheels.
    this.root.add(box(0.57, 0.357, 0.122, dark, 0, 0, 0.076));
    this.root.add(box(0.50, 0.30, 0.01, orange, 0, 0, 0.142));
    for (const [x, y] of [[0.235, 0.15], [0.235, -0.15], [-0.235, 0.15], [-0.235, -0.15]]) {
      const w = new THREE.Mesh(new THREE.CylinderGeometry(0.0475, 0.0475, 0.05, 20), grey);
      w.position.set(x, y + Math.sign(y) * 0.03, 0.0475);
      this.root.add(w);
    }
    // Arm: base_link (z 0.084) → arm_link_0 (+0.143, 0, 0.046).
    const link0 = new THREE.Group();
    link0.position.set(0.143, 0, 0.084 + 0.046);
    link0.add(cylinderZ(0.06, 0.07, dark));
    this.root.add(link0);
    this.joints = [];
    let parent = link0;
    const lengths = [0.02, 0.155, 0.135, 0.13, TCP_FROM_JOINT5];
    ARM_JOINTS.forEach((j, i) => {
      const origin = new THREE.Group();
      origin.position.set(...j.xyz);
      origin.rotation.set(j.rpy[0], j.rpy[1], j.rpy[2], 'ZYX');
      const joint = new THREE.Group();
      joint.userData.axis = new THREE.Vector3(...j.axis);
      origin.add(joint);
      parent.add(origin);
      if (i < 4) joint.add(cylinderZ(i === 0 ? 0.05 : 0.035, lengths[i + 1] - (i === 3 ? 0.0 : 0), i % 2 ? grey : orange));
      this.joints.push(joint);
      parent = joint;
    });
    // Gripper: palm and two fingers sliding along the palm's y axis.
    const hand = this.joints[4];
    hand.add(box(0.03, 0.09, 0.03, dark, 0, 0, 0.015));
    this.fingers = [box(0.014, 0.019, 0.045, grey), box(0.014, 0.019, 0.045, grey)];
    for (const f of this.fingers) hand.add(f);
    this.tcp = new THREE.Object3D();
    this.tcp.position.set(0, 0, TCP_FROM_JOINT5);
    hand.add(this.tcp);
    this.setGripper(0.02);
  }

  /// @param q arm joint angles [rad], driver convention
  setJoints(q) {
    q.forEach((angle, i) => this.joints[i]?.quaternion.setFromAxisAngle(this.joints[i].userData.axis, angle));
  }

  /// @param opening distance between the finger pads [m]
  setGripper(opening) {
    const half = opening / 2 + 0.0095;
    this.fingers[0].position.set(0, half, 0.03 + 0.0225);
    this.fingers[1].position.set(0, -half, 0.03 + 0.0225);
  }

  /// @param pose base_footprint in world {x [m], y [m], yaw [rad]}
  setBasePose(pose) {
    this.root.position.set(pose.x, pose.y, 0);
    this.root.rotation.set(0, 0, pose.yaw);
  }

  /// @returns the tcp position in world [m] (for tests against the server's FK)
  tcpWorld() {
    this.root.updateMatrixWorld(true);
    return this.tcp.getWorldPosition(new THREE.Vector3());
  }
}
