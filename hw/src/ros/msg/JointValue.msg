time timeStamp       # when the value was valid
string joint_uri     # joint name, e.g. arm_joint_1 or gripper_finger_joint_l
string unit          # boost::units symbol: "rad", "s^-1 rad", "m"
float64 value
