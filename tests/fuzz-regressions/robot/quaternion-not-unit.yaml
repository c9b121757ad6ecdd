# expect: error: robot.T_linkN_flange.quat_wxyz: expected a unit quaternion
robot:
  name: two joints
  convention: dh
  joints:
    - {d: 290.0, a: 0.0, alpha: -1.5707963267948966, theta_offset: 0.0, min: -2.8, max: 2.8}
    - {d: 0.0, a: 270.0, alpha: 0.0, theta_offset: -1.5707963267948966, min: -1.9, max: 1.9}
  T_linkN_flange: {translation: [0, 0, 72], quat_wxyz: [1, 0, 0, 0.01]}
