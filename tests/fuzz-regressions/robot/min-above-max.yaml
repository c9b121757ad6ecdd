# expect: error: robot.joints[0]: expected min <= max
robot:
  name: two joints
  convention: dh
  joints:
    - {d: 290.0, a: 0.0, alpha: -1.5707963267948966, theta_offset: 0.0, min: 3.0, max: 2.8}
    - {d: 0.0, a: 270.0, alpha: 0.0, theta_offset: -1.5707963267948966, min: -1.9, max: 1.9}
