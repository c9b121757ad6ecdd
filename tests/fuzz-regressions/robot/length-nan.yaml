# expect: error: robot.joints[1].a: expected a finite number
robot:
  name: two joints
  convention: dh
  joints:
    - {d: 290.0, a: 0.0, alpha: -1.5707963267948966, theta_offset: 0.0, min: -2.8, max: 2.8}
    - {d: 0.0, a: .nan, alpha: 0.0, theta_offset: -1.5707963267948966, min: -1.9, max: 1.9}
