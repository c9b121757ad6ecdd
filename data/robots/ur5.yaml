# Universal Robots UR5 (CB3), standard DH as Universal Robots publishes it
# ("DH parameters for calculations of kinematics and dynamics", UR support
# article): d1 = 89.159, a2 = -425, a3 = -392.25, d4 = 109.15, d5 = 94.65,
# d6 = 82.3 mm; alpha = (pi/2, 0, 0, pi/2, -pi/2, 0). The wrist is not
# spherical, so inverse kinematics is numeric. Every joint turns ±360°.
robot:
  name: Universal Robots UR5
  convention: dh
  joints:
    - {d: 89.159, a: 0.0,     alpha: 1.5707963267948966,  theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 0.0,    a: -425.0,  alpha: 0.0,                 theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 0.0,    a: -392.25, alpha: 0.0,                 theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 109.15, a: 0.0,     alpha: 1.5707963267948966,  theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 94.65,  a: 0.0,     alpha: -1.5707963267948966, theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
    - {d: 82.3,   a: 0.0,     alpha: 0.0,                 theta_offset: 0.0, min: -6.283185307179586, max: 6.283185307179586}
